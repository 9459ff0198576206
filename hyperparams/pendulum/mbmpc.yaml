# Model-based MPC (Nagabandi et al. 2018, the paper's [25]) on Gymnasium's Pendulum-v1: the
# Pendulum check (issue 8, item 4). rl-baselines3-zoo has no model-based algorithm; the planner
# scores predicted states with Pendulum-v1's own reward (client/envs/pendulum.py, without its
# 0.001 u^2 term). Table 1's biped values where they fit, else our cart-table file's.
algorithm: mbmpc
task_family: pendulum
params:
  lr: {value: 1.0e-3, source: "assumption: our cart-table MB-MPC's (Adam default; Table 1's 1e-2 is unstable for a small net there)"}
  batch_size: {value: 16, source: "assumption: Table 1's value (biped), as our cart-table file"}
  buffer_size: {value: 10000, source: "assumption: Table 1's value (biped), as our cart-table file; it holds the whole 6,000-step run"}
  n_candidates: {value: 200, source: "assumption: Table 1's value (biped), as our cart-table file"}
  candidate_scale: {value: 1.0, source: "assumption: candidates uniform over the whole torque box, as Nagabandi et al. 2018"}
  horizon: {value: 20, source: "assumption: Table 1's 20 steps (biped): 1 s at Pendulum's 0.05 s, about the time of a swing from hanging to upright"}
  hidden: {value: [128, 128], source: "assumption: our cart-table MB-MPC's (3-d state, 1-d action; Table 1's 800/400 costs ~25x more per plan)"}
  activation: {value: relu, source: "assumption: Nagabandi et al. 2018 use ReLU"}
  reward: {value: pendulum, source: "assumption: Pendulum-v1's reward -(theta^2 + 0.1 thetadot^2 + 0.001 u^2) without the action term, in-graph from the predicted (cos, sin, thetadot) (client/envs/pendulum.py, through client/tasks.py)"}
  random_episodes: {value: 3, source: "assumption: our cart-table MB-MPC's short random-rollout phase (Nagabandi et al. 2018)"}
  train_steps: {value: 300, source: "assumption: our cart-table MB-MPC's minibatch steps of Eq. (22) per aggregation iteration (one episode)"}
run:
  episodes: {value: 30, source: "assumption: no zoo entry; 6,000 steps (30 x 200), under a third of the zoo's off-policy budget (20,000): planning 200 candidates x 20 steps through the model costs ~27 ms an env step on this shared machine (measured), and 8 episodes already evaluated at -314 (seed 1, measured)"}
  max_episode_steps: {value: 200, source: "reference: Gymnasium Pendulum-v1's TimeLimit (200 steps)"}
