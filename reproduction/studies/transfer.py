"""The transfer matrix: does a strategy survive a change of simulator, or what a real robot brings?

    python -m reproduction transfer [--scale smoke|paper] [--out results] [--agent DIR ...]
                                    [--engines pybullet,mujoco] [--perturbations a,b,...]
                                    [--strategies locked,model_zmp,...] [--jobs N]
                                    [--executor local|ray] [--planner-stride K]

Every strategy (the classical controllers, and each trained agent given by its run directory or
its policy export, whose ``run.json`` says the engine it was trained on; the seeds of one algorithm trained on one
engine are pooled, each seed on every impact) is evaluated on every engine under every
perturbation, on the same impacts (``--scale smoke``: the 4 of the fall-probability smoke sweep;
``paper``: its 112; a planner, MB-MPC, takes every K-th of them, ``impacts_for``).
Perturbations (``PERTURBATIONS``):

* ``nominal``: the scene as calibrated;
* ``mass-10`` / ``mass+10``: every link of the robot 10 % lighter / heavier (scene parameter
  ``mass_scale``; inertias scale with the masses);
* ``friction×0.5`` / ``friction×1.5``: the sole–floor Coulomb coefficient (``foot_friction``,
  0.5 as built);
* ``zmp-noise``: Gaussian noise of 3 mm on the ZMP the strategy observes (``client.envs.perturb``);
* ``delay``: each command acts one 10 ms step late.

Output ``<out>/transfer.md`` (fall probability with its 95 % Wilson interval per (strategy,
trained on, evaluated on, perturbation); the change of simulator, paired over the same
checkpoints and impacts; and the headline: which strategy degrades least from its own
nominal), ``<out>/transfer.csv`` (every episode) and ``<out>/transfer.png`` (heatmap).

A cell is one checkpoint or controller on one engine under one perturbation, over its impacts,
on an env with its own embedded server: ``--jobs N`` evaluates N at a time in worker processes,
``--executor ray`` makes each one a Ray task.
Each cell's rows are appended to ``transfer.csv`` as soon as it is finished, so an interrupted
matrix loses at most the cell in progress: the same command again reuses every finished cell
(one row per impact of this sweep) and evaluates the rest; ``--report-only`` writes the report
from the cells on disk, listing those still missing; ``--fresh`` starts over; ``--from ledger``
writes the report of the matrix the evidence ledger holds. Without ``--agent``, the agents are
every biped run the figures left at the scale, on pybullet and on MuJoCo.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from client.envs.biped import BipedEnv
from client.envs.perturb import ControlDelay, ZmpNoise
from client.rollout import Policy, run_episode
from client.run_dir import agent_manifest

from ..core import provenance
from ..core.policies import CONTROLLERS, controller, load_agent_policy
from ..core.shipping import RunRef
from ..execute.interface import Executor
from ..report import verdicts
from ..report.stats import N_BOOTSTRAP, wilson_interval
from ..report.tables import demote_headings, markdown_table
from . import protocol
from .fall_probability import sweep

PLANNERS = ("mbmpc",)  # plan at every step: ≈ 15 min a cell of 112 impacts here, an actor ≈ 1
ZMP_NOISE_M = 0.003  # "a few mm" (issue 13): a six-axis sensor's error seen on the ZMP


@dataclass(frozen=True)
class Perturbation:
    name: str
    scene: tuple[tuple[str, float], ...] = ()  # setParameter@Robot: (name, factor of the default)
    zmp_noise_m: float = 0.0
    delay_steps: int = 0


# MB-MPC's cells at paper scale: every 4th impact (28 of 112; each of the 16 masses and 7 release
# angles at least once), ≈ 4 min a cell instead of ≈ 15: its interval is twice as wide, and says so.
PAPER_PLANNER_STRIDE = 4

PERTURBATIONS = (
    Perturbation("nominal"),
    Perturbation("mass-10", scene=(("mass_scale", 0.9),)),
    Perturbation("mass+10", scene=(("mass_scale", 1.1),)),
    Perturbation("friction×0.5", scene=(("foot_friction", 0.5),)),
    Perturbation("friction×1.5", scene=(("foot_friction", 1.5),)),
    Perturbation("zmp-noise", zmp_noise_m=ZMP_NOISE_M),
    Perturbation("delay", delay_steps=1),
)
ROBOT_PARAMETERS = ("mass_scale", "foot_friction")  # what a perturbation of the scene may scale


@dataclass(frozen=True)
class Strategy:
    name: str  # "model_zmp", "ddpg", ...: the seeds of one algorithm and engine are pooled
    trained_on: str  # engine of its training, "–" for a controller
    source: str  # controller name or run directory
    seed: int = 0  # the agent's training seed (run.json); 0 for a controller


def strategies_from(names: list[str], agent_dirs: list[str]) -> list[Strategy]:
    out = [Strategy(n, "–", n) for n in names]
    for d in agent_dirs:
        meta = agent_manifest(Path(d))
        if meta is None:
            raise protocol.BadArguments(f"--agent {d}: neither a run directory nor a policy export")
        out.append(Strategy(meta["algorithm"], meta.get("engine") or "?", d,
                            int(meta.get("seed", 0))))
    return out


def _policy(s: Strategy, env: BipedEnv, directory: str | None = None) -> Policy | None:
    """The controller, or the agent of the run directory (``directory``, default ``s.source``)."""
    if s.trained_on == "–":
        return controller(s.source, float(env.params["waist_max_velocity"]))
    return load_agent_policy(s.name, directory or s.source, env)


# Published matrices merge row by row (``make publish``): one row per episode, the same run read
# from another path being the same run (``fall_probability.run_identity``).
MERGE_KEY = ["strategy", "trained_on", "checkpoint", "evaluated_on", "perturbation", "ball_mass",
             "release_angle_deg"]
SOURCE = "transfer.json"  # who evaluated the cells: a list of provenance records, one per invocation
FIELDS = ["strategy", "trained_on", "checkpoint", "evaluated_on", "perturbation", "ball_mass",
          "release_angle_deg", "fallen", "steps", "cell_wall_s"]
CellKey = tuple[str, str, str, str, str]  # strategy, trained on, checkpoint, evaluated on, perturbation


def cell_key(s: Strategy, engine: str, perturbation: str) -> CellKey:
    return (s.name, s.trained_on, s.source, engine, perturbation)


def _row_key(r: dict) -> CellKey:
    return (r["strategy"], r["trained_on"], r["checkpoint"], r["evaluated_on"], r["perturbation"])


def read_rows(path: Path) -> list[dict]:
    """Every row of a ``transfer.csv``, numbers as numbers."""
    with open(path, newline="") as f:
        return [dict(r, ball_mass=float(r["ball_mass"]),
                     release_angle_deg=float(r["release_angle_deg"]), fallen=int(r["fallen"]),
                     steps=int(r["steps"]), cell_wall_s=float(r.get("cell_wall_s") or 0.0))
                for r in csv.DictReader(f)]


def load_cells(path: Path, impacts: list[tuple[float, float]],
               planner_stride: int = 1) -> tuple[list[dict], set[CellKey]]:
    """The rows of the cells an earlier (perhaps interrupted) run finished: a cell counts when it
    holds exactly one row per impact of its strategy in this sweep (``impacts_for``); anything
    else in the file is dropped."""
    if not path.exists():
        return [], set()
    rows = read_rows(path)
    by_cell: dict[CellKey, list[dict]] = {}
    for r in rows:
        by_cell.setdefault(_row_key(r), []).append(r)
    kept, done = [], set()
    for key, cell in by_cell.items():
        mine = impacts_for(key[0], impacts, planner_stride)
        if sorted((r["ball_mass"], r["release_angle_deg"]) for r in cell) == \
                sorted((float(m), float(a)) for m, a in mine):
            kept += cell
            done.add(key)
    return kept, done


def _write_rows(path: Path, rows: list[dict], append: bool) -> None:
    new = not append or not path.exists()
    with open(path, "a" if append else "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        if new:
            w.writeheader()
        w.writerows(rows)
        f.flush()
        os.fsync(f.fileno())


def _set_scene(env: BipedEnv, factors: tuple[tuple[str, float], ...]) -> None:
    """Every robot parameter at its default (``env.params``, read when the env was made) times
    the perturbation's factor, 1 for the others."""
    env.sim.stopSimulation()  # scene parameters are set while stopped
    for name in ROBOT_PARAMETERS:
        value = float(env.params[name]) * dict(factors).get(name, 1.0)
        env.sim.callScriptFunction("setParameter@Robot", env.sim.scripttype_childscript, name, value)


