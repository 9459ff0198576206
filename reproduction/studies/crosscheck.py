"""Independent cross-check (issue 8, item 4): Stable-Baselines3 trained on OUR environments.

    python -m reproduction crosscheck [--scale paper|smoke] [--out results] [--subset]
        [--tasks T ...] [--algos ppo sac td3 ddpg] [--configs defaults table1] [--seeds 1 2 3]
        [--report-only] [--from results|ledger] [--no-progress]

SB3's PPO, SAC, TD3 and DDPG learn on ``client.tasks.TASKS[task].make_env(...)``: the same
Gymnasium envs as our six algorithms, each over the wire to its own embedded sim server. If SB3,
with the same values, does clearly better than ours, ours has a defect to find; if it does no
better, the limit is the task or the budget.

- Budget: ``reproduction.core.runs.paper_scale(task, algo)`` episodes × max steps of OUR run of the
  same algorithm on the task, as SB3 total timesteps; for an algorithm we do not train on the
  task (SAC and TD3 everywhere, PPO on the biped) the budget of our DDPG there.
- Two configurations: ``defaults`` (SB3's own) and ``table1`` (Table 1's DDPG values where
  they map: learning rate, γ, τ, batch, buffer, actor/critic layer sizes; read from
  ``hyperparams/biped/ddpg.yaml``; on the cart-table, which has no Table 1, the biped's values,
  stated as such). ``MAPPING`` says which SB3 argument each value goes to.
- Common to both: actions rescaled to [−1, 1] (``RescaleAction``, as SB3's docs ask for a
  continuous action space), Gaussian action noise σ = 0.1 for TD3/DDPG (SB3's default is no
  noise at all; 0.1 is its docs' example and rl-baselines3-zoo's), one torch thread, CPU.
- Episode k of seed s resets the env with ``episode_seed(s, k)``, the same starts as our run of
  that seed (task 2's random initial angle).
- Each run writes OUR run-directory format (``client.run_dir``) to
  ``<out>/crosscheck/runs/<task>/sb3-<algo>-<config>/seed<N>/``: ``episodes.csv`` with
  ``CSV_COLUMNS`` (one row per finished episode, running score by ``running_score``, cumulative
  wall and sim time) and ``run.json`` (status, algorithm label, config with sources, seed,
  versions). So ``reproduction.core.runs.load_episodes(<out>/crosscheck, specs(...))`` reads them as
  it reads ours. A complete run with the same config and budget is reused; any other is rerun
  from the start (SB3 runs have no checkpoint here).
- Report: ``<out>/crosscheck.md``. Per task: final score (``stats.final_score``: mean of the last 10 % of a run's episodes)
  over seeds as IQM with a 95 % bootstrap CI (``reproduction.report.stats``), SB3 against ours (read
  from ``<out>/runs/<task>/<algo>/seed<N>/``; "not run" where absent), and a verdict per pair.

``--from ledger``: no training; the report from the runs the evidence ledger holds (SB3's under
``ledger/crosscheck/runs/``, ours under ``ledger/runs/``), written under ``--out``; it says how
much of the grid is in (the grid accumulates there piece by piece, each piece published with
``make publish``).

``--scale smoke``: cart-table task 2, PPO and SAC with defaults, seed 1, 2 episodes of 30 steps
(CI; output under ``<out>/smoke/``). ``--subset``: the first paper-scale batch of
docs/crosscheck.md (biped with Table 1 values for DDPG, TD3, SAC; cart-table task 2 with
defaults for PPO and SAC; seeds 1–3).
"""
from __future__ import annotations

import argparse
import csv
import json
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from client import hparams
from client import run_dir as rd
from client.tasks import FAMILIES, TASKS
from reproduction.core import runs
from reproduction.core import reference
from reproduction.core.reference import baseline_episodes
from reproduction.execute import executors
from reproduction.execute.jobs import take_back_sigint
from reproduction.studies import protocol
from reproduction.report.tables import markdown_table
from reproduction.report import verdicts
from reproduction.report.stats import (FINAL_FRACTION, N_BOOTSTRAP, final_score, final_window,
                                       summarize)

try:
    from client.rollout import episode_seed
except ImportError:                                  # older tree: it lived in client.train
    from client.train import episode_seed

ALGOS = ("ppo", "sac", "td3", "ddpg")
CONFIGS = ("defaults", "table1")
SEEDS = (1, 2, 3)
BOOTSTRAP_SEED = 0
MATERIAL = verdicts.COMPARISON.material_fraction   # a 'clear' difference's share of the gap
MIN_RUNS = verdicts.COMPARISON.min_runs            # fewer runs than this: no verdict
SUBDIR = "crosscheck"
REPORT = "crosscheck.md"
TD3_DDPG_NOISE_SIGMA = 0.1  # in [-1, 1] action units
SMOKE = {"tasks": ("cart-table-2",), "algos": ("ppo", "sac"), "configs": ("defaults",),
         "seeds": (1,), "episodes": 2, "max_steps": 30}
