"""What the reproduction runs, where each run lives on disk, and how to read it back.

One run = one `client.train` job = one directory
`<root>/runs/<task>/<algo>/seed<N>/` holding `episodes.csv` and `run.json` (the
training CLI's contract). Everything downstream (figures, diffs) reads only those files,
so a run made on another machine and copied in is as good as one made here.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml

REPO = Path(__file__).resolve().parent.parent
# Same override as client.hparams, so the pipeline and the trainer read the same files.
HYPERPARAMS = Path(os.environ.get("DRL_HYPERPARAMS_DIR") or REPO / "hyperparams")
RESULTS = REPO / "results"

CART_TABLE_ALGOS = ("pg", "ac_mc", "ac_td", "ppo", "ddpg", "mbmpc")
CART_TABLE_TASKS = ("cart-table-1", "cart-table-2")
BIPED_ALGOS = ("ddpg", "mbmpc")
BIPED_TASKS = ("biped",)

# Paper protocol: three runs per algorithm and task (Sec. 4.1), five on the biped (Sec. 4.2).
CART_TABLE_SEEDS = (1, 2, 3)
BIPED_SEEDS = (1, 2, 3, 4, 5)

# Smoke scale exists only to exercise every code path in CI: 36 cart-table runs must fit in
# under 3 minutes on 2 cores, where TF start-up (~4 s per process) dominates. Three episodes
# is the fewest for which a min-max band and a running score mean anything.
SMOKE_EPISODES = 3
SMOKE_MAX_STEPS = 30

ALGO_LABELS = {
    "pg": "PG", "ac_mc": "MC-based AC", "ac_td": "TD-based AC",
    "ppo": "PPO", "ddpg": "DDPG", "mbmpc": "Model-based MPC",
}
TASK_LABELS = {"cart-table-1": "Task 1 (θ0 = 1°)", "cart-table-2": "Task 2 (θ0 ∈ [−0.5°, 0.5°])",
               "biped": "Biped"}


@dataclass(frozen=True)
class RunSpec:
    task: str
    algo: str
    seed: int
    episodes: int
    max_steps: int

    @property
    def name(self) -> str:
        return f"{self.task}/{self.algo}/seed{self.seed}"

    @property
    def scene(self) -> str:
        return "biped" if self.task == "biped" else "cart_table"


def scale_root(scale: str, root: Path | None = None) -> Path:
    """Smoke runs get their own tree so they can never be mistaken for paper-scale ones."""
    base = Path(root) if root is not None else RESULTS
    if scale == "paper":
        return base
    if scale == "smoke":
        return base / "smoke"
    raise ValueError(f"SCALE must be 'paper' or 'smoke', not {scale!r}")


def run_dir(root: Path, task: str, algo: str, seed: int) -> Path:
    return Path(root) / "runs" / task / algo / f"seed{seed}"


def paper_scale(task: str, algo: str, hyperparams: Path = HYPERPARAMS) -> tuple[int, int]:
    """(episodes, max_episode_steps) from hyperparams/<family>/<algo>.yaml's `run` block."""
    family = "biped" if task == "biped" else "cart_table"
    path = Path(hyperparams) / family / f"{algo}.yaml"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: paper scale for {algo} on {task} is undefined")
    run = (yaml.safe_load(path.read_text()) or {}).get("run", {})
    try:
        return int(run["episodes"]["value"]), int(run["max_episode_steps"]["value"])
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{path}: needs run.episodes.value and run.max_episode_steps.value") from exc


def scale_sources(task: str, algo: str, hyperparams: Path = HYPERPARAMS) -> str:
    """Why a run has the episodes and length it has, as the hyperparameter file says."""
    family = "biped" if task == "biped" else "cart_table"
    path = Path(hyperparams) / family / f"{algo}.yaml"
    run = ((yaml.safe_load(path.read_text()) or {}).get("run") or {}) if path.exists() else {}
    return "; ".join(f"{key} {run[key].get('value')}: {run[key].get('source', 'no source')}"
                     for key in ("episodes", "max_episode_steps") if isinstance(run.get(key), dict))


def param_values(task: str, algo: str, hyperparams: Path | None = None) -> dict | None:
    """The agent's hyperparameter values as the file says now, or None without a file."""
    family = "biped" if task == "biped" else "cart_table"
    path = Path(hyperparams or HYPERPARAMS) / family / f"{algo}.yaml"
    if not path.exists():
        return None
    params = (yaml.safe_load(path.read_text()) or {}).get("params") or {}
    return {k: (v.get("value") if isinstance(v, dict) else v) for k, v in params.items()}


def specs(group: str, scale: str, algos: list[str] | None = None, seeds: list[int] | None = None,
          hyperparams: Path = HYPERPARAMS) -> list[RunSpec]:
    """Every run a figure group needs; `algos`/`seeds` narrow it (for tests and partial reruns)."""
    if group == "cart-table":
        tasks, all_algos, all_seeds = CART_TABLE_TASKS, CART_TABLE_ALGOS, CART_TABLE_SEEDS
    elif group == "biped":
        tasks, all_algos, all_seeds = BIPED_TASKS, BIPED_ALGOS, BIPED_SEEDS
    else:
        raise ValueError(f"unknown run group {group!r}")
    chosen_algos = [a for a in all_algos if algos is None or a in algos]
    chosen_seeds = [s for s in all_seeds if seeds is None or s in seeds]
    out = []
    for task in tasks:
        for algo in chosen_algos:
            if scale == "smoke":
                episodes, steps = SMOKE_EPISODES, SMOKE_MAX_STEPS
            else:
                episodes, steps = paper_scale(task, algo, hyperparams)
            out += [RunSpec(task, algo, seed, episodes, steps) for seed in chosen_seeds]
    return out


def read_meta(path: Path) -> dict | None:
    """run.json, or None when the run never started (or the file is half written)."""
    try:
        return json.loads((Path(path) / "run.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def load_episodes(root: Path, run_specs: list[RunSpec]) -> pd.DataFrame:
    """All episodes of the given runs in long form, one row per (task, algo, seed, episode).

    Runs that are not complete are left out, so a figure never silently mixes a half run
    with finished ones; the caller compares against `run_specs` to report what is missing.
    """
    frames = []
    for spec in run_specs:
        d = run_dir(root, spec.task, spec.algo, spec.seed)
        meta = read_meta(d)
        if not meta or meta.get("status") != "complete" or not (d / "episodes.csv").exists():
            continue
        df = pd.read_csv(d / "episodes.csv")
        df.insert(0, "seed", spec.seed)
        df.insert(0, "algorithm", spec.algo)
        df.insert(0, "task", spec.task)
        df["max_episode_steps"] = spec.max_steps
        df["total_wall_time_s"] = float(meta.get("total_wall_time_s", df["wall_time_s"].iloc[-1]))
        frames.append(df)
    if not frames:
        raise FileNotFoundError(f"no complete runs under {Path(root) / 'runs'}")
    return pd.concat(frames, ignore_index=True)


def missing(root: Path, run_specs: list[RunSpec]) -> list[RunSpec]:
    return [s for s in run_specs
            if (read_meta(run_dir(root, s.task, s.algo, s.seed)) or {}).get("status") != "complete"]