def evaluation_order(strategies: list[Strategy]) -> list[Strategy]:
    """Controllers first, then the agents seed by seed (seed 1 of every algorithm before seed 2
    of any; within a seed the planners last): an interrupted matrix has whole rows for the cheap
    strategies and one seed of each algorithm before more seeds of one."""
    ctrl = [s for s in strategies if s.trained_on == "–"]
    agents = sorted((s for s in strategies if s.trained_on != "–"),
                    key=lambda s: (s.seed, s.name in PLANNERS, s.name, s.trained_on, s.source))
    return ctrl + agents


def impacts_for(strategy: str, impacts: list[tuple[float, float]],
                planner_stride: int = 1) -> list[tuple[float, float]]:
    """The impacts of a strategy's cells: every impact, or for a planner (``PLANNERS``) every
    ``planner_stride``-th of the mass-major sweep (stride 4: 28 impacts, every mass and every
    release angle among them; its interval is wider, and says so)."""
    return impacts[::planner_stride] if strategy in PLANNERS else impacts


def evaluate_cell(s: Strategy, engine: str, pert: Perturbation,
                  impacts: list[tuple[float, float]], run: RunRef | None = None) -> list[dict] | None:
    """One cell: ``s`` on ``engine`` under ``pert``, every impact, on an env with its own
    embedded server; None (and a message) if the agent cannot act there. The unit of work of
    ``evaluate``'s ``Executor.map`` (``run``: the agent's run directory as the executor ships
    it, ``Executor.ship``; the rows name ``s.source``)."""
    base = BipedEnv(engine=engine)
    try:
        with (run.opened() if run is not None else contextlib.nullcontext(None)) as where:
            policy = _policy(s, base, str(where) if where else s.source)
        if policy is None:
            print(f"transfer: {s.name} ({s.source}) cannot act on {engine}: skipped", file=sys.stderr)
            return None
        _set_scene(base, pert.scene)
        env = base
        if pert.zmp_noise_m:
            env = ZmpNoise(env, pert.zmp_noise_m)
        if pert.delay_steps:
            env = ControlDelay(env, pert.delay_steps)
        t0, cell = time.monotonic(), []
        for k, (mass, angle) in enumerate(impacts):
            ep = run_episode(env, policy, seed=k,
                             options={"ball_mass": mass, "release_angle_deg": angle})
            cell.append({"strategy": s.name, "trained_on": s.trained_on, "checkpoint": s.source,
                         "evaluated_on": engine, "perturbation": pert.name,
                         "ball_mass": mass, "release_angle_deg": angle,
                         "fallen": int(ep.terminated), "steps": ep.steps})
        wall = round(time.monotonic() - t0, 2)
        return [dict(r, cell_wall_s=wall) for r in cell]
    finally:
        base.close()


