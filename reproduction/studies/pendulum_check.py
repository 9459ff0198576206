"""Pendulum check (issue 8, item 4): each of our algorithms once on a standard Gymnasium task with
published numbers, Gymnasium's ``Pendulum-v1``.

    python -m reproduction pendulum-check [--scale paper|smoke] [--out results] [--algos A ...]
        [--seeds 1 2 3] [--jobs 2] [--set KEY=VALUE ...] [--report-only] [--from results|ledger]

Our agents (``client.algorithms.make_agent``) learn in-process on ``gymnasium.make("Pendulum-v1")``
(no sim server: the agents need only the observation/action sizes and bounds), 3 seeds each, with
the budget and values of ``hyperparams/pendulum/<algo>.yaml``: rl-baselines3-zoo's Pendulum-v1
entries where the zoo has the algorithm (DDPG, SAC, PPO), and for the others (PG, AC-MC, AC-TD:
the zoo's nearest is A2C; MB-MPC: none) stated values with their reasons. Every value's source is
in its file and in each run's record.

Each trained agent is then evaluated deterministically (``explore=False``) on ``EVAL_EPISODES``
episodes whose reset seeds no training episode uses, and the mean return over seeds is set beside
the zoo's benchmark (``benchmark.md``: one trained agent per algorithm, its deterministic return
over 750 episodes, mean ± std over those episodes). Verdict per algorithm: "within the published
spread" when our mean is at least the published mean − 2 published std (better counts too), else
"below". The reasons for a "below" are measured separately and written in docs/crosscheck.md; the
report gives what they rest on: the share of evaluation episodes that end upright, the learning
curves, the last and best training returns (CSV); ``--set`` runs a variant (values of the files
replaced) apart from the check's own runs, to measure a reason.

Output (``<out>`` for paper scale, ``<out>/smoke`` for smoke): ``pendulum-check.md``, ``.csv``
(one row per algorithm), ``pendulum-check.png`` (learning curves), and one JSON record per run in
``pendulum-check/runs/<algo>/seed<N>.json``; a complete record with the same values, budget and
evaluation seeds is reused on rerun, so an interrupted check is simply run again.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from client import run_dir as rd
from client.algorithms import ALGORITHM_LABELS, make_agent
from client.envs import pendulum
from client.hparams import load as load_hparams
from client.rollout import Episode, agent_policy, episode_seed, run_episode
from reproduction.core import ledger, runs
from reproduction.execute import executors
from reproduction.execute.jobs import take_back_sigint
from reproduction.report import verdicts
from reproduction.report.stats import final_score
from reproduction.report.tables import markdown_table
from reproduction.studies import protocol

FAMILY = "pendulum"                       # hyperparams/pendulum/<algo>.yaml
ALGOS = ("pg", "ac_mc", "ac_td", "ppo", "ddpg", "sac", "mbmpc")
COST_ORDER = ("sac", "ac_td", "ppo", "mbmpc", "ddpg", "ac_mc", "pg")   # most expensive first
SEEDS = (1, 2, 3)
EVAL_EPISODES = 10
# Evaluation resets: seeds 10^9 + i. Training episode k of seed s resets with episode_seed(s, k),
# a 32-bit SeedSequence draw; that they never meet is checked per run, not assumed.
EVAL_SEED_BASE = 1_000_000_000
UPRIGHT_RAD = 0.5                         # an evaluation episode "ends upright" within 0.5 rad
REPORT = "pendulum-check"

# SCALE=smoke: the same code path in seconds. Two episodes of 100 steps, one seed, two evaluation
# episodes of 100 steps, in this process; whatever would start learning later than the budget is
# capped so that every kind of update runs at least once.
SMOKE_EPISODES, SMOKE_MAX_STEPS, SMOKE_SEEDS, SMOKE_EVAL_EPISODES = 2, 100, (1,), 2
SMOKE_CAPS = {"learn_start": 100, "batch_steps": 100, "actor_iters": 5, "critic_iters": 5,
              "random_episodes": 1, "train_steps": 20}

# ----------------------------------------------------------------------------- published numbers

ZOO = "DLR-RM/rl-baselines3-zoo"
ZOO_COMMIT = "22e3ff2450fd92033f7f032915e1f64894a09584"    # hyperparams/*.yml read at this commit
BENCHMARK_COMMIT = "61a0d1349fa98ff3ee371c70cb4f1f45ec29f5b0"  # last change of benchmark.md


@dataclass(frozen=True)
class Published:
    zoo_algo: str          # the zoo's row
    mean: float            # mean_reward
    std: float             # std_reward: over the evaluation episodes of ONE trained agent
    n_timesteps: str       # its training budget, as the table prints it
    eval_episodes: int

    @property
    def floor(self) -> float:
        """The lowest mean that is 'within the published spread' (``report.verdicts.SPREAD``)."""
        return verdicts.spread_floor(self.mean, self.std)


# rl-baselines3-zoo benchmark.md, rows "Pendulum-v1" (eval_timesteps 150000 = 750 episodes each).
BENCHMARK = {
    "a2c": Published("a2c", -162.965, 103.210, "1M", 750),
    "ppo": Published("ppo", -172.225, 104.159, "100k", 750),
    "ddpg": Published("ddpg", -152.099, 94.282, "20k", 750),
    "sac": Published("sac", -156.995, 88.714, "20k", 750),
}
# our algorithm -> the zoo row it is judged against, and why that row
ANALOGUE = {
    "pg": ("a2c", "no PG/REINFORCE in the zoo; A2C is its nearest on-policy method"),
    "ac_mc": ("a2c", "no MC actor-critic in the zoo; A2C is the zoo's actor-critic"),
    "ac_td": ("a2c", "no one-step TD actor-critic in the zoo; A2C (n_steps 8) is the nearest"),
    "ppo": ("ppo", "the same algorithm"),
    "ddpg": ("ddpg", "the same algorithm"),
    "sac": ("sac", "the same algorithm"),
    "mbmpc": ("ddpg", "no model-based algorithm in the zoo; DDPG's row stands for a solved Pendulum"),
}


# ----------------------------------------------------------------------------- one run

def check_root(scale: str, out: Path) -> Path:
    return runs.scale_root(scale, out) / REPORT


def run_config(algo: str, scale: str, seed: int,
               changes: dict[str, Any] | None = None) -> dict[str, Any]:
    """What a run is: values (with sources), budget, evaluation seeds. A stored record is reused
    only when this is unchanged. ``changes`` (``--set``): a variant, values of the file replaced
    (``episodes`` is the budget), to measure why an algorithm falls short."""
    hp = load_hparams(FAMILY, algo)
    params = dict(hp.params)
    episodes, max_steps = int(hp.run["episodes"]), int(hp.run["max_episode_steps"])
    eval_episodes = EVAL_EPISODES
    if scale == "smoke":
        params.update({k: min(v, SMOKE_CAPS[k]) for k, v in params.items() if k in SMOKE_CAPS})
        episodes, max_steps, eval_episodes = SMOKE_EPISODES, SMOKE_MAX_STEPS, SMOKE_EVAL_EPISODES
    config = {"algorithm": algo, "seed": int(seed), "scale": scale, "env": pendulum.ENV_ID,
              "params": params, "sources": hp.manifest(), "episodes": episodes,
              "max_episode_steps": max_steps,
              "eval_seeds": [EVAL_SEED_BASE + i for i in range(eval_episodes)]}
    if changes:
        unknown = set(changes) - set(params) - {"episodes"}
        if unknown:
            raise ValueError(f"{algo} has no value {', '.join(sorted(unknown))} to change")
        config["params"] = {**params, **{k: v for k, v in changes.items() if k != "episodes"}}
        config["episodes"] = int(changes.get("episodes", episodes))
        config["changes"] = dict(changes)
    return config


def variant_tag(changes: dict[str, Any] | None) -> str:
    return ",".join(f"{k}={json.dumps(v)}" for k, v in sorted((changes or {}).items()))


def _final_angle(env: Any, agent_act, seed: int) -> tuple[Episode, float]:
    """One deterministic episode and |θ| at its end."""
    last = {}

    def record(obs, action, reward, next_obs, terminated, truncated, info):
        last["obs"] = next_obs

    episode = run_episode(env, lambda obs, info: agent_act(obs), seed=seed, on_step=record)
    cos, sin = float(last["obs"][0]), float(last["obs"][1])
    return episode, abs(math.atan2(sin, cos))


def train_and_evaluate(config: dict[str, Any]) -> dict[str, Any]:
    """Train one agent as Algorithm 1 does (``client.train.train_loop``: act, step, observe, and
    ``end_episode`` after each), then evaluate it deterministically. Not ``train_loop`` itself:
    it writes a checkpoint after every episode, which for SAC's 1e6-transition buffer would cost
    more than the training."""
    algo, seed = config["algorithm"], config["seed"]
    env = pendulum.make_env(max_episode_steps=config["max_episode_steps"])
    space = env.action_space
    agent = make_agent(algo, env.observation_space.shape[0], space.shape[0], space.low,
                       space.high, config["params"], seed, scene=None)

    def learn(obs, action, reward, next_obs, terminated, truncated, info):
        agent.observe(obs, action, reward, next_obs, terminated, truncated)

    train_seeds = [episode_seed(seed, ep) for ep in range(1, config["episodes"] + 1)]
    clash = set(train_seeds) & set(config["eval_seeds"])
    if clash:
        raise RuntimeError(f"evaluation seeds {sorted(clash)} are also training seeds")
    t0 = time.perf_counter()
    scores, steps = [], 0
    for ep_seed in train_seeds:
        episode = run_episode(env, agent_policy(agent, explore=True), seed=ep_seed, on_step=learn)
        agent.end_episode()
        scores.append(episode.score)
        steps += episode.steps
    train_wall = time.perf_counter() - t0
    # explore=False: the deterministic policy (mean action; DDPG without noise). MB-MPC's act
    # ignores it (it plans; its candidates are random draws) and, since observe/end_episode are
    # not called here, it neither aggregates data nor refits while it is evaluated.
    returns, angles = [], []
    for s in config["eval_seeds"]:
        episode, angle = _final_angle(env, lambda o: agent.act(o, explore=False), s)
        returns.append(episode.score)
        angles.append(angle)
    agent.close()
    env.close()
    return {**config, "status": "complete", "train_scores": scores, "train_steps": steps,
            "train_wall_s": train_wall, "eval_returns": returns, "eval_final_angle": angles,
            "eval_wall_s": time.perf_counter() - t0 - train_wall,
            "versions": rd.versions(), "git_commit": rd.git_commit(),
            "machine": rd.machine()}


def random_policy_returns(eval_seeds: list[int], max_episode_steps: int = pendulum.MAX_EPISODE_STEPS,
                          seed: int = 0) -> list[float]:
    """Uniform random torques on the same evaluation episodes: the floor of the scale."""
    env = pendulum.make_env(max_episode_steps=max_episode_steps)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    out = [run_episode(env, lambda obs, info: rng.uniform(low, high).astype(np.float32),
                       seed=s).score for s in eval_seeds]
    env.close()
    return out


def _record_path(root: Path, algo: str, seed: int, changes: dict[str, Any] | None = None) -> Path:
    if changes:
        return root / "variants" / f"{algo}-{variant_tag(changes)}" / f"seed{seed}.json"
    return root / "runs" / algo / f"seed{seed}.json"


def _stored(path: Path, config: dict[str, Any]) -> dict[str, Any] | None:
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    same = all(record.get(k) == v for k, v in config.items())
    return record if same and record.get("status") == "complete" else None


def _run_job(config: dict[str, Any], path: str) -> dict[str, Any]:
    """A worker process's job: train, evaluate, write the record atomically."""
    record = train_and_evaluate(config)
    tmp = Path(path + ".tmp")
    tmp.parent.mkdir(parents=True, exist_ok=True)
    tmp.write_text(json.dumps(record, indent=1))
    os.replace(tmp, path)
    return record


