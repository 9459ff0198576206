# What the paper leaves out or states ambiguously, as data: the axes of the verdict map
# (`make verdict-map`, reproduction/studies/verdict_map.py, docs/verdict-map.md).
#
# Each axis has a default (what every figure uses today, docs/decisions.md) and the other values
# worth sweeping, each with why it is plausible. kind:
#   unknown    the paper is silent: any value here is a reading of the paper
#   deviation  the value changes something the paper prints (a Table 1 value, an equation):
#              a repair, not a reading; the map reports it apart
# A value sets any of:
#   env:          env options of every run of the family (client.train --env-option), e.g.
#                 scene_params (the cart-table's physics, changed over the wire:
#                 setParameter@Table) or zmp_unit (the biped's Eq. (24))
#   hyperparams:  {algorithms: [..] or all, params: {name: value}}: a change to the shipped
#                 hyperparameter files; an algorithm whose file already has the value is
#                 unaffected and reuses the default's runs
#   episodes_factor: every run of the family that many times longer (in episodes)
#
# Numbers quoted in `why` were measured on the default scene with the commands in
# docs/verdict-map.md (300-step episodes, 5 starts each).
families:
  cart_table:
    group: cart-table          # reproduction.core.runs.GROUPS: tasks and algorithms
    figures: [9, 10]
    seeds: [1, 2, 3]           # the full map; the report says when fewer were used
  biped:
    group: biped
    figures: [13]
    seeds: [1, 2, 3]