def evaluate(engines: list[str], perturbations: list[Perturbation], strategies: list[Strategy],
             impacts: list[tuple[float, float]], ex: Executor, progress=print,
             done: set[CellKey] = frozenset(), on_cell=None,
             planner_stride: int = 1) -> list[dict]:
    """Every cell not in ``done``, in ``evaluation_order`` (a strategy's whole row, every engine
    and perturbation, before the next strategy's), each one call of ``ex.map`` (this process at
    JOBS 1, worker processes, or Ray tasks); ``on_cell(rows)`` gets each cell as it finishes."""
    tasks = [(s, e, p, impacts_for(s.name, impacts, planner_stride))
             for s in evaluation_order(strategies) for e in engines for p in perturbations
             if cell_key(s, e, p.name) not in done]
    shipped = {s.source: ex.ship(s.source) for s in strategies if s.trained_on != "–"}
    rows: list[dict] = []

    def finish(i: int, cell: list[dict] | None) -> None:
        s, engine, pert, _ = tasks[i]
        if cell is None:
            return
        rows.extend(cell)
        if on_cell is not None:
            on_cell(cell)
        progress(f"transfer: {s.name} ({s.source}) on {engine} / {pert.name}: "
                 f"{sum(r['fallen'] for r in cell)}/{len(cell)} falls "
                 f"({cell[0]['cell_wall_s']:.0f} s)")

    ex.map(evaluate_cell, [(*t, shipped.get(t[0].source)) for t in tasks], finish)
    return rows


