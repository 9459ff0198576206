# Actor-critic with Monte-Carlo / bootstrapped critic targets, Eq. (14), batch update (Section 3.2).
algorithm: ac_mc
task_family: cart_table
params:
  hidden: {value: [64, 64], source: "assumption: same actor as PG (CS294-112 style) so the two differ only in the critic"}
  critic_hidden: {value: [64, 64], source: "assumption: critic the same size as the actor"}
  activation: {value: tanh, source: "assumption: CS294-112 homework style"}
  lr_actor: {value: 5.0e-3, source: "assumption: same as PG"}
  lr_critic: {value: 5.0e-3, source: "assumption: CS294-112 homework default"}
  gamma: {value: 0.9, source: "assumption: the likely code lineage's actor-critic discount; 0.99 measured worse here (last-15 mean 165 vs 185 on seed 1)"}
  batch_steps: {value: 1000, source: "assumption: as PG (batch update, Section 3.2)"}
  critic_iters: {value: 10, source: "assumption: several critic steps per batch so V tracks Eq. (14)'s targets"}
  normalize_adv: {value: true, source: "assumption: standard variance reduction, as PG"}
  init_log_std: {value: -0.5, source: "assumption: initial sigma = 0.6 of the bound; the log-std is learned and shrinks; starting smaller (-2.0, -2.5) left PG at or below zero force on 2 of 3 seeds (measured)"}
  obs_scale: {value: [1.0, 20.0, 5.0, 10.0, 5.0], source: "assumption: per-input scale so that a stabilising linear feedback (a discrete LQR on the linearised model, ~15, 4.6, 12, 3.4 force-units per rad, rad/s, m, m/s) has O(1) weights in scaled units"}
run:
  episodes: {value: 300, source: "assumption: a batch method makes one update per ~1000 steps (~6 episodes): 100 episodes would be only ~17 updates; measured ~2600 training steps/s over the wire gives <= 90,000 steps (300 x 300) in ~35 s; the first 100 episodes compare directly with the other algorithms"}
  max_episode_steps: {value: 300, source: "assumption: 3 s at 0.01 s per step, as the biped episodes of Section 4.2; the paper gives no cart-table episode length"}