# docs/crosscheck.md: what ran first at paper scale (the full grid exceeds the CPU budget)
SUBSET = (("biped", ("ddpg", "td3", "sac"), "table1"),
          ("cart-table-2", ("ppo", "sac"), "defaults"))

SB3_CLASS = {"ppo": "PPO", "sac": "SAC", "td3": "TD3", "ddpg": "DDPG"}
# Table 1 key (hyperparams/biped/ddpg.yaml) -> SB3 argument, per algorithm. PPO has no tau and
# no replay buffer; its "batch" is the minibatch of each epoch.
MAPPING = {
    "lr_actor": {a: "learning_rate" for a in ALGOS},
    "gamma": {a: "gamma" for a in ALGOS},
    "tau": {"sac": "tau", "td3": "tau", "ddpg": "tau"},
    "batch_size": {a: "batch_size" for a in ALGOS},
    "buffer_size": {"sac": "buffer_size", "td3": "buffer_size", "ddpg": "buffer_size"},
    "actor_hidden": {"ppo": "policy_kwargs.net_arch.pi", "sac": "policy_kwargs.net_arch.pi",
                     "td3": "policy_kwargs.net_arch.pi", "ddpg": "policy_kwargs.net_arch.pi"},
    "critic_hidden": {"ppo": "policy_kwargs.net_arch.vf", "sac": "policy_kwargs.net_arch.qf",
                      "td3": "policy_kwargs.net_arch.qf", "ddpg": "policy_kwargs.net_arch.qf"},
}


# ----------------------------------------------------------------------------- what to run

@dataclass(frozen=True)
class Job:
    task: str
    algo: str          # ppo | sac | td3 | ddpg
    config: str        # defaults | table1
    seed: int
    episodes: int      # of the budget (ours)
    max_steps: int
    budget_from: str   # our algorithm whose paper_scale gives the budget ("smoke" at smoke scale)

    @property
    def label(self) -> str:
        return run_label(self.algo, self.config)

    @property
    def total_timesteps(self) -> int:
        return self.episodes * self.max_steps

    @property
    def name(self) -> str:
        return f"{self.task}/{self.label}/seed{self.seed}"


def run_label(algo: str, config: str) -> str:
    """The run-group name on disk, also used as the ``algo`` of a ``runs.RunSpec``."""
    return f"sb3-{algo}-{config}"


def display_label(algo: str, config: str) -> str:
    return f"SB3 {SB3_CLASS[algo]} ({'Table 1 values' if config == 'table1' else 'defaults'})"


def budget(task: str, algo: str) -> tuple[int, int, str]:
    """(episodes, max steps, our algorithm it comes from) for SB3 ``algo`` on ``task``."""
    ours = algo if algo in FAMILIES[TASKS[task].family.name].algorithms else "ddpg"
    episodes, steps = runs.paper_scale(task, ours)
    return episodes, steps, ours


def jobs(scale: str, tasks=None, algos=None, configs=None, seeds=None,
         subset: bool = False) -> list[Job]:
    if scale == "smoke":
        tasks, algos = tasks or SMOKE["tasks"], algos or SMOKE["algos"]
        configs, seeds = configs or SMOKE["configs"], seeds or SMOKE["seeds"]
    elif scale != "paper":
        raise ValueError(f"scale must be 'paper' or 'smoke', not {scale!r}")
    if subset:
        grid = [(t, a, c) for t, group, c in SUBSET for a in group]
    else:
        grid = [(t, a, c) for t in (tasks or TASKS) for a in (algos or ALGOS)
                for c in (configs or CONFIGS)]
    grid = [(t, a, c) for t, a, c in grid if (tasks is None or t in tasks)
            and (algos is None or a in algos) and (configs is None or c in configs)]
    out = []
    for task, algo, config in grid:
        if scale == "smoke":
            episodes, steps, source = SMOKE["episodes"], SMOKE["max_steps"], "smoke"
        else:
            episodes, steps, source = budget(task, algo)
        out += [Job(task, algo, config, s, episodes, steps, source) for s in (seeds or SEEDS)]
    return out


def specs(scale: str = "paper", **kw: Any) -> list[runs.RunSpec]:
    """The runs as ``reproduction.core.runs.RunSpec`` (algo = ``sb3-<algo>-<config>``), for
    ``runs.load_episodes(crosscheck_root(...), specs(...))``."""
    return [runs.RunSpec(j.task, j.label, j.seed, j.episodes, j.max_steps) for j in jobs(scale, **kw)]