def cells(rows: list[dict]) -> dict[tuple[str, str, str, str], tuple[int, int]]:
    """(strategy, trained on, evaluated on, perturbation) -> (falls, episodes)."""
    out: dict[tuple[str, str, str, str], list[int]] = {}
    for r in rows:
        c = out.setdefault((r["strategy"], r["trained_on"], r["evaluated_on"], r["perturbation"]), [0, 0])
        c[0] += int(r["fallen"])
        c[1] += 1
    return {k: (v[0], v[1]) for k, v in out.items()}


def degradation(table: dict, strategy: str, trained_on: str, home: str) -> float | None:
    """Worst fall probability over engines and perturbations minus the nominal one on the
    strategy's home engine (its training engine; pybullet for a controller)."""
    nominal = table.get((strategy, trained_on, home, "nominal"))
    mine = [k / n for (s, t, _, _), (k, n) in table.items() if s == strategy and t == trained_on]
    if nominal is None or not mine:
        return None
    return max(mine) - nominal[0] / nominal[1]


def engine_change(rows: list[dict], engines: list[str], n_boot: int = N_BOOTSTRAP,
                  seed: int = 0) -> list[tuple]:
    """The change of simulator, nominal scene: for each strategy, its fall probability on its
    home engine (training engine; the first for a controller) and on each other one, over the
    same (checkpoint, impact) pairs, with the paired difference's 95 % percentile bootstrap
    interval over those pairs and how many pairs changed outcome. Rows (strategy, trained on,
    home, other, p home, p other, Δ, lo, hi, changed, pairs)."""
    rng = np.random.default_rng(seed)
    out = []
    nominal: dict[tuple[str, str], dict[str, dict[tuple, int]]] = {}
    for r in rows:
        if r["perturbation"] == "nominal":
            pair = (r["checkpoint"], float(r["ball_mass"]), float(r["release_angle_deg"]))
            nominal.setdefault((r["strategy"], r["trained_on"]), {}).setdefault(
                r["evaluated_on"], {})[pair] = int(r["fallen"])
    for (s, t), by_engine in sorted(nominal.items(), key=lambda kv: (kv[0][1] != "–", kv[0])):
        home = t if t in engines else engines[0]
        for other in (e for e in engines if e != home):
            if home not in by_engine or other not in by_engine:
                continue
            pairs = sorted(set(by_engine[home]) & set(by_engine[other]))
            if not pairs:
                continue
            a = np.array([by_engine[home][k] for k in pairs], float)
            b = np.array([by_engine[other][k] for k in pairs], float)
            d = b - a
            boot = d[rng.integers(0, len(d), (n_boot, len(d)))].mean(1)
            lo, hi = np.percentile(boot, [2.5, 97.5])
            out.append((s, t, home, other, a.mean(), b.mean(), d.mean(), lo, hi,
                        int(np.count_nonzero(d)), len(d)))
    return out


def _better_than_doing_nothing(table: dict, strategy: str, trained_on: str,
                               engines: list[str]) -> bool:
    """The locked waist itself, or a strategy whose nominal fall probability at home is below
    the locked waist's there (without a locked row: below 1)."""
    if strategy == "locked":
        return True
    home = trained_on if trained_on in engines else engines[0]
    k, n = table[(strategy, trained_on, home, "nominal")]
    locked = table.get(("locked", "–", home, "nominal"))
    return k / n < (locked[0] / locked[1] if locked else 1.0)


def _columns(table: dict, engines: list[str], perturbations: list[Perturbation]) -> list[tuple[str, str]]:
    return [(e, p.name) for e in engines for p in perturbations]


