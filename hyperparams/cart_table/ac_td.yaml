# Actor-critic with the one-step TD target, Eq. (15), single-step updates (Eqs. 10-13).
algorithm: ac_td
task_family: cart_table
params:
  hidden: {value: [64, 64], source: "assumption: same actor as PG and AC-MC"}
  critic_hidden: {value: [64, 64], source: "assumption: same critic as AC-MC"}
  activation: {value: tanh, source: "assumption: as PG"}
  lr_actor: {value: 1.0e-4, source: "assumption: the lineage's 1e-3 with per-step updates drives the mean force to the bound within ~30 episodes and the table falls in 10 steps (measured); 1e-4 learns"}
  lr_critic: {value: 1.0e-3, source: "assumption: ten times the actor's rate, as the lineage (1e-2 vs 1e-3)"}
  gamma: {value: 0.99, source: "assumption: a 1 s horizon, the time scale of a fall (0.9 sees only 0.1 s ahead and learns nothing here, measured)"}
  entropy_coef: {value: 0.01, source: "assumption: likely code lineage entropy bonus 0.01"}
  init_log_std: {value: -1.5, source: "assumption: sigma = 0.22 of the bound (11 N): single-step updates need more exploration than the batch methods; -2.0 stalls, -0.5 saturates (measured)"}
  obs_scale: {value: [1.0, 20.0, 5.0, 10.0, 5.0], source: "assumption: per-input scale so that a stabilising linear feedback (a discrete LQR on the linearised model, ~15, 4.6, 12, 3.4 force-units per rad, rad/s, m, m/s) has O(1) weights in scaled units"}
run:
  episodes: {value: 100, source: "assumption: the common x-axis of Figs. 9-10 for the per-step/short-batch learners; measured ~570 training steps/s over the wire (bench_train, loaded 2-core machine) gives <= 30,000 steps (100 x 300) in <= 90 s per run, so 36 runs on 2 cores fit 30 min"}
  max_episode_steps: {value: 300, source: "assumption: 3 s at 0.01 s per step, as the biped episodes of Section 4.2; the paper gives no cart-table episode length"}
