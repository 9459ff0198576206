# SAC on the cart-table: an EXTENSION beyond the paper (issue 14), never in the paper's figures.
# Values from the SAC paper (Haarnoja et al. 2018, arXiv:1812.05905, App. D) or Stable-Baselines3's
# SAC defaults where that paper says nothing; the episode budget is our cart-table DDPG's.
algorithm: sac
task_family: cart_table
params:
  lr_actor: {value: 3.0e-4, source: "reference: SAC paper, App. D (learning rate 3e-4, all networks)"}
  lr_critic: {value: 3.0e-4, source: "reference: SAC paper, App. D (learning rate 3e-4, all networks)"}
  lr_alpha: {value: 3.0e-4, source: "reference: SAC paper, App. D (learning rate 3e-4, all networks); SB3 uses the same for the temperature"}
  gamma: {value: 0.99, source: "reference: SAC paper, App. D (discount 0.99)"}
  tau: {value: 0.005, source: "reference: SAC paper, App. D (target smoothing coefficient 0.005)"}
  batch_size: {value: 256, source: "reference: SAC paper, App. D (minibatch 256)"}
  buffer_size: {value: 1000000, source: "reference: SAC paper, App. D (replay buffer 1e6)"}
  actor_hidden: {value: [256, 256], source: "reference: SAC paper, App. D (2 hidden layers of 256, ReLU)"}
  critic_hidden: {value: [256, 256], source: "reference: SAC paper, App. D (2 hidden layers of 256, ReLU)"}
  target_entropy: {value: auto, source: "reference: SAC paper, Sec. 5 and App. D (target entropy -dim(A) = -1)"}
  alpha_init: {value: 1.0, source: "reference: Stable-Baselines3 SAC ent_coef='auto' starts the temperature at 1.0 (the SAC paper gives no initial value)"}
  learn_start: {value: 100, source: "reference: Stable-Baselines3 SAC learning_starts=100"}
  reward_scale: {value: 1.0, source: "assumption: Eq. (23) rewards are already in (0, 1]"}
  obs_scale: {value: [1.0, 20.0, 5.0, 10.0, 5.0], source: "assumption: the cart-table DDPG file's per-input scale (O(1) weights for a stabilising linear feedback)"}
run:
  episodes: {value: 100, source: "assumption: our cart-table DDPG's budget (100 x 300 steps), so the extension panel compares on the steps of Fig. 9"}
  max_episode_steps: {value: 300, source: "assumption: 3 s at 0.01 s per step, as every cart-table run here"}
