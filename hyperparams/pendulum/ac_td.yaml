# Actor-critic with the one-step TD target, Eq. (15), per-step updates, on Gymnasium's Pendulum-v1:
# the Pendulum check (issue 8, item 4). rl-baselines3-zoo has no such entry; its closest algorithm is
# A2C (hyperparams/a2c.yml, Pendulum-v1, commit 22e3ff2), whose n_steps 8 makes it a short-horizon
# TD method too: its values where the concept maps, the rest our cart-table file's.
algorithm: ac_td
task_family: pendulum
params:
  hidden: {value: [64, 64], source: "reference: Stable-Baselines3 2.9.2 A2C MlpPolicy default net_arch [64, 64] (the zoo's Pendulum-v1 A2C keeps it)"}
  critic_hidden: {value: [64, 64], source: "reference: Stable-Baselines3 2.9.2 A2C MlpPolicy default net_arch [64, 64] for the value function"}
  activation: {value: tanh, source: "reference: Stable-Baselines3 2.9.2 A2C MlpPolicy default activation Tanh"}
  lr_actor: {value: 1.0e-4, source: "assumption: our cart-table AC-TD's for single-sample updates (the zoo A2C's 7e-4 is per 64-sample update)"}
  lr_critic: {value: 1.0e-3, source: "assumption: our cart-table AC-TD's (ten times the actor's)"}
  gamma: {value: 0.9, source: "reference: rl-baselines3-zoo hyperparams/a2c.yml Pendulum-v1, gamma 0.9"}
  entropy_coef: {value: 0.0, source: "reference: rl-baselines3-zoo hyperparams/a2c.yml Pendulum-v1, ent_coef 0.0"}
  init_log_std: {value: -1.5, source: "assumption: our cart-table AC-TD's (sigma 0.22 of the bound); the zoo A2C's -2 is for gSDE"}
  obs_scale: {value: [1.0, 1.0, 0.125], source: "assumption: a fixed scale standing in for the zoo A2C's normalize: True (VecNormalize): the angular velocity's bound 8 rad/s to 1"}
run:
  episodes: {value: 500, source: "assumption: 1e5 steps (500 x 200), the zoo's Pendulum-v1 budget for PPO, its other on-policy method there; the zoo A2C's 1e6 does not fit this check's time on 2 shared cores (docs/crosscheck.md, Pendulum check)"}
  max_episode_steps: {value: 200, source: "reference: Gymnasium Pendulum-v1's TimeLimit (200 steps)"}