def write_report(rows: list[dict], out: Path, engines: list[str],
                 perturbations: list[Perturbation], scale: str,
                 missing: list[CellKey] = ()) -> Path:
    """``transfer.md`` and ``transfer.png`` from the rows (``transfer.csv`` is written as the
    cells finish)."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "transfer.md"
    path.write_text("\n".join(report_lines(rows, engines, perturbations, scale, missing)) + "\n")
    table = cells(rows)
    _heatmap(table, _strategy_keys(table), _columns(table, engines, perturbations),
             out / "transfer.png")
    return path


def _strategy_keys(table: dict) -> list[tuple[str, str]]:
    """(strategy, trained on) of the table's rows: the controllers first."""
    return sorted({(s, t) for s, t, _, _ in table}, key=lambda k: (k[1] != "–", k))


def report_lines(rows: list[dict], engines: list[str], perturbations: list[Perturbation],
                 scale: str, missing: list[CellKey] = ()) -> list[str]:
    """The report's Markdown: the matrix, the change of simulator, the headline; the time
    stated is the evaluation time of the cells, summed."""
    wall_s = sum({_row_key(r): float(r.get("cell_wall_s") or 0.0) for r in rows}.values())
    table = cells(rows)
    keys = _strategy_keys(table)
    cols = _columns(table, engines, perturbations)
    sizes: dict[str, set[int]] = {}
    for (s, _, _, _), (_, n) in table.items():
        sizes.setdefault(s, set()).add(n)
    common = max((n for ns in sizes.values() for n in ns), default=0)
    fewer = [f"{s} {'/'.join(map(str, sorted(ns)))}" for s, ns in sizes.items() if ns != {common}]
    per_cell = f"{common} impacts per cell" + (f" ({', '.join(fewer)}: a planner takes every "
                                                "K-th impact, `--planner-stride`)" if fewer else "")
    lines = [f"# Transfer matrix ({scale})", "",
             f"Fall probability (95 % Wilson interval) over {per_cell}; rows: "
             "strategy (trained on), columns: evaluated on / perturbation. "
             f"{len({_row_key(r) for r in rows})} cells (one checkpoint or controller on one "
             f"engine under one perturbation), evaluated in {wall_s:.0f} s.", ""]
    if missing:
        lines += [f"**Incomplete**: {len(missing)} cells not evaluated yet (the same command "
                  "evaluates them, reusing the rest):", ""]
        lines += [f"- {s} ({t}) `{c}` on {e} / {p}" for s, t, c, e, p in missing] + [""]
    if scale == "smoke":
        lines += ["**SCALE=smoke**: 4 impacts per cell only exercise the path; the numbers say "
                  "nothing. Use SCALE=paper.", ""]
    matrix = []
    for s, t in keys:
        cellv = []
        for e, p in cols:
            if (s, t, e, p) not in table:
                cellv.append("–")
                continue
            k, n = table[(s, t, e, p)]
            lo, hi = wilson_interval(k, n)
            cellv.append(f"{k / n:.2f} [{lo:.2f}, {hi:.2f}]")
        matrix.append([s, t] + cellv)
    lines += markdown_table(["strategy", "trained on"] + [f"{e} / {p}" for e, p in cols], matrix)
    change = engine_change(rows, engines)
    if change:
        lines += ["", "## Change of simulator (nominal scene)", "",
                  "Fall probability on the strategy's home engine (the one it was trained on; "
                  f"{engines[0]} for a controller) and on the other, over the same checkpoints and "
                  "impacts; Δ = other − home with a 95 % bootstrap interval over those pairs.", ""]
        lines += markdown_table(
            ["strategy", "trained on", "home", "other", "p home", "p other", "Δ [95 % CI]",
             "outcome changed"],
            [[s, t, home, other, f"{ph:.2f}", f"{po:.2f}", f"{d:+.2f} [{lo:+.2f}, {hi:+.2f}]",
              f"{k} / {n}"] for s, t, home, other, ph, po, d, lo, hi, k, n in change])
    lines += ["", "## Headline: degradation from each strategy's own nominal", "",
              "Worst fall probability over every engine and perturbation minus the nominal one "
              "on its home engine (the one it was trained on; pybullet for a controller).", ""]
    ranked = []
    for s, t in keys:
        home = t if t in engines else engines[0]
        deg = degradation(table, s, t, home)
        if deg is None:
            continue
        k, n = table[(s, t, home, "nominal")]
        ranked.append((deg, s, t, k / n))
    # least degradation first; ties: the one that falls less at home first
    ranked = verdicts.least_degraded([(r[0], r[3], r) for r in ranked])
    candidates = [r for r in ranked if _better_than_doing_nothing(table, r[1], r[2], engines)]
    # the standing strategies first: one that falls on every impact "degrades" by nothing, and
    # at the top of the table it would read as the most robust
    rest = [r for r in ranked if r not in candidates]
    lines += markdown_table(["strategy", "trained on", "nominal at home", "worst", "degradation",
                             "standing"],
                            [[s, t, f"{nom:.2f}", f"{nom + deg:.2f}", f"{deg:+.2f}", standing]
                             for group, standing in ((candidates, "yes"), (rest, "no"))
                             for deg, s, t, nom in group])
    if candidates:
        deg, s, t, nom = candidates[0]
        lines += ["", f"Degrades least: **{s}**{'' if t == '–' else f' (trained on {t})'}, "
                      f"{deg:+.2f} from its nominal {nom:.2f}. Candidates: the locked waist and "
                      "every strategy that falls less than it at home (*standing*; one that "
                      "falls more, or on every impact, has nothing to lose)."]
    return lines