def run_all(scale: str, out: Path, algos: list[str], seeds: list[int], jobs: int,
            changes: dict[str, Any] | None = None, log=print) -> dict[tuple[str, int], dict[str, Any]]:
    """Every (algo, seed) record: reused when stored with the same config, else trained, ``jobs``
    at a time in separate processes (one TF session each, one thread)."""
    root = check_root(scale, out)
    records: dict[tuple[str, int], dict[str, Any]] = {}
    todo = []
    for algo in algos:
        for seed in seeds:
            config = run_config(algo, scale, seed, changes)
            path = _record_path(root, algo, seed, changes)
            stored = _stored(path, config)
            if stored is not None:
                records[(algo, seed)] = stored
            else:
                todo.append((config, str(path)))
    log(f"pendulum-check: {len(records)} runs reused, {len(todo)} to train, {jobs} at a time")
    # the longest runs first, so that the last ones running are short (measured, at load 7:
    # SAC ~23 ms a step, AC-TD ~5, the rest under 2)
    todo.sort(key=lambda job: COST_ORDER.index(job[0]["algorithm"]))

    def done(record: dict[str, Any]) -> None:
        records[(record["algorithm"], record["seed"])] = record
        log(f"  {record['algorithm']} seed {record['seed']}: eval "
            f"{np.mean(record['eval_returns']):.1f}, train {record['train_steps']} steps in "
            f"{record['train_wall_s']:.0f} s")

    # JOBS 1: in this process (no second TensorFlow import: smoke, tests); else spawned workers
    # taking one run at a time, each importing TensorFlow afresh (no forked TF state)
    executors.make("local", jobs=jobs).map(_run_job, todo, lambda _i, record: done(record))
    return records


