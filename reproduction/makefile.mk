# Reproduction targets; included from the main Makefile (which defines PY and STAMP).
#   make figure-9 [SCALE=paper|smoke] [JOBS=N] [SIM=tcp://hostA:23000,tcp://hostB:23000]
#                 [SIM_KEYS=DIR]  (CURVE keys for SIM servers run with --curve)
#                 [SEEDS=N]       (seeds 1..N instead of the paper's 3 or 5 runs)
#                 [EXECUTOR=ray]  (one Ray task per run: on the cluster at RAY_ADDRESS=host:port,
#                                  else on a local Ray instance; needs pip install -e '.[ray]')
#                 [ENGINE=mujoco] (the embedded servers' engine, pybullet by default; mujoco
#                                  needs pip install -e '.[mujoco]'; runs of another engine
#                                  live apart, under results/engine-<name>/)
#                 [PHYSICS=vrep]  (the embedded servers' physics profile, project by default;
#                                  vrep emulates V-REP 3.5's Bullet settings, docs/engines.md;
#                                  its runs live apart, under results/physics-vrep/, and are
#                                  never reused for the default profile's)
#                 [FROM=ledger]   (draw from the evidence ledger's runs, ledger/README.md: in
#                                  seconds, nothing trained; results/ gets the figure and diff)
#   make figure-9-extended / figure-13-extended: SAC (an extension, not in the paper) beside
#                 DDPG (and MB-MPC on the biped); a report results/figure-*-extended.md, no diff
# Finished runs under results/runs/ (results/smoke/runs/ for SCALE=smoke) are reused and
# cut-off ones resumed, so an interrupted target is simply run again.
SCALE ?= paper
JOBS  ?=
SIM   ?=
SIM_KEYS ?=
SEEDS ?=
EXECUTOR ?=
FROM ?=
RAY_ADDRESS ?=
ENGINE ?=
PHYSICS ?=
REPRO_FIGURES := figure-9 figure-10 figure-11 figures-cart-table figure-13 figure-14 \
                 figure-9-extended figure-13-extended

.PHONY: $(REPRO_FIGURES)

# Passed explicitly so values from the environment and from the command line both count.
$(REPRO_FIGURES): $(STAMP)
	SCALE='$(SCALE)' FROM='$(FROM)' JOBS='$(JOBS)' SIM='$(SIM)' SIM_KEYS='$(SIM_KEYS)' SEEDS='$(SEEDS)' EXECUTOR='$(EXECUTOR)' RAY_ADDRESS='$(RAY_ADDRESS)' ENGINE='$(ENGINE)' PHYSICS='$(PHYSICS)' $(PY) -m reproduction $@

# The verdict map (docs/verdict-map.md): every claim of Figs. 9, 10, 13 under each reading of what
# the paper leaves out (paper_figures/unknowns.yaml). CONFIGS=default,scene=light narrows;
# SEEDS=N uses seeds 1..N (default: the file's); SCALE=smoke runs its `smoke:` list (CI).
.PHONY: verdict-map
verdict-map: $(STAMP)
	$(PY) -m reproduction verdict-map --scale '$(SCALE)' $(if $(CONFIGS),--configs $(CONFIGS)) $(if $(SEEDS),--n-seeds $(SEEDS)) $(if $(JOBS),--jobs $(JOBS)) $(if $(EXECUTOR),--executor $(EXECUTOR))

# Pendulum check (issue 8 item 4, docs/crosscheck.md, Pendulum check): each of our algorithms on
# Gymnasium's Pendulum-v1 (in-process, no sim server), 3 seeds, with rl-baselines3-zoo's budget
# and values where the zoo has the algorithm (hyperparams/pendulum/), evaluated deterministically
# beside the zoo's benchmark. Writes results/pendulum-check.md, .csv, .png; finished runs are
# reused. SCALE=smoke: two 100-step episodes per algorithm, one seed (seconds). JOBS=N runs at a
# time (default 2); PENDULUM_ARGS passes options, e.g. --algos ddpg sac, --report-only.
# FROM=ledger: the report from the ledger's run records, nothing trained.
PENDULUM_ARGS ?=
.PHONY: pendulum-check
pendulum-check: $(STAMP)
	$(PY) -m reproduction pendulum-check --scale '$(SCALE)' --out results $(if $(FROM),--from $(FROM)) $(if $(JOBS),--jobs $(JOBS)) $(PENDULUM_ARGS)