axes:
  - id: scene
    family: cart_table
    kind: unknown
    what: the cart-table's physical parameters (the paper prints none of them)
    default: balanceable
    values:
      balanceable:
        why: >
          today's scene (m_t = 0.5 kg, L = 2 m, docs/decisions.md): chosen so that a cart force can
          hold the table (each reading's zero-force and LQR scores: the map's learnability table)
      between:
        env: {scene_params: {table_mass: 0.25, top_length: 1.5}}
        why: >
          half the table's mass, a 1.5 m top: the LQR (designed for this scene) no longer holds
          the table as it does the default's
      light:
        env: {scene_params: {table_mass: 0.1, top_length: 1.0}}
        why: >
          the "negligible" mass the model-ZMP literature gives the table, a 1 m top: no linear
          feedback holds it for long (docs/decisions.md, Why a heavy, long table)

  - id: force_limit
    family: cart_table
    kind: unknown
    what: the bound on the cart's driving force (N)
    default: "50"
    values:
      "50":
        why: "today's value: the LQR saturates briefly from task 1's start and holds (docs/decisions.md)"
      "20":
        env: {scene_params: {force_limit: 20.0}}
        why: "a weaker drive: the LQR still holds both tasks, so a learner must act earlier"
      "200":
        env: {scene_params: {force_limit: 200.0}}
        why: an almost unbounded drive; large exploratory forces throw the cart off the top sooner

  - id: episodes
    family: cart_table
    kind: unknown
    what: episodes per cart-table run (the paper's Figs. 9-10 show no episode axis values we trust)
    default: x1
    values:
      x1:
        why: today's 100 episodes (300 for PG and MC-based AC), docs/decisions.md
      x3:
        episodes_factor: 3
        why: three times longer, so a slow learner can reach the LQR's ≈ 300 within the budget

  - id: gamma
    family: cart_table
    kind: unknown
    what: the discount of the model-free cart-table learners (Table 1 is the biped's)
    default: as-shipped
    values:
      as-shipped:
        why: 0.99 for PG, TD-based AC and DDPG, 0.9 for MC-based AC and PPO (each file says why)
      "0.9":
        hyperparams: {algorithms: [pg, ac_mc, ac_td, ppo, ddpg], params: {gamma: 0.9}}
        why: Table 1's biped value and the likely code lineage's; sees ≈ 0.1 s ahead
      "0.99":
        hyperparams: {algorithms: [pg, ac_mc, ac_td, ppo, ddpg], params: {gamma: 0.99}}
        why: a ≈ 1 s horizon, the time a fall takes from 1°

  - id: mpc_planning
    family: cart_table
    kind: unknown
    what: MB-MPC's planning horizon and candidate count on the cart-table
    default: 10x200
    values:
      10x200:
        why: today's 10 steps (0.1 s, a third of the table's ≈ 0.32 s instability time constant)
      20x200:
        hyperparams: {algorithms: [mbmpc], params: {horizon: 20, n_candidates: 200}}
        why: Table 1's biped values (20 steps x 200 candidates) read as the cart-table's too

  - id: ddpg_critic_l2
    family: cart_table
    kind: deviation
    what: a weight decay on DDPG's critic (not in the paper)
    default: "off"
    values:
      "off":
        why: the paper's DDPG, as shipped
      "0.01":
        hyperparams: {algorithms: [ddpg], params: {critic_l2: 0.01}}
        why: Lillicrap et al. 2016's critic L2 of 1e-2, a repair that may change the DDPG claims

  - id: zmp_unit
    family: biped
    kind: unknown
    what: the unit of p_x, p_y in Eq. (24), r = -p_x^2 - p_y^2 + 10
    default: m
    values:
      m:
        why: >
          today's: standing earns ≈ 10 per step whatever the ZMP does (docs/decisions.md, Rewards
          and units)
      cm:
        env: {zmp_unit: cm}
        # MB-MPC's in-graph reward must be the env's: its ZMP scale follows the unit
        hyperparams: {algorithms: [mbmpc], params: {zmp_scale: 100.0}}
        why: >
          the only unit that fits the paper's "about -2000" first-episode MPC score; a ZMP at the
          toe then costs ≈ -134 per step, so standing can be worse than falling

  - id: training_ball
    family: biped
    kind: unknown
    what: the training ball's mass (its release angle and the rod stay); the paper prints neither
    default: "3.25"
    values:
      "3.25":
        why: today's 3.25 kg from 30°, which the locked waist does not survive
      "2.5":
        env: {ball_mass: 2.5}
        why: a lighter ball, below the fall-probability sweep's 3.2-4.7 kg
      "4.0":
        env: {ball_mass: 4.0}
        why: a heavier ball inside the sweep, which the classical controller survives less often

  - id: waist_action
    family: biped
    kind: unknown
    what: what the agent's action commands at the waist (Section 3.2 says only "the waist joint")
    default: velocity
    values:
      velocity:
        why: >
          today's: a velocity target in ±3 rad/s (docs/decisions.md, Biped action); a stepped
          angle target jerks the upper body and slips the feet
      acceleration:
        env: {waist_action: acceleration}
        why: >
          an angular acceleration in ±30 rad/s² integrated into the velocity target: the closer
          analogue of the cart-table's force, which is what the paper transfers ("the acceleration
          of the cart ... as the acceleration of the upper body")

  - id: ddpg_gamma
    family: biped
    kind: deviation
    what: DDPG's discount on the biped (Table 1 prints 0.9)
    default: "0.9"
    values:
      "0.9":
        why: Table 1
      "0.99":
        hyperparams: {algorithms: [ddpg], params: {gamma: 0.99}}
        why: a 1 s look-ahead (falls are decided 50-150 steps after the action); the ablation's closest repair

  - id: physics
    family: all                # an axis of the servers: every family's runs take it
    kind: unknown
    what: the simulator's dynamics settings (the paper ran V-REP 3.5 and names none of them)
    default: project
    values:
      project:
        why: the scenes' own settings, with which every other run was made (docs/engines.md)
      vrep:
        physics: vrep
        why: >
          V-REP 3.5's Bullet defaults, emulated (sim-server --physics-profile vrep: its dynamics
          step, solver iterations, friction and position controller; docs/engines.md, Physics
          profiles): the likeliest reading of the paper's physics, since it says it changed none

# Configurations: the default, every axis value one at a time, and these combinations (each
# says why it matters). A name is `axis=value` joined by `+`.
combinations:
  - settings: {scene: light, force_limit: "200"}
    why: >
      the light table with an almost unbounded drive: is the light-table verdict about the
      table or about the force limit?
  - settings: {scene: between, episodes: x3}
    why: "the middle scene with three times the budget: can a learner reach the LQR there?"

# The configurations `make verdict-map SCALE=smoke` runs (CI): at least three, and every
# claim of Figures 9, 10 and 13 is evaluated in each family's.
smoke: [default, scene=light, zmp_unit=cm]