def crosscheck_root(scale: str, out: Path | None = None) -> Path:
    return runs.scale_root(scale, out) / SUBDIR


# ----------------------------------------------------------------------------- SB3 config

def table1_values() -> dict[str, dict]:
    """Table 1's DDPG values with their sources, from hyperparams/biped/ddpg.yaml."""
    hp = hparams.load("biped", "ddpg")
    return {k: {"value": hp.params[k], "source": hp.sources.get(f"params.{k}", "Table 1")}
            for k in MAPPING}


def sb3_kwargs(job: Job) -> tuple[dict, dict]:
    """(keyword arguments for the SB3 class, the same as recorded values with sources)."""
    kwargs: dict[str, Any] = {"seed": job.seed, "device": "cpu", "verbose": 0}
    record: dict[str, dict] = {}
    arch: dict[str, list[int]] = {}
    if job.config == "table1":
        where = "the biped's Table 1, reused on the cart-table (no Table 1 there)" \
            if TASKS[job.task].family.name != "biped" else "Table 1"
        for key, entry in table1_values().items():
            target = MAPPING[key].get(job.algo)
            if target is None:
                continue
            value = entry["value"]
            if target.startswith("policy_kwargs.net_arch."):
                arch[target.rsplit(".", 1)[1]] = [int(value)]
            else:
                kwargs[target] = value
            record[target] = {"value": [int(value)] if target.startswith("policy_kwargs") else value,
                              "source": f"{where}: {key} ({entry['source']})"}
        if arch:
            kwargs["policy_kwargs"] = {"net_arch": arch}
    if job.algo == "ppo":
        # PPO collects n_steps before its first update: never more than the whole budget
        n_steps = 2048
        if job.total_timesteps < n_steps:
            kwargs["n_steps"] = job.total_timesteps
            record["n_steps"] = {"value": job.total_timesteps,
                                 "source": "the budget is shorter than SB3's n_steps 2048"}
            batch = int(kwargs.get("batch_size", 64))
            if batch > job.total_timesteps:
                kwargs["batch_size"] = job.total_timesteps
                record["batch_size"] = {"value": job.total_timesteps,
                                        "source": "no larger than n_steps"}
    else:
        if job.total_timesteps <= 100:   # smoke: let the learner learn at all
            kwargs["learning_starts"] = job.total_timesteps // 2
            record["learning_starts"] = {"value": job.total_timesteps // 2,
                                         "source": "smoke budget shorter than SB3's 100"}
    return kwargs, record


def build_model(job: Job, env: gym.Env) -> Any:
    import stable_baselines3 as sb3
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.noise import NormalActionNoise

    kwargs, _ = sb3_kwargs(job)
    if job.algo in ("td3", "ddpg"):
        dim = int(np.prod(env.action_space.shape))
        kwargs["action_noise"] = NormalActionNoise(np.zeros(dim), TD3_DDPG_NOISE_SIGMA * np.ones(dim))
    model = getattr(sb3, SB3_CLASS[job.algo])("MlpPolicy", env, **kwargs)
    # The episodes are recorded by EpisodeRecorder; SB3's own default logger would write nothing
    # but leave an empty tempdir/SB3-<date> folder behind on every run.
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def effective_config(model: Any) -> dict:
    """What the model actually runs with (defaults included), for run.json."""
    keys = ("learning_rate", "gamma", "tau", "batch_size", "buffer_size", "learning_starts",
            "n_steps", "n_epochs", "gae_lambda", "clip_range", "ent_coef", "train_freq",
            "gradient_steps", "policy_delay", "target_policy_noise")
    out = {}
    for k in keys:
        if hasattr(model, k):
            v = getattr(model, k)
            out[k] = v if isinstance(v, (int, float, str, bool)) or v is None else repr(v)
    out["net_arch"] = getattr(model.policy, "net_arch", None)
    if hasattr(model.policy, "activation_fn"):
        out["activation_fn"] = getattr(model.policy.activation_fn, "__name__", repr(model.policy.activation_fn))
    out["action_noise"] = repr(getattr(model, "action_noise", None))
    return json.loads(json.dumps(out, default=str))


# ----------------------------------------------------------------------------- episodes

