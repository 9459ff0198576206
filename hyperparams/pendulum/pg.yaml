# Batch policy gradient, Eq. (9), on Gymnasium's Pendulum-v1: the Pendulum check (issue 8, item 4).
# rl-baselines3-zoo has no REINFORCE/PG entry for Pendulum-v1; its closest algorithm there is A2C
# (hyperparams/a2c.yml, Pendulum-v1, commit 22e3ff2). Its values are taken where the concept maps
# (discount, network, observation normalisation); the rest is our cart-table file's (its reasons there).
algorithm: pg
task_family: pendulum
params:
  hidden: {value: [64, 64], source: "reference: Stable-Baselines3 2.9.2 A2C MlpPolicy default net_arch [64, 64] (the zoo's Pendulum-v1 A2C keeps it); also our cart-table PG's"}
  activation: {value: tanh, source: "reference: Stable-Baselines3 2.9.2 A2C MlpPolicy default activation Tanh"}
  lr: {value: 5.0e-3, source: "assumption: our cart-table PG's (CS294-112 default) for a 1000-step batch; the zoo A2C's 7e-4 (RMSprop) is for 64-step batches and 15,625 updates, ours makes 100"}
  gamma: {value: 0.9, source: "reference: rl-baselines3-zoo hyperparams/a2c.yml Pendulum-v1, gamma 0.9 (ppo.yml's too)"}
  batch_steps: {value: 1000, source: "assumption: our cart-table PG's ~1000 steps per update (here 5 whole episodes of 200 steps)"}
  init_log_std: {value: -0.5, source: "assumption: our cart-table PG's (sigma 0.6 of the bound); the zoo A2C's log_std_init -2 is for gSDE, whose sigma also scales with the features"}
  obs_scale: {value: [1.0, 1.0, 0.125], source: "assumption: a fixed scale standing in for the zoo A2C's normalize: True (VecNormalize): the angular velocity's bound 8 rad/s to 1"}
run:
  episodes: {value: 500, source: "assumption: 1e5 steps (500 x 200), the zoo's Pendulum-v1 budget for PPO, its other on-policy method there; the zoo A2C's 1e6 does not fit this check's time on 2 shared cores (docs/crosscheck.md, Pendulum check)"}
  max_episode_steps: {value: 200, source: "reference: Gymnasium Pendulum-v1's TimeLimit (200 steps)"}
