# What the paper says about Figure 9, as testable data. Every rule was fixed from the paper's
# text alone, before any run was looked at; thresholds the paper does not give are stated
# (with the reason) in rule_text, and a claim with nothing measurable is `not_testable`.
figure: 9
description: >
  Figure 9 (Section 4.1): training curves of the six algorithms, one panel per algorithm,
  task 1 (fixed 1° start) in blue and task 2 (random start in [−0.5°, 0.5°]) in green; thick
  line = mean of the three runs' running score, band = their min–max. Score = sum of
  r = 1/(θ² + 1) per episode, so it is about the number of steps the table stayed up.
claims:
  - id: f9-three-runs
    summary: three runs per algorithm and task
    statement: Each task for each algorithm was trained three times.
    source: {section: "4.1", sentence: "Each task for each algorithm was trained three times."}
    rule: {kind: runs_per_group, tasks: [cart-table-1, cart-table-2],
           algorithms: [pg, ac_mc, ac_td, ppo, ddpg, mbmpc], n: 3}
    rule_text: Every algorithm has exactly 3 complete runs on each task.

  - id: f9-task2-easier
    summary: task 2 (smaller start angle) is easier for most algorithms
    statement: >
      The reason for this may be that the initial angle of the desktop in task 2 was smaller
      than that in task 1, and it was thus easier to achieve long-term stability.
    source: {section: "4.1", sentence: "The reason for this may be that the initial angle of the desktop in task 2 was smaller than that in task 1, and it was thus easier to achieve long-term stability."}
    rule: {kind: task_pairs, better: cart-table-2, worse: cart-table-1, min_count: 4,
           metric: final_score, last_fraction: 0.1}
    rule_text: >
      Final score = mean score of the last 10% of a run's episodes (at least one), averaged
      over the 3 runs. At least 4 of the 6 algorithms (a majority) have a higher final score
      on task 2 than on task 1.

  - id: f9-ddpg-task1-not-task2
    summary: DDPG good on task 1, not at all on task 2
    statement: >
      The figures clearly show that deploying the DDPG- and model-based MPC algorithms for task
      1 achieved better training results. In task 2, the policy trained adopting the model-based
      MPC method quickly maintained the table balance [...] The PPO method had similar performance.
    source: {section: "4.1", sentence: "The figures clearly show that deploying the DDPG- and model-based MPC algorithms for task 1 achieved better training results."}
    rule: {kind: ratio_between, numerator: {algorithm: ddpg, task: cart-table-2},
           denominator: {algorithm: ddpg, task: cart-table-1}, low: 0.0, high: 0.5,
           metric: final_score, last_fraction: 0.1}
    rule_text: >
      DDPG's final score on task 2 is at most half its final score on task 1 ("not at all"
      read generously as a drop by at least half).
    note: >
      The text names DDPG among the best on task 1 and leaves it out on task 2; that DDPG
      "did not work at all" on task 2 is the reading of Figure 9 in the issue, not a sentence
      of the paper. The Conclusions say the opposite ("DDPG and model-based MPC algorithms,
      which performed well in two tasks"), see figure-10 f10-both-tasks-best.
