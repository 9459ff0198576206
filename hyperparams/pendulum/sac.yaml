# SAC (our extension) on Gymnasium's Pendulum-v1: the Pendulum check (issue 8, item 4).
# rl-baselines3-zoo's hyperparams/sac.yml, entry Pendulum-v1 (DLR-RM/rl-baselines3-zoo, commit
# 22e3ff2), sets only n_timesteps 20000 and learning_rate 1e-3; the rest is Stable-Baselines3
# 2.9.2's SAC defaults.
algorithm: sac
task_family: pendulum
params:
  lr_actor: {value: 1.0e-3, source: "reference: rl-baselines3-zoo hyperparams/sac.yml Pendulum-v1, learning_rate 1e-3 (SB3: one rate for actor, critics and temperature)"}
  lr_critic: {value: 1.0e-3, source: "reference: rl-baselines3-zoo hyperparams/sac.yml Pendulum-v1, learning_rate 1e-3"}
  lr_alpha: {value: 1.0e-3, source: "reference: rl-baselines3-zoo hyperparams/sac.yml Pendulum-v1, learning_rate 1e-3 (SB3's temperature optimiser uses it too)"}
  gamma: {value: 0.99, source: "reference: Stable-Baselines3 2.9.2 SAC default gamma=0.99"}
  tau: {value: 0.005, source: "reference: Stable-Baselines3 2.9.2 SAC default tau=0.005"}
  batch_size: {value: 256, source: "reference: Stable-Baselines3 2.9.2 SAC default batch_size=256"}
  buffer_size: {value: 1000000, source: "reference: Stable-Baselines3 2.9.2 SAC default buffer_size=1e6"}
  actor_hidden: {value: [256, 256], source: "reference: Stable-Baselines3 2.9.2 SAC MlpPolicy default net_arch [256, 256] (ReLU)"}
  critic_hidden: {value: [256, 256], source: "reference: Stable-Baselines3 2.9.2 SAC MlpPolicy default net_arch [256, 256], two critics"}
  target_entropy: {value: auto, source: "reference: Stable-Baselines3 2.9.2 SAC default target_entropy='auto' (-dim(A) = -1)"}
  alpha_init: {value: 1.0, source: "reference: Stable-Baselines3 2.9.2 SAC ent_coef='auto' starts the temperature at 1.0"}
  learn_start: {value: 100, source: "reference: Stable-Baselines3 2.9.2 SAC default learning_starts=100"}
  reward_scale: {value: 1.0, source: "reference: rl-baselines3-zoo: raw rewards (no normalize for sac Pendulum-v1)"}
  obs_scale: {value: [1.0, 1.0, 1.0], source: "reference: rl-baselines3-zoo: raw observations (no normalize for sac Pendulum-v1)"}
run:
  episodes: {value: 100, source: "reference: rl-baselines3-zoo hyperparams/sac.yml Pendulum-v1, n_timesteps 20000 = 100 episodes of 200 steps (train_freq 1, gradient_steps 1: one update per step, as ours)"}
  max_episode_steps: {value: 200, source: "reference: Gymnasium Pendulum-v1's TimeLimit (200 steps)"}
