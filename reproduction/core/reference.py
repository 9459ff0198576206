"""The non-learning baselines, scored on exactly the episodes the learners saw.

Two baselines per task family: **do-nothing** (zero force on the cart-table, the waist locked on
the biped) and **classical** (the LQR of Eq. (6), the model-ZMP waist controller;
``client.controllers``). Each is run, through the real server, on the episodes of every run a
figure needs: episode k of run seed s resets with ``episode_seed(s, k)``, the learner's own
start. A task whose reset draws nothing (``Task.random_start`` false: task 1's fixed 1°, the
biped's fixed training ball) needs one episode per policy.

What they are for: the dotted (do-nothing) and dashed (classical) lines of Figures 9, 10 and 13,
and the diff's check that a rule says something about learning: every score rule is evaluated
again with the claimed algorithms' episodes replaced by the do-nothing policy's (``diff``); a rule
that doing nothing passes is vacuous. How balanceable the table is depends on the model
(docs/decisions.md, Cart-table parameters), so a reader needs both lines to judge the curves.

Scores are cached in ``<root>/baseline-episodes.csv``, keyed by the scene's parameters and the
runs' env options (a scene changed over the wire, another reward unit: ``RunSpec.env_options``),
the engine and the episode length, so a recalibrated scene is scored again. If an episode cannot be
run (no server, an import missing) the figures are drawn without the lines, the diff without
the check, and the reason is returned.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import tempfile
from pathlib import Path
from typing import Callable, Iterator

import pandas as pd

from client.rollout import episode_seed, run_episode
from client.run_dir import running_score
from client.train import env_options
from client.tasks import TASKS

from .policies import baseline_policies
from .runs import DEFAULT_PHYSICS

CACHE = "baseline-episodes.csv"
ROLES = ("do-nothing", "classical")
KEY = ["role", "task", "engine", "scene", "max_episode_steps", "seed", "episode"]


def _scene_key(params: dict, options: dict | None = None, physics: str = DEFAULT_PHYSICS) -> str:
    # Without options or another physics profile the key is the one older caches hold (the
    # scene's parameters alone).
    what = params if not options else {"params": params, "env_options": options}
    if physics != DEFAULT_PHYSICS:
        what = {"scene": what, "physics_profile": physics}
    return hashlib.sha1(json.dumps(what, sort_keys=True).encode()).hexdigest()[:12]


# (task, server, engine, episode length, env options, physics profile) -> (scene key, engine):
# the scene's parameters are the server's own, read once per process (a server started only to
# read them costs ≈ 0.7 s; a report whose episodes are all cached then starts none).
_SCENES: dict[tuple, tuple[str, str]] = {}


def _make_env(task, sim: str | None, engine: str | None, steps: int, options: dict,
              physics: str):
    return task.make_env(sim=sim, engine=engine or "pybullet", max_episode_steps=steps,
                         physics_profile=None if physics == DEFAULT_PHYSICS else physics,
                         **options)   # the default: whatever the server runs, as before


def _run_missing(env, task, todo: list[tuple[int, int]], known: dict, progress) -> list[tuple]:
    """Each baseline policy's episodes of ``todo`` that ``known`` lacks, run on ``env`` and
    put in ``known``; returns them as (role, seed, episode, policy name, episode)."""
    ran = []
    for role, (name, policy) in baseline_policies(task.family.name, env).items():
        missing = [(sd, ep) for sd, ep in todo if (role, sd, ep) not in known]
        if missing:
            progress(f"baselines: {name} on {task.name}, {len(missing)} episode(s)")
        for sd, ep in missing:
            episode = run_episode(env, policy, seed=episode_seed(sd, ep) if sd else None)
            known[(role, sd, ep)] = (name, episode.steps, episode.score)
            ran.append((role, sd, ep, name, episode))
    return ran


def baseline_episodes(root: Path, run_specs: list, sim: str | None = None,
                      engine: str | None = None,
                      progress: Callable[[str], None] = print) -> tuple[pd.DataFrame | None, str]:
    """(episodes, note). One row per (role, task, seed, episode) of every run in ``run_specs``,
    on the physics profile each run was made with: columns role, policy, task, seed, episode,
    steps, score, running_score, max_episode_steps. None and the reason if they cannot be
    computed."""
    path = Path(root) / CACHE
    cached = pd.read_csv(path) if path.exists() else pd.DataFrame(columns=KEY + ["policy", "steps", "score"])
    # (task, max steps, env options, physics profile) -> {seed: episodes}
    wanted: dict[tuple[str, int, tuple[str, ...], str], dict[int, int]] = {}
    for s in run_specs:
        seeds = wanted.setdefault((s.task, s.max_steps, tuple(getattr(s, "env_options", ())),
                                   getattr(s, "physics", DEFAULT_PHYSICS)), {})
        seeds[s.seed] = max(seeds.get(s.seed, 0), s.episodes)
    rows, fresh = [], []
    try:
        for (task_name, steps, option_list, physics), seeds in wanted.items():
            task = TASKS[task_name]
            options = env_options(list(option_list))
            where = (task_name, str(sim or ""), engine or "pybullet", steps, option_list, physics)
            env = None if where in _SCENES else _make_env(task, sim, engine, steps, options, physics)
            try:
                if env is not None:
                    _SCENES[where] = (_scene_key(env.params, options, physics), env.engine)
                scene, eng = _SCENES[where]
                hit = cached[(cached.task == task_name) & (cached.engine == eng)
                             & (cached.scene == scene) & (cached.max_episode_steps == steps)]
                known = {(r.role, int(r.seed), int(r.episode)): (r.policy, int(r.steps), float(r.score))
                         for r in hit.itertuples()}
                todo = [(sd, ep) for sd, n in seeds.items() for ep in range(1, n + 1)] \
                    if task.random_start else [(0, 0)]       # one episode stands for all
                if any((role, sd, ep) not in known for role in ROLES for sd, ep in todo):
                    env = env or _make_env(task, sim, engine, steps, options, physics)
                    fresh += [{"role": role, "task": task_name, "engine": eng, "scene": scene,
                               "max_episode_steps": steps, "seed": sd, "episode": ep,
                               "policy": name, "steps": e.steps, "score": e.score}
                              for role, sd, ep, name, e in _run_missing(env, task, todo, known,
                                                                        progress)]
                for role in ROLES:
                    for sd, n in seeds.items():
                        running = None
                        for ep in range(1, n + 1):
                            name_, n_steps, score = known[(role, sd, ep) if task.random_start
                                                          else (role, 0, 0)]
                            running = running_score(running, score)
                            rows.append({"role": role, "policy": name_, "task": task_name,
                                         "seed": sd, "episode": ep, "steps": n_steps,
                                         "score": score, "running_score": running,
                                         "max_episode_steps": steps})
            finally:
                if env is not None:
                    env.close()
    except Exception as exc:  # noqa: BLE001 - any failure means "no baselines", never a failed figure
        return None, f"no baseline policies: {type(exc).__name__}: {exc}"
    if fresh:
        Path(root).mkdir(parents=True, exist_ok=True)
        pd.concat([cached, pd.DataFrame(fresh)]).to_csv(path, index=False)
    table = pd.DataFrame(rows)
    means = table.groupby(["task", "policy"])["score"].mean()
    note = ("baselines on the runs' own episodes (mean score per episode): "
            + "; ".join(f"{t}: {p} {v:.1f}" for (t, p), v in means.items()))
    return table, note


@contextlib.contextmanager
def read_only_cache(*sources: Path) -> Iterator[Path]:
    """A scratch directory whose baseline cache holds what ``sources`` cache (e.g. the evidence
    ledger's trees): reports read from a source compute only what it lacks, and never write
    into it."""
    with tempfile.TemporaryDirectory(prefix="drl-baselines-") as scratch:
        for source in sources:
            seed_cache(Path(scratch), source)
        yield Path(scratch)


def seed_cache(root: Path, source: Path) -> None:
    """Add the baseline episodes cached under ``source`` (e.g. the evidence ledger's tree) to
    ``root``'s cache, so that reports written under ``root`` read them instead of computing them
    again; ``source`` is only read."""
    theirs = Path(source) / CACHE
    if not theirs.exists():
        return
    mine = Path(root) / CACHE
    frames = [pd.read_csv(theirs)] + ([pd.read_csv(mine)] if mine.exists() else [])
    Path(root).mkdir(parents=True, exist_ok=True)
    pd.concat(frames).drop_duplicates(subset=KEY, keep="last").to_csv(mine, index=False)


def lines(baselines: pd.DataFrame | None, role: str | None, by: str = "task") -> dict[str, float]:
    """Mean score of a baseline role (None: both, do-nothing first) per ``by`` (task, or policy
    name): the figures' horizontal lines; {} without data."""
    if baselines is None:
        return {}
    b = baselines if role is None else baselines[baselines.role == role]
    b = b.assign(order=b.role.map({r: i for i, r in enumerate(ROLES)}))
    means = b.groupby([by, "order"], sort=False)["score"].mean().reset_index().sort_values("order")
    return dict(zip(means[by], means["score"]))
