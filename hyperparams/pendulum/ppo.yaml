# PPO on Gymnasium's Pendulum-v1: the Pendulum check (issue 8, item 4).
# rl-baselines3-zoo's hyperparams/ppo.yml, entry Pendulum-v1 (DLR-RM/rl-baselines3-zoo, commit
# 22e3ff2): n_envs 4, n_timesteps 1e5, n_steps 1024, gae_lambda 0.95, gamma 0.9, n_epochs 10,
# ent_coef 0, learning_rate 1e-3, clip_range 0.2, use_sde True, sde_sample_freq 4; the rest SB3
# 2.9.2's PPO defaults (batch_size 64, net [64, 64] tanh). Ours has no GAE (Eq. (14)'s targets,
# i.e. lambda = 1), no minibatches (full-batch steps), no gSDE, and one env: mapped below.
algorithm: ppo
task_family: pendulum
params:
  hidden: {value: [64, 64], source: "reference: Stable-Baselines3 2.9.2 PPO MlpPolicy default net_arch pi [64, 64]"}
  critic_hidden: {value: [64, 64], source: "reference: Stable-Baselines3 2.9.2 PPO MlpPolicy default net_arch vf [64, 64]"}
  activation: {value: tanh, source: "reference: Stable-Baselines3 2.9.2 PPO MlpPolicy default activation Tanh"}
  lr_actor: {value: 1.0e-3, source: "reference: rl-baselines3-zoo hyperparams/ppo.yml Pendulum-v1, learning_rate 1e-3"}
  lr_critic: {value: 1.0e-3, source: "reference: rl-baselines3-zoo hyperparams/ppo.yml Pendulum-v1, learning_rate 1e-3 (one optimiser in SB3)"}
  gamma: {value: 0.9, source: "reference: rl-baselines3-zoo hyperparams/ppo.yml Pendulum-v1, gamma 0.9"}
  clip_eps: {value: 0.2, source: "reference: rl-baselines3-zoo hyperparams/ppo.yml Pendulum-v1, clip_range 0.2"}
  batch_steps: {value: 4096, source: "reference: rl-baselines3-zoo hyperparams/ppo.yml Pendulum-v1, n_envs 4 x n_steps 1024 = 4096 steps per update (ours collects them from one env)"}
  actor_iters: {value: 640, source: "assumption: the zoo's n_epochs 10 over 4096 steps in SB3's default minibatches of 64 = 640 gradient steps per update; ours makes full-batch steps, the same number"}
  critic_iters: {value: 640, source: "assumption: as actor_iters (SB3 steps actor and critic together in one loss)"}
  normalize_adv: {value: true, source: "reference: Stable-Baselines3 2.9.2 PPO default normalize_advantage=True"}
  init_log_std: {value: 0.0, source: "reference: Stable-Baselines3 2.9.2 PPO default log_std_init=0.0 (the zoo's gSDE makes sigma state-dependent; ours has a state-independent learned log-std)"}
  obs_scale: {value: [1.0, 1.0, 1.0], source: "reference: rl-baselines3-zoo: raw observations (no normalize for ppo Pendulum-v1)"}
run:
  episodes: {value: 500, source: "reference: rl-baselines3-zoo hyperparams/ppo.yml Pendulum-v1, n_timesteps 1e5 = 500 episodes of 200 steps"}
  max_episode_steps: {value: 200, source: "reference: Gymnasium Pendulum-v1's TimeLimit (200 steps)"}