class EpisodeRecorder(gym.Wrapper):
    """Our episodes.csv, written as SB3 trains (the role of SB3's Monitor): one row per finished
    episode, flushed. Resets use ``episode_seed(run seed, k)`` whatever seed SB3 passes, so episode
    k starts as in our run of the same seed. An episode cut by the end of the budget is not
    written (as Monitor)."""

    def __init__(self, env: gym.Env, run_seed: int, csv_file: Any) -> None:
        super().__init__(env)
        self.run_seed = int(run_seed)
        self.writer = csv.writer(csv_file)
        self.file = csv_file
        self.writer.writerow(rd.CSV_COLUMNS)
        self.episode = 0          # of the episode in progress
        self.done = 0             # finished episodes
        self.total_steps = 0
        self.scores: list[float] = []
        self.lengths: list[int] = []
        self._t0: float | None = None
        self._state = {"running_score": None, "wall_time_s": 0.0, "sim_time_s": 0.0}
        self._score, self._steps = 0.0, 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if self._t0 is None:
            self._t0 = time.perf_counter()
        self.episode += 1
        self._score, self._steps = 0.0, 0
        return self.env.reset(seed=episode_seed(self.run_seed, self.episode), options=options)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._score += float(reward)
        self._steps += 1
        self.total_steps += 1
        if terminated or truncated:
            sim_time = float(info.get("sim_time", self._steps * getattr(self.env.unwrapped, "dt", 0.01)))
            self.done += 1
            self._state = {"running_score": rd.running_score(self._state["running_score"], self._score),
                           "wall_time_s": time.perf_counter() - self._t0,
                           "sim_time_s": self._state["sim_time_s"] + sim_time}
            self.writer.writerow(rd.csv_row(self._state, self.done, self._steps, self._score))
            self.file.flush()
            self.scores.append(self._score)
            self.lengths.append(self._steps)
        return obs, reward, terminated, truncated, info