def _present(rows: list[dict]) -> tuple[list[str], list[Perturbation]]:
    """The engines and perturbations the rows hold, in the matrix's order."""
    engines = list(dict.fromkeys(r["evaluated_on"] for r in rows))
    engines.sort(key=lambda e: (e != "pybullet", e))
    held = {r["perturbation"] for r in rows}
    return engines, [p for p in PERTURBATIONS if p.name in held]


def _outcomes_changed(rows: list[dict], perturbation: str) -> tuple[int, int]:
    """The most impacts of one cell whose outcome ``perturbation`` changes from the nominal
    scene's (same strategy, checkpoint, engine and impact), and that cell's size."""
    outcome: dict[tuple, dict[tuple, int]] = {}
    for r in rows:
        outcome.setdefault(_row_key(r), {})[(r["ball_mass"], r["release_angle_deg"])] = int(r["fallen"])
    worst = (0, 0)
    for (s, t, c, e, p), mine in outcome.items():
        nominal = outcome.get((s, t, c, e, "nominal"))
        if p != perturbation or nominal is None:
            continue
        changed = sum(mine[k] != nominal[k] for k in mine.keys() & nominal.keys())
        worst = max(worst, (changed, len(mine.keys() & nominal.keys())))
    return worst


def summary_lines(rows: list[dict]) -> list[str]:
    """One paragraph on the matrix: what a change of simulator, the robot's mass and the other
    perturbations do to the strategies that stand at all (the locked waist and those that fall
    less than it at home)."""
    engines, perts = _present(rows)
    table = cells(rows)
    keys = [k for k in _strategy_keys(table) if (k[0], k[1], k[1] if k[1] in engines else
                                                 engines[0], "nominal") in table]
    standing = [k for k in keys if _better_than_doing_nothing(table, *k, engines)]

    def shift(perturbation: str) -> list[float]:
        out = []
        for s, t in standing:
            home = t if t in engines else engines[0]
            if (s, t, home, perturbation) in table:
                (k, n), (k0, n0) = table[(s, t, home, perturbation)], table[(s, t, home, "nominal")]
                out.append(k / n - k0 / n0)
        return out

    parts = [f"{len(table)} cells, {len(rows)} episodes, {len(keys)} strategies "
             f"({', '.join(f'{s} ({t})' if t != '–' else s for s, t in keys)})"]
    change = engine_change(rows, engines)
    if change:
        worst = max(change, key=lambda c: abs(c[6]))
        parts.append(f"a change of simulator moves a strategy's nominal fall probability by "
                     f"{abs(worst[6]):.2f} at most ({worst[0]}, {worst[2]} → {worst[3]}: "
                     f"{worst[6]:+.2f} [{worst[7]:+.2f}, {worst[8]:+.2f}], paired over the same "
                     "impacts)")
    for name, words in (("mass-10", "10 % lighter links"), ("mass+10", "10 % heavier links")):
        d = shift(name)
        if d:
            lo, hi = f"{min(d):+.2f}", f"{max(d):+.2f}"
            by = lo if lo == hi else f"{lo} to {hi}"
            parts.append(f"{words} change the falls of the {len(d)} standing strategies by {by}")
    others = [p.name for p in perts if p.name not in ("nominal", "mass-10", "mass+10")]
    if others:
        said = [f"{p} {k} of {n}" for p in others for k, n in [_outcomes_changed(rows, p)] if n]
        parts.append("the other perturbations change at most this many impacts of a cell: "
                     + ", ".join(said))
    return ["; ".join(parts) + ". Standing: the locked waist and every strategy that falls less "
            "than it on its home engine."]


