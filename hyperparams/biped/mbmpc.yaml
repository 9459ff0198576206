# Model-based MPC on the biped (Section 4.2). Table 1(b) values exactly as printed; the rest are assumptions.
algorithm: mbmpc
task_family: biped
params:
  lr: {value: 1.0e-2, source: "Table 1 (learning rate)"}
  batch_size: {value: 16, source: "Table 1 (batch size)"}
  buffer_size: {value: 10000, source: "Table 1 (buffer size)"}
  n_candidates: {value: 200, source: "Table 1 (number of candidate action sequences)"}
  candidate_scale: {value: 1.0, source: "assumption: candidates uniform over the whole action box, as Nagabandi et al. 2018 (the paper's [25])"}
  horizon: {value: 20, source: "Table 1 (number of actions per candidate action sequence)"}
  hidden: {value: [800, 400], source: "Table 1 (neurons on input layer 800, on hidden layer 400)"}
  activation: {value: relu, source: "assumption: Nagabandi et al. 2018 (the paper's [25]) use ReLU"}
  reward: {value: biped, source: "Eq. (24): r = -p_x^2 - p_y^2 + 10, computed in-graph on predicted states"}
  zmp_scale: {value: 1.0, source: "assumption: BipedEnv observes the ZMP in m and computes Eq. (24) in m (its default zmp_unit: in cm, falling scores better than standing; see client/envs/biped.py); the in-graph reward must match the env's"}
  random_episodes: {value: 5, source: "assumption: a short random-rollout phase before MPC (Nagabandi et al. 2018); with 300-step episodes 5 episodes give 1500 transitions"}
  train_steps: {value: 500, source: "assumption: minibatch steps of Eq. (22) per aggregation iteration (one episode); ~0.8 of an epoch over a 10000-transition dataset at batch 16"}
run:
  episodes: {value: 100, source: "Table 1 (running episodes)"}
  max_episode_steps: {value: 300, source: "Section 4.2: an episode ends after 3 s at 0.01 s per step"}
