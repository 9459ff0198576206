# SAC on the biped: an EXTENSION beyond the paper (issue 14), never in the paper's figures.
# Values from the SAC paper (Haarnoja et al. 2018, "Soft Actor-Critic Algorithms and
# Applications", arXiv:1812.05905, its Appendix D hyperparameter table) or, where that paper says
# nothing, Stable-Baselines3's SAC defaults, which learned this task in the cross-check
# (docs/crosscheck.md); the episode budget is the paper's DDPG's (Table 1), so the two compare.
algorithm: sac
task_family: biped
params:
  lr_actor: {value: 3.0e-4, source: "reference: SAC paper, App. D (learning rate 3e-4, all networks)"}
  lr_critic: {value: 3.0e-4, source: "reference: SAC paper, App. D (learning rate 3e-4, all networks)"}
  lr_alpha: {value: 3.0e-4, source: "reference: SAC paper, App. D (learning rate 3e-4, all networks); SB3 uses the same for the temperature"}
  gamma: {value: 0.99, source: "reference: SAC paper, App. D (discount 0.99)"}
  tau: {value: 0.005, source: "reference: SAC paper, App. D (target smoothing coefficient 0.005)"}
  batch_size: {value: 256, source: "reference: SAC paper, App. D (minibatch 256)"}
  buffer_size: {value: 1000000, source: "reference: SAC paper, App. D (replay buffer 1e6; larger than the 24,000 steps of a run, so nothing is dropped)"}
  actor_hidden: {value: [256, 256], source: "reference: SAC paper, App. D (2 hidden layers of 256, ReLU)"}
  critic_hidden: {value: [256, 256], source: "reference: SAC paper, App. D (2 hidden layers of 256, ReLU)"}
  target_entropy: {value: auto, source: "reference: SAC paper, Sec. 5 and App. D (target entropy -dim(A) = -1)"}
  alpha_init: {value: 1.0, source: "reference: Stable-Baselines3 SAC ent_coef='auto' starts the temperature at 1.0 (the SAC paper gives no initial value)"}
  learn_start: {value: 100, source: "reference: Stable-Baselines3 SAC learning_starts=100 (the configuration that learned this task in docs/crosscheck.md)"}
  reward_scale: {value: 0.1, source: "assumption: rewards /10 (Q of O(100) instead of O(1000)); measured, seeds 1-2, paper budget: the raw reward (SB3's and the SAC paper's 1.0) left 0 and 0 of the last 20 episodes standing the full 3 s, /10 left 15 and 17 (docs/extensions.md)"}
  obs_scale: {value: [10.0, 10.0, 1.0, 1.0], source: "assumption: the biped DDPG file's scaling: ZMP (m) within about +-0.1 m, x10 brings it to O(1) like the waist angle (rad) and rate (rad/s)"}
run:
  episodes: {value: 80, source: "Table 1 (running episodes, the paper's DDPG budget: the two compare on it)"}
  max_episode_steps: {value: 300, source: "Section 4.2: an episode ends after 3 s at 0.01 s per step"}
