# Every target creates .venv on first use and installs the project into it.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: venv test test-fast test-durations demo scene-facts bench clean

venv: $(STAMP)

$(STAMP): setup.cfg pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# `make test` also installs the optional extras whose tests run in CI (each extra's tests say
# so); the default install, `make figure-9` among them, never needs them.
TEST_EXTRAS := test,crosscheck,ray,video,mujoco
COMMA := ,
EXTRAS_STAMP := $(VENV)/.extras-$(subst $(COMMA),-,$(TEST_EXTRAS))

$(EXTRAS_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[$(TEST_EXTRAS)]'
	touch $@

# The whole suite on TEST_WORKERS pytest-xdist workers (2: the CI machine's cores; tests that
# share the session's smoke pipeline stay on one worker, tests/conftest.py). Budget: 8 min of
# pytest on 2 cores; per-module durations and the command that measured them: docs/testing.md.
TEST_WORKERS ?= 2
test: $(EXTRAS_STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadgroup tests

# The inner loop: protocol, math, env, run-directory and bad-input tests; no training, no
# pipelines (budget 90 s). An explicit list, so that it stays fast: a new module joins it only if
# it trains nothing.
FAST_TESTS := test_protocol test_bad_input test_security test_server_process test_objects \
              test_cart_table_env test_cart_table_engines test_algorithms_math test_hyperparams \
              test_run_dir test_physics_profile test_layers test_dispatcher test_executors
test-fast: $(EXTRAS_STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) $(patsubst %,tests/%.py,$(FAST_TESTS))

# `make test`, measured: per-module durations written into docs/testing.md and the suite's time
# into the README (run it on an idle machine: the load average before the run goes with them).
test-durations: $(EXTRAS_STAMP)
	@mkdir -p results; load="$$(cut -d' ' -f1-3 /proc/loadavg)"; \
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadgroup tests --junitxml=results/test-suite.xml; \
	rc=$$?; $(PY) -m bench.suite_durations results/test-suite.xml --load "$$load" \
	  --command "make test-durations (pytest -n $(TEST_WORKERS) --dist loadgroup)" \
	  --write docs/testing.md --readme README.md; exit $$rc

demo: $(STAMP)
	$(PY) -m reproduction demo

# The cart-table's physical facts the docs argue from (engine agreement, the LQR, no force):
# seconds, into results/scene-facts.csv for make publish (docs/engines.md, docs/decisions.md).
scene-facts: $(STAMP)
	$(PY) -m reproduction scene-facts

# Speed, side by side (docs/results.md, Measured speed): every benchmark, or BENCHES="bench_biped ...";
# each output is kept with its machine and load in results/bench/ for make publish.
BENCHES ?=
bench: $(STAMP)
	$(PY) -m bench.run_all --record results/bench $(if $(BENCHES),--only $(BENCHES))

clean:
	rm -rf results

include reproduction/makefile.mk

# Fall probability of the biped over a sweep of ball mass and release height (issue 5):
# waist locked, the classical controllers, and the trained agents: by default every run that
# `make figure-13` (and figure-13-extended, for SAC) left at the scale, all seeds pooled, and SAC
# trained on random impacts (`make ablation-sac`, variant random-impacts); DDPG="DIR ..."
# MBMPC="DIR ..." SAC="DIR ..." SAC_IMPACTS="DIR ..." choose others. SCALE=smoke: its 4 impacts
# (results/smoke/). JOBS=N: N strategies and checkpoints at a time; EXECUTOR=ray: one Ray task
# each (RAY_ADDRESS, else a local instance). FROM=ledger: the agents found in the repo's ledger.
DDPG ?=
MBMPC ?=
SAC ?=
SAC_IMPACTS ?=
.PHONY: fall-probability fall-probability-smoke
fall-probability: $(STAMP)
	$(PY) -m reproduction fall-probability --scale '$(SCALE)' --out results $(if $(FROM),--from $(FROM)) $(if $(DDPG),--ddpg $(DDPG)) $(if $(MBMPC),--mbmpc $(MBMPC)) $(if $(SAC),--sac $(SAC)) $(if $(SAC_IMPACTS),--sac-impacts $(SAC_IMPACTS)) $(if $(JOBS),--jobs $(JOBS)) $(if $(EXECUTOR),--executor $(EXECUTOR))
fall-probability-smoke:
	$(MAKE) fall-probability SCALE=smoke

# Independent cross-check (issue 8 item 4, docs/crosscheck.md): Stable-Baselines3 PPO, SAC, TD3
# and DDPG on our envs, in our runs' step budget, 3 seeds, SB3 defaults and Table 1 values;
# writes results/crosscheck/runs/ (our run-directory format) and results/crosscheck.md. Needs the
# `crosscheck` extra (CPU torch), installed here on first use. SCALE=smoke: one task, PPO and SAC,
# 1 seed, 2 episodes of 30 steps. JOBS=N runs N at a time (spawned workers; default 1).
# CROSSCHECK_ARGS passes options, e.g. --subset (the first paper-scale batch), --tasks biped,
# --report-only.
CROSSCHECK_ARGS ?=
CROSSCHECK_STAMP := $(VENV)/.extras-crosscheck
$(CROSSCHECK_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[crosscheck]'
	touch $@
.PHONY: crosscheck
crosscheck: $(CROSSCHECK_STAMP)
	$(PY) -m reproduction crosscheck --scale '$(SCALE)' --out results $(if $(JOBS),--jobs $(JOBS)) $(CROSSCHECK_ARGS)

# One change at a time (issue 14, docs/extensions.md): why DDPG collapses on the biped (Table 1,
# then one value changed per variant, 3 seeds), and what SAC needs there (2 seeds). Writes
# results/ablation-<study>.md; VARIANTS=a,b narrows; SCALE=smoke exercises the path.
VARIANTS ?=
.PHONY: ablation-ddpg ablation-sac
ablation-ddpg: $(STAMP)
	$(PY) -m reproduction ablation ddpg-biped --scale '$(SCALE)' $(if $(VARIANTS),--variants $(VARIANTS)) $(if $(JOBS),--jobs $(JOBS))
ablation-sac: $(STAMP)
	$(PY) -m reproduction ablation sac-biped --scale '$(SCALE)' $(if $(VARIANTS),--variants $(VARIANTS)) $(if $(JOBS),--jobs $(JOBS))

# The supplementary video regenerated (issue 11, reproduction/studies/video.py): the biped struck by the
# scene's ball, filmed through the remote API's vision sensor, waist locked / model-ZMP / one run
# per algorithm that `make figure-13` left (paper-scale, else smoke; none: the classical two, and
# it says so; FROM=ledger: the ledger's policy exports), side by side. Writes
# results/video-biped.mp4 and .gif, and video-biped.json (what each panel did); needs the `video` extra,
# installed here on first use. VIDEO_ARGS passes options, e.g. --task cart-table-1,
# --run DIR, --ball-mass 3.8 --release-angle 15, --sim tcp://host:23000.
VIDEO_ARGS ?=
VIDEO_STAMP := $(VENV)/.extras-video
$(VIDEO_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[video]'
	touch $@
.PHONY: video
video: $(VIDEO_STAMP)
	$(PY) -m reproduction video --out results $(if $(FROM),--from $(FROM)) $(if $(SIM),--sim $(firstword $(subst $(COMMA), ,$(SIM)))) $(if $(SIM_KEYS),--sim-keys $(SIM_KEYS)) $(VIDEO_ARGS)

# The transfer matrix (issue 13, reproduction/studies/transfer.py, docs/engines.md): each classical
# controller and each trained biped agent (the runs `make figure-13` left at the scale, on pybullet
# and with ENGINE=mujoco; TRANSFER_AGENTS="DIR ..." chooses others) evaluated on every engine under the
# perturbations a real robot brings. Needs the `mujoco` extra, installed here on first use.
# SCALE=smoke: the 4 smoke impacts per cell (CI); paper: the 112 of the fall-probability sweep.
# Finished cells are kept in transfer.csv: run it again to go on after an interruption.
# JOBS=N: N cells at a time (a worker and an embedded server each); EXECUTOR=ray: one Ray task a
# cell. At paper scale MB-MPC's cells take every 4th impact (28; --planner-stride K changes it).
# TRANSFER_ARGS passes options, e.g. --report-only (the report from the cells on disk), --fresh.
TRANSFER_ARGS ?=
TRANSFER_AGENTS ?=
MUJOCO_STAMP := $(VENV)/.extras-mujoco
$(MUJOCO_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[mujoco]'
	touch $@
.PHONY: transfer
transfer: $(MUJOCO_STAMP)
	$(PY) -m reproduction transfer --scale '$(SCALE)' --out results $(if $(FROM),--from $(FROM)) $(if $(TRANSFER_AGENTS),--agent $(TRANSFER_AGENTS)) $(if $(JOBS),--jobs $(JOBS)) $(if $(EXECUTOR),--executor $(EXECUTOR)) $(TRANSFER_ARGS)

# The evidence ledger (issue 26, ledger/README.md): every complete run and study data file of
# results/ (SCALE=paper: outside the smoke trees) checked and added to ledger/, never over an
# entry (a differing copy goes beside it, and is said); PUBLISH_ARGS=--dry-run checks only.
PUBLISH_ARGS ?=
.PHONY: publish
publish: $(STAMP)
	$(PY) -m reproduction publish --scale '$(SCALE)' --out results $(PUBLISH_ARGS)

# Cross-machine reproducibility (issue 26 item 6, reproduction/studies/recheck.py): the first
# EPISODES (default 5) of chosen ledger runs trained again here and compared with the ledger's;
# RUNS="cart-table-1/ddpg/seed1 ..." chooses them; CPU_KERNELS=avx retrains with the numpy kernels
# of a CPU without AVX2/FMA, emulated (client/cpu_kernels.py). Writes results/recheck.md and .csv.
RUNS ?=
EPISODES ?=
CPU_KERNELS ?=
.PHONY: recheck
recheck: $(STAMP)
	$(PY) -m reproduction recheck --out results $(if $(RUNS),--runs $(RUNS)) $(if $(EPISODES),--episodes $(EPISODES)) $(if $(CPU_KERNELS),--cpu-kernels $(CPU_KERNELS)) $(if $(JOBS),--jobs $(JOBS))

# The published results regenerated from the ledger (issue 26 item 4, reproduction/studies/docs.py):
# every block between <!-- ledger: ... --> and <!-- /ledger --> in README.md and docs/*.md;
# `make docs-check` (in make test) fails, naming the block, when one differs from the ledger's.
.PHONY: docs docs-check
docs: $(STAMP)
	$(PY) -m reproduction docs
docs-check: $(STAMP)
	$(PY) -m reproduction docs --check

# Fault injection (issue 24, docs/decisions.md, Run directories survive crashes): SIGKILL a DDPG
# trainer at random moments (after a row, inside a checkpoint write, at a random time) KILLS
# times, resume it each time, and print the kills and the lost, doubled or differing episodes
# against an uninterrupted run of the same seed (exit 1 unless all are zero). Several minutes.
KILLS ?= 60
.PHONY: soak-resume
soak-resume: $(STAMP)
	$(PY) -m bench.soak_resume --kills $(KILLS)