# ----------------------------------------------------------------------------- report

COLUMNS = ["algorithm", "label", "zoo_row", "budget_steps", "seeds", "eval_mean", "eval_std_seeds",
           "per_seed", "eval_std_episodes", "upright_share", "final_train_score", "best_train",
           "published_mean", "published_std", "published_floor", "published_budget", "verdict",
           "train_wall_s_per_seed"]


def summarize_algo(algo: str, recs: list[dict[str, Any]]) -> dict[str, Any]:
    """One report row: our evaluation over seeds beside the zoo's row."""
    per_seed = [float(np.mean(r["eval_returns"])) for r in recs]
    episodes = np.concatenate([r["eval_returns"] for r in recs])
    angles = np.concatenate([r["eval_final_angle"] for r in recs])
    zoo_row, _ = ANALOGUE[algo]
    pub = BENCHMARK[zoo_row]
    mean = float(np.mean(per_seed))
    verdict = ("within the published spread" if verdicts.within_spread(mean, pub.mean, pub.std)
               else "below")
    return {"algorithm": algo, "label": ALGORITHM_LABELS[algo], "zoo_row": zoo_row,
            "budget_steps": int(np.mean([r["train_steps"] for r in recs])),
            "seeds": " ".join(str(r["seed"]) for r in recs),
            "eval_mean": round(mean, 1),
            "eval_std_seeds": round(float(np.std(per_seed, ddof=1)), 1) if len(recs) > 1 else "",
            "per_seed": " ".join(f"{v:.0f}" for v in per_seed),
            "eval_std_episodes": round(float(np.std(episodes, ddof=1)), 1) if len(episodes) > 1 else "",
            "upright_share": round(float(np.mean(angles < UPRIGHT_RAD)), 2),
            "final_train_score": round(float(np.mean([final_score(r["train_scores"]) for r in recs])), 1),
            "best_train": round(float(max(max(r["train_scores"]) for r in recs)), 1),
            "published_mean": pub.mean, "published_std": pub.std,
            "published_floor": round(pub.floor, 1), "published_budget": pub.n_timesteps,
            "verdict": verdict,
            "train_wall_s_per_seed": round(float(np.mean([r["train_wall_s"] for r in recs])), 0)}