def versions() -> dict[str, str]:
    from importlib import metadata
    out = rd.versions()
    for pkg in ("torch", "stable-baselines3"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


def _manifest(job: Job, record: dict) -> dict:
    return {"algorithm": job.label, "label": display_label(job.algo, job.config),
            "library": "stable-baselines3", "sb3_algorithm": SB3_CLASS[job.algo],
            "config": job.config, "task": job.task, "task_family": TASKS[job.task].family.name,
            "seed": job.seed, "episodes": job.episodes, "max_episode_steps": job.max_steps,
            "budget": {"total_timesteps": job.total_timesteps, "episodes": job.episodes,
                       "max_episode_steps": job.max_steps, "from": job.budget_from,
                       "source": ("smoke scale" if job.budget_from == "smoke" else
                                  f"reproduction.core.runs.paper_scale({job.task!r}, {job.budget_from!r}): "
                                  "episodes x max steps of our run")},
            "hyperparameters": {"params": record},
            "common": {"action_rescale": "gymnasium RescaleAction to [-1, 1]",
                       "action_noise": (f"NormalActionNoise sigma {TD3_DDPG_NOISE_SIGMA} (SB3 docs' "
                                        "example, rl-baselines3-zoo)" if job.algo in ("td3", "ddpg")
                                        else None),
                       "torch_threads": 1, "device": "cpu",
                       "episode_reset_seed": "client.rollout.episode_seed(seed, k)"},
            "versions": versions(), "git_commit": rd.git_commit(), "machine": rd.machine(),
            "status": "running",
            "episodes_done": 0, "total_steps": 0, "total_wall_time_s": 0.0, "message": None}


def is_done(out: Path, job: Job) -> bool:
    """A complete run of this job, with the same budget and config, is on disk."""
    try:
        m = rd.read_manifest(out)
    except rd.DamagedRun:
        return False
    if not m or m.get("status") != "complete" or not rd.has_episodes(out):
        return False
    _, record = sb3_kwargs(job)
    return (m.get("budget", {}).get("total_timesteps") == job.total_timesteps
            and m.get("max_episode_steps") == job.max_steps
            and m.get("hyperparameters", {}).get("params") == json.loads(json.dumps(record)))


def train(job: Job, root: Path, log=print) -> dict:
    """One SB3 run into ``root/runs/<task>/<label>/seed<N>``; returns its run.json."""
    import torch

    out = runs.run_dir(root, job.task, job.label, job.seed)
    if is_done(out, job):
        log(f"crosscheck: {job.name}: complete, reused")
        return rd.read_manifest(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    _, record = sb3_kwargs(job)
    run = _manifest(job, record)
    rd.write_json(out / rd.MANIFEST, run)
    env = base = None
    t0 = time.perf_counter()
    log(f"crosscheck: {job.name}: {job.total_timesteps} steps ...")
    try:
        with open(out / rd.EPISODES, "w", newline="") as f:
            base = TASKS[job.task].make_env(sim=None, max_episode_steps=job.max_steps)
            run.update(engine=base.engine, server_address=base.address, spaces=rd.env_spaces(base))
            ones = np.ones(base.action_space.shape, dtype=np.float32)
            env = EpisodeRecorder(gym.wrappers.RescaleAction(base, -ones, ones), job.seed, f)
            model = build_model(job, env)
            run["sb3_config"] = effective_config(model)
            rd.write_json(out / rd.MANIFEST, run)
            model.learn(total_timesteps=job.total_timesteps, progress_bar=False)
            run["status"] = "complete"
    except (KeyboardInterrupt, _Terminated) as e:
        run["status"], run["message"] = "interrupted", f"interrupted ({e or 'SIGINT'}); rerun starts over"
        raise
    except Exception as e:
        run["status"], run["message"] = "failed", f"{type(e).__name__}: {e}"
        raise
    finally:
        if env is not None:
            run.update(episodes_done=env.done, total_steps=env.total_steps,
                       total_wall_time_s=time.perf_counter() - t0)
        if base is not None:
            try:
                base.close()
            except Exception:
                pass
        rd.write_json(out / rd.MANIFEST, run)
    n = run["episodes_done"]
    log(f"crosscheck: {job.name}: {n} episodes, {run['total_steps']} steps in "
        f"{run['total_wall_time_s']:.0f} s ({run['total_steps'] / max(run['total_wall_time_s'], 1e-9):.0f}"
        f" steps/s), final score {final_score(env.scores) if env.scores else float('nan'):.1f}")
    return run


def mark_interrupted(root: Path, job_list: list[Job]) -> list[str]:
    """Every run of ``job_list`` whose run.json still says ``running`` after a stop is marked
    ``interrupted``: a spawned worker is terminated by its parent without reaching ``train``'s
    own handler, and a run left ``running`` would look in progress forever. Returns their names."""
    stopped = []
    for job in job_list:
        out = runs.run_dir(root, job.task, job.label, job.seed)
        try:
            m = rd.read_manifest(out)
        except rd.DamagedRun:
            continue
        if m and m.get("status") == "running":
            m.update(status="interrupted", message="interrupted (its worker was stopped); "
                     "rerun starts over")
            rd.write_json(out / rd.MANIFEST, m)
            stopped.append(job.name)
    return stopped


class _Terminated(Exception):
    pass


def _on_sigterm(signum: int, frame: Any) -> None:
    raise _Terminated("SIGTERM")


# ----------------------------------------------------------------------------- report

def _finals(root: Path, run_specs: list[runs.RunSpec]) -> dict[tuple[str, str], dict]:
    """(task, algo) -> {finals: [...], seeds, steps, episodes, last_len, wall} of complete runs."""
    try:
        df = runs.load_episodes(root, run_specs)
    except FileNotFoundError:
        return {}
    out: dict[tuple[str, str], dict] = {}
    for (task, algo), g in df.groupby(["task", "algorithm"], sort=False):
        entry = {"finals": [], "seeds": [], "steps": [], "episodes": [], "last_len": [], "wall": []}
        for seed, r in g.groupby("seed"):
            r = r.sort_values("episode")
            entry["finals"].append(final_score(r["score"]))
            entry["seeds"].append(int(seed))
            entry["steps"].append(int(r["steps"].sum()))
            entry["episodes"].append(len(r))
            entry["last_len"].append(float(r["steps"].iloc[-final_window(len(r)):].mean()))
            entry["wall"].append(float(r["total_wall_time_s"].iloc[0]))
        out[(task, algo)] = entry
    return out


def _ours_specs(tasks: list[str]) -> list[runs.RunSpec]:
    """Our paper-scale runs of the tasks, each once (a run is in a figure's group and in its
    extension's: loaded twice, its episodes would count twice)."""
    out = []
    for group in runs.GROUPS:
        out += [s for s in runs.specs(group, "paper") if s.task in tasks]
    return list(dict.fromkeys(out))


def _summ(entry: dict):
    return summarize(entry["finals"], seed=BOOTSTRAP_SEED)


def _verdict(sb3: Any, ours: Any, same_values: bool, who: str, whom: str,
             lines: dict[str, float] | None = None) -> str:
    """'Clearly' better or worse (``report.verdicts.compare``: disjoint bootstrap CIs AND, when
    the do-nothing and classical scores are known, an IQM difference of at least
    ``COMPARISON.material_fraction`` of the gap between them, else a difference of a step or two
    per episode would count), in the report's words."""
    head = f"{who} vs our {whom}: "
    gap = abs(lines["classical"] - lines["do-nothing"]) if lines and len(lines) == 2 else None
    c = verdicts.compare(sb3, ours, gap)
    if c.verdict == "too few runs":
        return head + "too few runs for a verdict"
    tail = ""
    both_fail = bool(lines and "do-nothing" in lines
                     and max(sb3.point, ours.point) < lines["do-nothing"])
    if both_fail:
        tail = f"; neither beats the do-nothing policy ({lines['do-nothing']:.0f})"
    if c.verdict == "better":
        if same_values and both_fail:
            # Two learners that both end below doing nothing differ in how they fail; that
            # one fails less badly is no sign of a defect in the other (docs/crosscheck.md).
            return (head + "SB3 does clearly better with the same values" + tail
                    + ": **a difference between two failures, not a defect of ours shown**")
        what = ("**SB3 does clearly better with the same values: a defect of ours to find**"
                if same_values else "SB3 does clearly better (the values differ)")
        return head + what + tail
    if c.verdict == "worse":
        return head + "SB3 does clearly worse" + tail
    why = ("CIs overlap" if not c.disjoint else
           f"CIs disjoint but the difference, {sb3.point - ours.point:+.0f}, is under "
           f"{MATERIAL:.0%} of the do-nothing-to-classical gap ({gap:.0f})")
    return (head + f"no clear difference ({why}): the limit is the task, the values or the "
            "budget, not our implementation" + tail)


# our algorithm -> SB3 algorithm of the same name, and whether the values are the same. Our
# extensions (SAC) too, where the ledger has their runs of the task.
def _pairs(task: str) -> list[tuple[str, str, str, bool]]:
    family = TASKS[task].family.name
    pairs = []
    for ours in FAMILIES[family].algorithms + FAMILIES[family].extensions:
        if ours in ALGOS:
            for config in CONFIGS:
                same = family == "biped" and ours == "ddpg" and config == "table1"
                pairs.append((ours, ours, config, same))
    return pairs


def baseline_scores(task: str, max_steps: int, root: Path) -> dict[str, tuple[str, float]]:
    """role -> (policy name, mean score) of the do-nothing and classical policies on our
    episodes 1..10 of seed 1 (``reference.baseline_episodes``, cached in root with the figures'
    baselines; one episode stands for all where the start is fixed)."""

    table, note = baseline_episodes(root, [runs.RunSpec(task, "baselines", 1, 10, max_steps)],
                                    progress=lambda _m: None)
    if table is None:
        raise RuntimeError(note)
    return {role: (str(t["policy"].iloc[0]), float(t["score"].mean()))
            for role, t in table.groupby("role", sort=False)}


def report(out: Path, scale: str, job_list: list[Job], command: str,
           baselines: bool = True, log=print, source: Path | None = None) -> str:
    """Write <scale root of out>/crosscheck.md, from the runs under ``source`` (default ``out``:
    a results root, or the evidence ledger), and return its text."""
    text = "\n".join(["# Cross-check: Stable-Baselines3 on our environments", "",
                      f"Made by `{command}`. " + " ".join(_method(scale, source or out)), "",
                      *sections(source or out, scale, job_list, baselines)]).rstrip() + "\n"
    path = runs.scale_root(scale, out) / REPORT
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    log(f"crosscheck: wrote {path}")
    return text


def _method(scale: str, source: Path) -> list[str]:
    root, ours_root = crosscheck_root(scale, source), runs.scale_root(scale, source)
    return [
        f"Final score = mean score of a run's last {FINAL_FRACTION:.0%} of "
        f"episodes (at least one); per row, the IQM over seeds with a 95 % percentile bootstrap "
        f"CI over runs ({N_BOOTSTRAP} resamples, seed {BOOTSTRAP_SEED}; `reproduction/report/stats.py`). Budget = our "
        "run's episodes × max steps (SAC, TD3, and PPO on the biped: our DDPG's). Ours: "
        f"`{ours_root / 'runs'}/<task>/<algo>/seed<N>/`; SB3: `{root / 'runs'}/<task>/sb3-<algo>-<config>/seed<N>/`. "
        "Verdicts: \"clearly\" better or worse needs disjoint CIs and an IQM difference of at least "
        f"{MATERIAL:.0%} of the gap between the do-nothing and classical policies. "
        "See docs/crosscheck.md for the configurations."]


def grid_progress(source: Path, scale: str, job_list: list[Job]) -> tuple[int, int]:
    """(complete runs under ``source``, runs in ``job_list``): how much of a grid is in."""
    root = crosscheck_root(scale, source)
    return sum(is_done(runs.run_dir(root, j.task, j.label, j.seed), j) for j in job_list), len(job_list)


def sections(source: Path, scale: str, job_list: list[Job], baselines: bool = True) -> list[str]:
    """The report's body: how much of the grid is in, then per task the table of SB3's and our
    runs found under ``source`` (a results root or the ledger; only read) and the verdicts."""
    root = crosscheck_root(scale, source)
    ours_root = runs.scale_root(scale, source)
    tasks = list(dict.fromkeys(j.task for j in job_list))
    theirs = _finals(root, [runs.RunSpec(j.task, j.label, j.seed, j.episodes, j.max_steps)
                            for j in job_list])
    ours = _finals(ours_root, _ours_specs(tasks)) if scale == "paper" else {}
    done, total = grid_progress(source, scale, job_list)
    lines = [f"**{done} of the {total} SB3 runs of this grid are in**" +
             (" (the rows below say which are not run yet)." if done < total else "."), ""]
    with reference.read_only_cache(runs.scale_root(scale, source), root) as cache:
        lines += _task_sections(tasks, job_list, theirs, ours, ours_root, scale,
                                cache if baselines else None)
    return lines


def _task_sections(tasks, job_list, theirs, ours, ours_root, scale, cache) -> list[str]:
    lines: list[str] = []
    for task in tasks:
        tjobs = [j for j in job_list if j.task == task]
        max_steps = tjobs[0].max_steps
        lines += [f"## {TASKS[task].label} (`{task}`)", ""]
        table: list[list[object]] = []
        summaries: dict[tuple[str, str], Any] = {}
        for algo, config in dict.fromkeys((j.algo, j.config) for j in tjobs):
            label = run_label(algo, config)
            e = theirs.get((task, label))
            name = display_label(algo, config)
            if e is None:
                table.append([name, 0, "not run"] + [""] * 5)
                continue
            s = summaries[("sb3", label)] = _summ(e)
            table.append(_row(name, e, s))
        family = FAMILIES[TASKS[task].family.name]
        for algo in family.algorithms + family.extensions:
            if scale != "paper":
                break
            e = ours.get((task, algo))
            name = f"ours: {runs.ALGO_LABELS.get(algo, algo)}"
            if e is None:
                if algo in family.algorithms:     # an extension not run is not a gap of the grid
                    table.append([name, 0, "not run"] + [""] * 5)
                continue
            s = summaries[("ours", algo)] = _summ(e)
            table.append(_row(name, e, s))
        refs: dict[str, float] = {}
        if cache is not None:
            try:
                for role, (pname, score) in baseline_scores(task, max_steps, cache).items():
                    refs[role] = score
                    table.append([f"{role}: {pname}", "–", f"{score:.1f}"] + [""] * 5)
            except Exception as exc:   # noqa: BLE001 - the report stands without them
                table.append(["baselines", "–", f"not computed: {type(exc).__name__}: {exc}"]
                             + [""] * 5)
        lines += markdown_table(["agent", "runs", "final score, IQM [95 % CI]", "per-run finals",
                                 "episodes", "steps", "mean length, last 10 %",
                                 "wall per run (s)"], table)
        lines.append("")
        verdicts = []
        for ours_algo, algo, config, same in _pairs(task):
            a, b = summaries.get(("sb3", run_label(algo, config))), summaries.get(("ours", ours_algo))
            if a is not None and b is not None:
                verdicts.append("- " + _verdict(a, b, same, display_label(algo, config),
                                                runs.ALGO_LABELS.get(ours_algo, ours_algo)
                                                + (" (same Table 1 values)" if same else
                                                   " (its own values)"), refs))
        # the best of each among the agents with enough runs for a verdict (a grid's agent
        # with one run in so far would otherwise take the comparison and void it)
        enough = {k: v for k, v in summaries.items() if v.n >= MIN_RUNS}
        sb3_best = max(((k, v) for k, v in enough.items() if k[0] == "sb3"),
                       key=lambda kv: kv[1].point, default=None)
        ours_best = max(((k, v) for k, v in enough.items() if k[0] == "ours"),
                        key=lambda kv: kv[1].point, default=None)
        if sb3_best and ours_best:
            verdicts.append("- best of each: " + _verdict(
                sb3_best[1], ours_best[1], False, _name(sb3_best[0][1]),
                runs.ALGO_LABELS.get(ours_best[0][1], ours_best[0][1]), refs))
        if not ours and scale == "paper":
            verdicts.append("- ours: not run (no complete runs under "
                            f"`{ours_root / 'runs' / task}`): no verdict")
        lines += verdicts + [""]
    return lines


def _name(label: str) -> str:
    _, algo, config = label.split("-", 2)
    return display_label(algo, config)


def _row(name: str, e: dict, s: Any) -> list[object]:
    finals = ", ".join(f"{v:.0f}" for v in e["finals"])
    return [name, s.n, s.format(1), finals, int(np.mean(e["episodes"])), int(np.mean(e["steps"])),
            f"{np.mean(e['last_len']):.0f}", f"{np.mean(e['wall']):.0f}"]


def _seeds_on_disk(root: Path, task: str, algo: str) -> list[int]:
    return sorted(int(d.name[4:]) for d in (root / "runs" / task / algo).glob("seed*")
                  if d.name[4:].isdigit())


def saturation_lines(source: Path, task: str = "biped") -> list[str]:
    """Every DDPG-family run of ``task`` that ``source`` holds (ours at every seed on disk, not
    only the figure's; SB3's DDPG and TD3 in both configurations): per run, its final score and
    the mean length of its last episodes, then the cross-check's rule on SB3's DDPG with Table 1's
    values against ours at all those seeds. On the biped every one of these actors ends pinned at
    one bound of the waist's velocity, and which bound it is decides the episode's length."""
    root, ours_root = crosscheck_root("paper", source), runs.scale_root("paper", source)
    episodes, max_steps, _ = budget(task, "ddpg")
    agents = [("ours: DDPG", ours_root, "ddpg")] + [
        (display_label(algo, config), root, run_label(algo, config))
        for algo in ("ddpg", "td3") for config in CONFIGS]
    table, found = [], {}
    for name, where, label in agents:
        seeds = _seeds_on_disk(where, task, label)
        e = _finals(where, [runs.RunSpec(task, label, seed, episodes, max_steps) for seed in seeds])
        e = e.get((task, label))
        if e is None:
            continue
        found[label] = e
        table.append([name, len(e["seeds"]), ", ".join(
            f"{seed}: {final:.0f} ({length:.0f})"
            for seed, final, length in zip(e["seeds"], e["finals"], e["last_len"]))])
    if not table:
        return ["(no DDPG-family runs of this task in the ledger)"]
    lines = markdown_table(["agent", "runs", "seed: final score (mean length of the last 10 % of "
                            "episodes, steps)"], table)
    sb3, ours = found.get(run_label("ddpg", "table1")), found.get("ddpg")
    if sb3 and ours:
        with reference.read_only_cache(ours_root, root) as cache:
            base = {role: score for role, (_, score) in
                    baseline_scores(task, max_steps, cache).items()}
        lines += ["", "- At every seed of ours in the ledger (" + str(len(ours["seeds"])) + "): " +
                  _verdict(_summ(sb3), _summ(ours), True, display_label("ddpg", "table1"), "DDPG",
                           base)]
    return lines


# ----------------------------------------------------------------------------- CLI

def parse_args(argv: list[str] | None) -> argparse.Namespace:
    # Its runs write into the results root where they run: this machine only (no --executor).
    p = protocol.parser("crosscheck", __doc__, executor=False,
                        jobs_help="runs at a time (JOBS; default 1: in this process; N: N spawned "
                                  "workers)")
    p.add_argument("--tasks", nargs="+", choices=sorted(TASKS))
    p.add_argument("--algos", nargs="+", choices=ALGOS)
    p.add_argument("--configs", nargs="+", choices=CONFIGS)
    p.add_argument("--seeds", nargs="+", type=int)
    p.add_argument("--subset", action="store_true",
                   help="the first paper-scale batch (docs/crosscheck.md): biped table1 DDPG/TD3/SAC, "
                        "cart-table-2 defaults PPO/SAC")
    p.add_argument("--report-only", action="store_true", help="no training: report what is on disk")
    p.add_argument("--no-baselines", action="store_true", help="no do-nothing/classical rows")
    p.add_argument("--no-progress", action="store_true", help="(accepted for symmetry; SB3 runs quietly)")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    take_back_sigint()
    args = parse_args(argv)
    out = Path(args.out)
    job_list = jobs(args.scale, args.tasks, args.algos, args.configs, args.seeds, args.subset)
    if not job_list:
        print("crosscheck: nothing selected", file=sys.stderr)
        return 2
    command = "python -m reproduction crosscheck " + " ".join(
        sys.argv[1:] if argv is None else argv)
    root = crosscheck_root(args.scale, out)
    try:
        source = protocol.source_root(args)
    except protocol.BadArguments as exc:
        print(f"crosscheck: {exc}", file=sys.stderr)
        return 2
    if not args.report_only and args.source != "ledger":   # the ledger's runs are only read
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            print("crosscheck: stable-baselines3 is not installed: pip install -e '.[crosscheck]' "
                  "(or make crosscheck)", file=sys.stderr)
            return 2
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
        t0 = time.perf_counter()
        finished = []

        def done(i: int, _run: dict) -> None:
            finished.append(i)
            print(f"crosscheck: [{len(finished)}/{len(job_list)}] {job_list[i].name} done",
                  flush=True)

        try:  # each run one call of the executor's map; a finished run is reused by train()
            executors.make("local", jobs=args.jobs or 1).map(train, [(job, root) for job in job_list],
                                                         done)
        except (KeyboardInterrupt, _Terminated):
            stopped = mark_interrupted(root, job_list)
            print("crosscheck: interrupted; finished runs are kept, rerun to continue"
                  + (f" ({', '.join(stopped)} marked interrupted)" if stopped else ""),
                  file=sys.stderr)
            return rd.EXIT_INTERRUPTED
        finally:
            signal.signal(signal.SIGTERM, previous)
        print(f"crosscheck: {len(job_list)} runs in {time.perf_counter() - t0:.0f} s")
    report(out, args.scale, job_list, command, baselines=not args.no_baselines, source=source)
    return 0


if __name__ == "__main__":
    sys.exit(main())