def docs_lines(root: Path, part: str) -> list[str]:
    """A part of the matrix's report from the data under ``root`` (a results root or the
    ledger): ``source`` (who evaluated which cells), ``report`` (the matrix, the change of
    simulator, the headline) or ``summary`` (one paragraph)."""
    data = root / "transfer.csv"
    if not data.exists():
        return ["(no transfer matrix in the ledger yet: `make transfer`, then `make publish`)"]
    if part == "source":
        records = [r for f in [root / SOURCE, *sorted(root.glob(f"also/*/{SOURCE}"))]
                   if f.exists() for r in json.loads(f.read_text())]
        return ([f"- {provenance.sentence(r, '')}: {r['cells']} cells." for r in records]
                or ["(evaluated before the matrix's record was kept: no machine or load)"])
    rows = read_rows(data)
    if part == "summary":
        return summary_lines(rows)
    if part != "report":
        raise protocol.BadArguments(f"transfer: no part {part!r}; known parts: source, report, "
                                    "summary")
    engines, perts = _present(rows)
    return demote_headings(report_lines(rows, engines, perts, "paper")[2:])


def _heatmap(table: dict, keys: list, cols: list, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = np.full((len(keys), len(cols)), np.nan)
    for i, (s, t) in enumerate(keys):
        for j, (e, p) in enumerate(cols):
            if (s, t, e, p) in table:
                k, n = table[(s, t, e, p)]
                data[i, j] = k / n
    fig, ax = plt.subplots(figsize=(1.0 + 0.55 * len(cols), 1.2 + 0.45 * len(keys)))
    im = ax.imshow(data, vmin=0.0, vmax=1.0, cmap="RdYlGn_r", aspect="auto")
    ax.set_xticks(range(len(cols)), [f"{e}\n{p}" for e, p in cols], rotation=90, fontsize=7)
    ax.set_yticks(range(len(keys)), [f"{s} ({t})" for s, t in keys], fontsize=8)
    for i in range(len(keys)):
        for j in range(len(cols)):
            if not np.isnan(data[i, j]):
                ax.text(j, i, f"{data[i, j]:.2f}", ha="center", va="center", fontsize=6)
    fig.colorbar(im, ax=ax, label="fall probability")
    ax.set_title("Transfer: fall probability by evaluation engine and perturbation", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _command(args: argparse.Namespace, agents: list[str], stride: int) -> str:
    """The command line that evaluates what this invocation evaluates (its provenance record)."""
    agent = f" --agent {' '.join(agents)}" if agents else ""
    return (f"python -m reproduction transfer --scale {args.scale} --engines {args.engines} "
            f"--perturbations {args.perturbations} --strategies '{args.strategies}' "
            f"--planner-stride {stride} --jobs {args.jobs or 1}{agent}")


def _add_record(path: Path, record: dict) -> None:
    """One more invocation's record in ``transfer.json`` (a list: a resumed matrix has several)."""
    records = json.loads(path.read_text()) if path.exists() else []
    path.write_text(json.dumps(records + [record], indent=1, sort_keys=True) + "\n")


def default_agents(args: argparse.Namespace) -> list[str]:
    """Every biped run the figures left under the scale's tree (``--from``), trained on pybullet
    (``results/runs/``) and on MuJoCo (``results/engine-mujoco/runs/``)."""
    return [str(d) for engine in (None, "mujoco")
            for d in sorted((protocol.runs_root(args, engine) / "runs" / "biped").glob("*/seed*"))
            if (d / "run.json").exists()]


def main(argv: list[str] | None = None) -> int:
    p = protocol.parser("transfer", __doc__, jobs_help="cells evaluated at a time, each in its "
                        "own worker and server (JOBS; default 1: in this process)")
    p.add_argument("--agent", nargs="*", default=None, metavar="DIR",
                   help="trained biped agents: run directories or policy exports (ledger/agents/...; "
                        "their run.json says the engine they were trained on; "
                        "default: every biped run under the scale's tree, pybullet and MuJoCo)")
    p.add_argument("--engines", default="pybullet,mujoco")
    p.add_argument("--perturbations", default=",".join(x.name for x in PERTURBATIONS))
    p.add_argument("--strategies", default=",".join(CONTROLLERS))
    p.add_argument("--report-only", action="store_true",
                   help="evaluate nothing: the report from the cells in transfer.csv")
    p.add_argument("--planner-stride", type=int, default=None, metavar="K",
                   help="a planner's cells (MB-MPC) take every K-th impact of the sweep (default: "
                   f"{PAPER_PLANNER_STRIDE} at paper scale, where it costs ≈ 15 min a cell on all "
                   "112; 1 at smoke)")
    p.add_argument("--fresh", action="store_true",
                   help="start over instead of reusing the finished cells of transfer.csv")
    return protocol.run("transfer", p, _main, argv)


def _main(args: argparse.Namespace) -> int:
    known = {x.name: x for x in PERTURBATIONS}
    unknown = [n for n in args.perturbations.split(",") if n and n not in known]
    if unknown:
        raise protocol.BadArguments(f"unknown perturbation(s) {', '.join(unknown)}; known: "
                                    f"{', '.join(known)}")
    perts = [known[n] for n in args.perturbations.split(",") if n]
    engines = [e for e in args.engines.split(",") if e]
    agents = default_agents(args) if args.agent is None else args.agent
    strategies = strategies_from([s for s in args.strategies.split(",") if s], agents)
    impacts = sweep(args.scale == "smoke")
    stride = args.planner_stride or (PAPER_PLANNER_STRIDE if args.scale == "paper" else 1)
    if stride < 1:
        raise protocol.BadArguments("--planner-stride must be at least 1")
    ex = protocol.executor(args)
    out = protocol.output_root(args)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "transfer.csv"
    if args.source == "ledger":   # the ledger's cells, reported again: nothing evaluated
        held = protocol.runs_root(args) / "transfer.csv"
        if not held.exists():
            raise protocol.BadArguments(f"--from ledger: the ledger holds no matrix at {held}")
        rows = read_rows(held)    # every cell, at whatever stride it was evaluated
        _write_rows(path, rows, append=False)    # the table the heatmap is drawn from, beside it
        print(f"transfer: {len(rows)} episodes from {held} (nothing evaluated)")
        strategies = sorted({Strategy(r["strategy"], r["trained_on"], r["checkpoint"])
                             for r in rows}, key=lambda x: (x.trained_on != "–", x.name, x.source))
        args.report_only, done = True, set()
    else:
        rows, done = ([], set()) if args.fresh else load_cells(path, impacts, stride)
    measurement = provenance.Measurement(_command(args, agents, stride))
    if not args.report_only:
        _write_rows(path, rows, append=False)  # only whole cells stay
        if done:
            print(f"transfer: reusing {len(done)} finished cells of {path}", flush=True)
        t0 = time.monotonic()
        try:
            rows += evaluate(engines, perts, strategies, impacts, ex,
                             progress=lambda m: print(m, flush=True), done=done,
                             on_cell=lambda cell: _write_rows(path, cell, append=True),
                             planner_stride=stride)
        except KeyboardInterrupt:
            print(f"transfer: interrupted; the finished cells are in {path}: the same command "
                  "goes on from there", file=sys.stderr)
            return 130
        print(f"transfer: evaluated in {time.monotonic() - t0:.0f} s of wall time "
              f"({args.jobs or 1} at a time)", flush=True)
        evaluated = len({_row_key(r) for r in rows} - done)
        if evaluated:
            _add_record(out / SOURCE, dict(measurement.record(), cells=evaluated))
    if not rows:
        print(f"transfer: no finished cell in {path}: nothing to report", file=sys.stderr)
        return 1
    have = {_row_key(r) for r in rows}
    missing = [k for e in engines for pt in perts for s in strategies
               if (k := cell_key(s, e, pt.name)) not in have]
    report = write_report(rows, out, engines, perts, args.scale, missing)
    print(report.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