def learning_curves(records: dict[tuple[str, int], dict[str, Any]], path: Path) -> None:
    """Training episode return (with exploration) against steps, mean over seeds, per algorithm;
    the zoo's DDPG/SAC mean as a line for scale."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    for algo in ALGOS:
        recs = [r for (a, _), r in sorted(records.items()) if a == algo]
        if not recs:
            continue
        n = min(len(r["train_scores"]) for r in recs)
        scores = np.mean([r["train_scores"][:n] for r in recs], axis=0)
        window = max(1, n // 25)            # a running mean over ~4 % of the run
        smooth = np.convolve(scores, np.ones(window) / window, mode="valid")
        steps = (np.arange(len(smooth)) + window) * recs[0]["max_episode_steps"]
        ax.plot(steps, smooth, label=ALGORITHM_LABELS[algo])
    ax.axhline(BENCHMARK["sac"].mean, color="grey", ls="--", lw=0.8,
               label="zoo SAC (deterministic eval)")
    ax.set_xscale("log")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("training episode return")
    ax.set_title("Pendulum-v1: our algorithms (mean over seeds)")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summary_rows(records: dict[tuple[str, int], dict[str, Any]]) -> list[dict[str, Any]]:
    """One ``summarize_algo`` row per algorithm the records hold, in ``ALGOS`` order."""
    return [summarize_algo(a, [r for (b, _), r in sorted(records.items()) if b == a])
            for a in ALGOS if any(b == a for b, _ in records)]


def table_lines(rows: list[dict[str, Any]], random_returns: list[float]) -> list[str]:
    """The report's table: our evaluation beside the zoo's row, per algorithm, and random
    torques on the same evaluation episodes (the floor of the scale)."""
    table = []
    for r in rows:
        spread = f" ± {r['eval_std_seeds']:.1f}" if r["eval_std_seeds"] != "" else ""   # 1 seed: none
        ours = f"{r['eval_mean']:.1f}{spread}"
        pub = f"{r['published_mean']:.1f} ± {r['published_std']:.1f} ({r['published_budget']})"
        table.append([r["label"], r["zoo_row"], r["budget_steps"], ours, r["per_seed"],
                      r["eval_std_episodes"], f"{r['upright_share']:.0%}",
                      f"{r['final_train_score']:.0f}", pub, f"{r['published_floor']:.0f}",
                      r["verdict"], f"{r['train_wall_s_per_seed']:.0f}"])
    if random_returns:
        table.append(["random torques", "–", "–", f"{np.mean(random_returns):.1f}", "",
                      f"{np.std(random_returns, ddof=1):.1f}"] + [""] * 6)
    return markdown_table(["algorithm", "zoo row", "steps", "ours: eval return", "per seed",
                           "std over episodes", "ends upright", "final train score (last 10 %)",
                           "published (zoo)", "floor (−2 std)", "verdict", "train s/seed"],
                          table)


def report(records: dict[tuple[str, int], dict[str, Any]], scale: str, out: Path, command: str,
           wall_s: float | None, log=print, source: Path | None = None) -> str:
    """Write pendulum-check.md, .csv and .png under the scale's root of ``out``; return the
    markdown. ``source``: the root the runs were read from, when not ``out`` (the ledger)."""
    base = runs.scale_root(scale, out)
    base.mkdir(parents=True, exist_ok=True)
    rows = summary_rows(records)
    with open(base / f"{REPORT}.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    first = next(iter(records.values()))
    eval_seeds = first["eval_seeds"]
    rand = random_policy_returns(eval_seeds, first["max_episode_steps"])
    learning_curves(records, base / f"{REPORT}.png")
    lines = [
        "# Pendulum check: our algorithms on Gymnasium's Pendulum-v1",
        "",
        f"Made by `{command}`" + (f" in {wall_s:.0f} s of wall time." if wall_s else
                                  ", from stored runs (each run's training time in the last column)."),
        f"Values and budgets: `hyperparams/pendulum/<algo>.yaml` (rl-baselines3-zoo's Pendulum-v1 "
        f"entries where the zoo has the algorithm, `{ZOO}` at {ZOO_COMMIT[:7]}). Each agent is "
        f"evaluated deterministically on {len(eval_seeds)} episodes (reset seeds "
        f"{eval_seeds[0] if eval_seeds else ''}…, used by no training episode); ours = mean over "
        "seeds of each agent's mean return (± std over seeds). Published: the zoo's "
        f"`benchmark.md` (at {BENCHMARK_COMMIT[:7]}), one agent per algorithm, its deterministic "
        "return over 750 episodes (± std over those episodes, the spread of the start states; "
        "compare our 'std over episodes'). Verdict: within the published spread when our mean "
        "≥ published mean − 2 published std.",
        "",
    ]
    lines += table_lines(rows, rand)
    lines += ["", "Zoo rows: " + "; ".join(f"{ALGORITHM_LABELS[a]}: {why}" for a, (_, why)
                                          in ANALOGUE.items() if any(r["algorithm"] == a for r in rows)),
              "", f"'ends upright': share of evaluation episodes whose last |θ| < {UPRIGHT_RAD} rad. "
              "Learning curves: `pendulum-check.png`; runs: "
              f"`{check_root(scale, source or out) / 'runs'}/<algo>/seed<N>.json`. Where a verdict is "
              "'below', docs/crosscheck.md (Pendulum check) gives the measured reason.", ""]
    text = "\n".join(lines)
    (base / f"{REPORT}.md").write_text(text)
    log(f"pendulum-check: wrote {base / REPORT}.md, .csv, .png")
    return text


def variant_summary(records: dict[tuple[str, int], dict[str, Any]], changes: dict[str, Any],
                    scale: str, out: Path) -> int:
    """Print a variant's rows and keep them in pendulum-check-variants.csv (one row per algorithm
    and variant, replaced on rerun)."""
    path = runs.scale_root(scale, out) / f"{REPORT}-variants.csv"
    tag = variant_tag(changes)
    rows = []
    if path.exists():
        with open(path, newline="") as f:
            rows = [r for r in csv.DictReader(f)]
    for algo in ALGOS:
        recs = [r for (a, _), r in sorted(records.items()) if a == algo]
        if recs:
            row = {"variant": tag, **summarize_algo(algo, recs)}
            rows = [r for r in rows if (r["variant"], r["algorithm"]) != (tag, algo)] + [row]
            print(f"pendulum-check variant {algo} {tag}: eval {row['eval_mean']} "
                  f"± {row['eval_std_seeds']} (per seed {row['per_seed']}), ends upright "
                  f"{row['upright_share']:.0%}, {row['verdict']}")
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["variant"] + COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    return 0


# ----------------------------------------------------------------------------- the ledger

# What a record must hold to enter the evidence ledger (``make publish``), and the fields that
# measure the machine rather than the run (two records equal but for them are the same run).
RECORD_FIELDS = ("algorithm", "seed", "scale", "params", "sources", "episodes", "eval_seeds",
                 "train_scores", "train_steps", "eval_returns", "eval_final_angle", "train_wall_s",
                 "versions", "git_commit", "machine")
TIMING_FIELDS = ("train_wall_s", "eval_wall_s")


def record_files(root: Path, scale: str) -> list[Path]:
    """Every run record (the check's own and its variants') under the scale's part of a results
    root or of the ledger; copies beside a first one (``also/``) are not listed."""
    check = check_root(scale, root)
    return sorted(f for pattern in ("runs/*/seed*.json", "variants/*/seed*.json")
                  for f in check.glob(pattern))


def record_problems(path: Path, uncommitted_ok: bool = False) -> list[str]:
    """Why a run record cannot enter the ledger (empty: it can): unreadable, not what every
    ledger record must be (``core.ledger.record_problems``), or its returns not one per
    training episode and evaluation seed."""
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        return [f"unreadable: {exc}"]
    problems = ledger.record_problems(record, RECORD_FIELDS, uncommitted_ok)
    if any(p.startswith("lacks") for p in problems):
        return problems
    if len(record["train_scores"]) != record["episodes"]:
        problems.append(f"{len(record['train_scores'])} training returns for {record['episodes']} "
                        "episodes")
    if len(record["eval_returns"]) != len(record["eval_seeds"]):
        problems.append(f"{len(record['eval_returns'])} evaluation returns for "
                        f"{len(record['eval_seeds'])} evaluation seeds")
    return problems


def same_record(a: Path, b: Path) -> bool:
    """Whether two records are the same run: equal in everything but the timing fields."""
    x, y = (json.loads(p.read_text()) for p in (a, b))
    return ({k: v for k, v in x.items() if k not in TIMING_FIELDS}
            == {k: v for k, v in y.items() if k not in TIMING_FIELDS})


def stored_records(root: Path, scale: str, algos: list[str] | tuple[str, ...] = ALGOS,
                   seeds: list[int] | tuple[int, ...] | None = None
                   ) -> tuple[dict[tuple[str, int], dict[str, Any]], list[str]]:
    """(the check's own records under ``root`` whose values, budget and evaluation seeds are
    today's, the paths of those that are not): what a report from stored runs may use."""
    seeds = seeds or (SMOKE_SEEDS if scale == "smoke" else SEEDS)
    check = check_root(scale, root)
    records, stale = {}, []
    for algo in algos:
        for seed in seeds:
            path = _record_path(check, algo, seed)
            record = _stored(path, run_config(algo, scale, seed))
            if record is not None:
                records[(algo, seed)] = record
            elif path.exists():
                stale.append(str(path))
    return records, stale


def _provenance(records: list[dict[str, Any]]) -> str:
    """Where and from which code the records were made, and their training time."""
    cpus = sorted({(r.get("machine") or {}).get("cpu", "not recorded") for r in records})
    commits = sorted({str(r.get("git_commit", ""))[:7] for r in records})
    train = sum(float(r.get("train_wall_s") or 0) for r in records)
    return (f"{len(records)} runs, made on {', '.join(cpus)} at commit {', '.join(commits)}; "
            f"{train / 60:.0f} min of training wall time in all (one run at a time per process)")


def docs_lines(ledger: Path, part: str = "results", scale: str = "paper") -> list[str]:
    """A generated block of docs/crosscheck.md from the ledger's records (``make docs``):
    ``part=results``, the report's table (today's values only, as ``--from ledger`` reports);
    ``part=summary``, one sentence: which algorithms end within the published spread;
    ``part=variants``, each ``--set`` variant's row beside the check's own row of its algorithm."""
    own, stale = stored_records(ledger, scale)
    if part == "results":
        if not own:
            return ["(no run of the Pendulum check in the ledger yet: `make pendulum-check`, "
                    "then `make publish`)"]
        first = next(iter(own.values()))
        lines = [_provenance(list(own.values())) + (f"; {len(stale)} records of earlier values "
                                                    "left out" if stale else "") + ":", ""]
        return lines + table_lines(summary_rows(own), random_policy_returns(
            first["eval_seeds"], first["max_episode_steps"]))
    if part == "summary":
        if not own:
            return ["(no run of the Pendulum check in the ledger yet)"]
        rows = summary_rows(own)
        within = [r for r in rows if r["verdict"] != "below"]
        below = [r for r in rows if r["verdict"] == "below"]

        def named(rs: list[dict[str, Any]]) -> str:
            return ", ".join(f"{r['label']} {r['eval_mean']:.0f} (zoo {r['zoo_row'].upper()} "
                             f"{r['published_mean']:.0f})" for r in rs) or "none"
        seeds = sorted({s for _, s in own})
        return [f"of our {len(rows)} algorithms on the ledger's runs ({len(seeds)} seeds each, mean "
                f"deterministic evaluation return), {len(within)} end within the zoo's published "
                f"spread: {named(within)}; {len(below)} below: {named(below)}."]
    if part == "variants":
        variants: dict[tuple[str, str], list[dict[str, Any]]] = {}
        for path in check_root(scale, ledger).glob("variants/*/seed*.json"):
            record = json.loads(path.read_text())
            variants.setdefault((record["algorithm"], variant_tag(record.get("changes"))),
                                []).append(record)
        if not variants:
            return ["(no variant of the Pendulum check in the ledger yet: `make pendulum-check "
                    "PENDULUM_ARGS=\"--set KEY=VALUE\"`, then `make publish`)"]
        rows = []
        for (algo, tag), recs in sorted(variants.items()):
            mine = summarize_algo(algo, sorted(recs, key=lambda r: r["seed"]))
            seeds = {r["seed"] for r in recs}
            base = [r for (a, s), r in own.items() if a == algo and s in seeds]
            theirs = summarize_algo(algo, base) if base else None
            rows.append([ALGORITHM_LABELS[algo], f"`{tag}`", mine["seeds"], mine["per_seed"],
                         f"{mine['eval_mean']:.1f}", f"{mine['upright_share']:.0%}",
                         f"{theirs['eval_mean']:.1f}" if theirs else "–", mine["verdict"]])
        return markdown_table(["algorithm", "variant (`--set`)", "seeds", "per seed", "eval return",
                               "ends upright", "the check's own runs, same seeds", "verdict"], rows)
    raise protocol.BadArguments(f"pendulum-check: no part {part!r} (results, summary, variants)")


# ----------------------------------------------------------------------------- CLI

def parse_args(argv: list[str] | None) -> argparse.Namespace:
    # Its runs write into the results root where they run: this machine only (no --executor).
    p = protocol.parser("pendulum-check", __doc__, executor=False,
                        jobs_help="runs at a time, each in its own process (JOBS; default: 2; "
                                  "smoke: 1, in this process)")
    p.add_argument("--algos", nargs="+", choices=ALGOS, default=list(ALGOS))
    p.add_argument("--seeds", nargs="+", type=int, help="default: 1 2 3 (smoke: 1)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a variant: replace a value of the files (JSON; episodes = the budget), "
                        "repeatable; runs under pendulum-check/variants/, summarised in "
                        "pendulum-check-variants.csv, not in the report")
    p.add_argument("--report-only", action="store_true",
                   help="no training: report the stored runs of the selection")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    take_back_sigint()
    args = parse_args(argv)
    out = Path(args.out)
    seeds = args.seeds or list(SMOKE_SEEDS if args.scale == "smoke" else SEEDS)
    command = "python -m reproduction pendulum-check " + " ".join(
        sys.argv[1:] if argv is None else argv)
    t0 = time.perf_counter()
    changes = {}
    for pair in args.set:
        key, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"pendulum-check: --set wants KEY=VALUE, got {pair!r}")
        try:
            changes[key] = json.loads(value)
        except ValueError:
            changes[key] = value
    if changes and args.source == "ledger":
        print("pendulum-check: --set trains a variant; --from ledger only reports",
              file=sys.stderr)
        return 2
    if changes:
        jobs = args.jobs if args.jobs is not None else 2
        records = run_all(args.scale, out, args.algos, seeds, jobs, changes)
        return variant_summary(records, changes, args.scale, out)
    source = None                      # where the runs were read from, when not --out
    if args.report_only or args.source == "ledger":      # the ledger's runs are only read
        try:
            root = protocol.source_root(args)
        except protocol.BadArguments as exc:
            print(f"pendulum-check: {exc}", file=sys.stderr)
            return 2
        source = root if args.source == "ledger" else None
        records, stale = stored_records(root, args.scale, args.algos, seeds)
        for path in stale:
            print(f"pendulum-check: left out {path}: made with other values, budget or "
                  "evaluation seeds than today's files give", file=sys.stderr)
        wall = None
    else:
        try:
            jobs = args.jobs if args.jobs is not None else (1 if args.scale == "smoke" else 2)
            records = run_all(args.scale, out, args.algos, seeds, jobs)
        except KeyboardInterrupt:
            print("pendulum-check: interrupted; finished runs are kept, rerun to continue",
                  file=sys.stderr)
            return rd.EXIT_INTERRUPTED
        wall = time.perf_counter() - t0
    if not records:
        print("pendulum-check: no runs to report", file=sys.stderr)
        return 2
    print(report(records, args.scale, out, command, wall, source=source))
    return 0


if __name__ == "__main__":
    sys.exit(main())
