"""The verdict map: does each claim of the paper hold under every plausible reading of what it
leaves out? (issue 12; docs/verdict-map.md)

    python -m reproduction verdict-map                      # make verdict-map (paper scale)
    python -m reproduction verdict-map --scale smoke        # CI: the configurations `smoke:` lists
    python -m reproduction verdict-map --configs default,scene=light --seeds 1,2

`paper_figures/unknowns.yaml` lists the axes (what the paper leaves out, or a repair of what it
prints), each with a default and other values. A **configuration** is the default with one axis
changed (or a listed combination). For each one the figures' runs are made under it (by the same
pipeline: reused, resumed, set aside when stale), the baselines are scored on the same starts
under it, and every claim of Figures 9, 10 and 13 is judged by `reproduction.report.diff` under it, with
the reading (e.g. Eq. (24)'s unit) the configuration implies.

Runs are shared wherever they can be: a run's directory is named by the settings that change
*that* run (its family's env options, its algorithm's hyperparameters, its length), so a
configuration that changes only MB-MPC's horizon reruns MB-MPC alone, and the default
configuration is the figures' own runs (`results/runs/`).

Writes `<root>/verdict-map.md`, `.csv` and `.png` (claims × configurations, colour per verdict).
Claims about the protocol (how many runs) are left out of the map: the map chooses its seeds.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from client import hparams
from client.run_dir import DamagedRun, read_manifest
from client.tasks import FAMILIES, TASKS
from client.train import env_options

from ..core import provenance, reference, runs, variants
from ..execute import pipeline
from ..execute.jobs import take_back_sigint
from ..report import diff
from ..report.tables import demote_headings, markdown_table
from . import protocol

UNKNOWNS = diff.PAPER_FIGURES / "unknowns.yaml"
PROTOCOL_RULES = {"runs_per_group"}      # about how many runs were made: the map chooses that
DEFAULT = "default"
SHORT = {"reproduced": "R", "not reproduced": "✗", "inconclusive": "?", "vacuous": "V",
         "not testable": "–", "not comparable": "NC"}
COLORS = {"reproduced": "#4daf4a", "not reproduced": "#e41a1c", "inconclusive": "#ffd92f",
          "vacuous": "#984ea3", "not testable": "#d9d9d9", "not comparable": "#a6cee3"}
FALLBACK_RUN_S = {"paper": 90.0, "smoke": 6.0}   # a run's wall time when none was measured yet
LEARNABLE = 0.9                                   # a learner "within 10 % of the LQR"


# An axis of every family (its values set something of the servers, not of one task family).
ALL_FAMILIES = "all"


class MapError(ValueError):
    """An axis, value or configuration the scenes or hyperparameter files cannot take."""


@dataclass(frozen=True)
class Setting:
    axis: str
    value: str
    family: str | None              # None: every family (an axis of the server, e.g. physics)
    kind: str                       # unknown | deviation
    env: dict
    hyperparams: dict               # {} or {algorithms: [...] | "all", params: {...}}
    episodes_factor: float
    why: str
    is_default: bool
    physics: str | None = None      # the servers' physics profile (sim-server --physics-profile)

    def applies_to(self, family: str) -> bool:
        return self.family is None or self.family == family


@dataclass(frozen=True)
class Configuration:
    name: str                       # "default" or "axis=value+axis=value"
    family: str | None              # None: the default of every family
    settings: tuple[Setting, ...]   # the non-default ones
    why: str

    @property
    def kind(self) -> str:
        if not self.settings:
            return "default"
        return "deviation" if any(s.kind == "deviation" for s in self.settings) else "unknown"


# ----------------------------------------------------------------------------- the unknowns
def load_axes(path: Path = UNKNOWNS) -> tuple[dict, dict[str, dict[str, Setting]], dict]:
    """(families, axis -> value -> Setting, the whole document); MapError on a malformed file."""
    doc = hparams.read_yaml(path)
    families = doc["families"]
    axes: dict[str, dict[str, Setting]] = {}
    for a in doc["axes"]:
        if a["family"] not in families and a["family"] != ALL_FAMILIES:
            raise MapError(f"axis {a['id']}: unknown family {a['family']!r} "
                           f"(families: {', '.join(families)})")
        if a["kind"] not in ("unknown", "deviation"):
            raise MapError(f"axis {a['id']}: kind must be unknown or deviation, not {a['kind']!r}")
        if str(a["default"]) not in a["values"]:
            raise MapError(f"axis {a['id']}: its default {a['default']!r} is not one of its values")
        family = None if a["family"] == ALL_FAMILIES else a["family"]
        axes[a["id"]] = {
            str(v): Setting(a["id"], str(v), family, a["kind"], dict(spec.get("env") or {}),
                            dict(spec.get("hyperparams") or {}),
                            float(spec.get("episodes_factor", 1.0)), " ".join(str(spec["why"]).split()),
                            str(v) == str(a["default"]), spec.get("physics"))
            for v, spec in a["values"].items()}
    return families, axes, doc


def _parse_name(name: str, axes: dict[str, dict[str, Setting]]) -> tuple[Setting, ...]:
    if name == DEFAULT:
        return ()
    out = []
    for part in name.split("+"):
        axis, sep, value = part.partition("=")
        if not sep or axis not in axes:
            raise MapError(f"configuration {name!r}: unknown axis {axis!r} (axes: {', '.join(axes)})")
        if value not in axes[axis]:
            raise MapError(f"configuration {name!r}: axis {axis} has no value {value!r} "
                           f"(values: {', '.join(axes[axis])})")
        if not axes[axis][value].is_default:
            out.append(axes[axis][value])
    if len({s.family for s in out} - {None}) > 1:
        raise MapError(f"configuration {name!r} mixes task families")
    return tuple(out)


def configurations(path: Path = UNKNOWNS, names: list[str] | None = None,
                   smoke: bool = False) -> list[Configuration]:
    """The default, every axis value one at a time, the file's combinations; or the ones named."""
    families, axes, doc = load_axes(path)
    whys = {}
    if names is None and smoke:
        names = list(doc.get("smoke") or [])
    if names is None:
        names = [DEFAULT] + [f"{a}={v}" for a, values in axes.items()
                             for v, s in values.items() if not s.is_default]
        for combo in doc.get("combinations") or []:
            name = "+".join(f"{a}={v}" for a, v in combo["settings"].items())
            names.append(name)
            whys[name] = " ".join(str(combo["why"]).split())
    out = []
    for name in dict.fromkeys(names):
        settings = _parse_name(name, axes)
        why = whys.get(name) or "; ".join(s.why for s in settings) or "every axis at its default"
        family = next((s.family for s in settings if s.family), None)   # None: every family
        out.append(Configuration(name, family, settings, why))
    return out


def readings(config: Configuration) -> dict:
    """The readings (diff.READINGS_IN_FORCE) the configuration's runs are made under."""
    out = dict(diff.READINGS_IN_FORCE)
    for s in config.settings:
        out.update({k: v for k, v in s.env.items() if k in out})
    return out


# ----------------------------------------------------------------------------- runs
def _merged_env(settings: tuple[Setting, ...]) -> dict:
    env: dict[str, Any] = {}
    for s in settings:
        for key, value in s.env.items():
            if isinstance(value, dict):
                env[key] = {**env.get(key, {}), **value}
            else:
                env[key] = value
    return env


def _changes_for(algo: str, settings: tuple[Setting, ...], family: str) -> dict:
    """The hyperparameter values the settings change for ``algo`` (ones it already has drop)."""
    shipped = hparams.load(family, algo).params
    out = {}
    for s in settings:
        hp = s.hyperparams
        if not hp:
            continue
        algos = hp.get("algorithms", "all")
        if algos != "all" and algo not in algos:
            continue
        for key, value in hp["params"].items():
            if not variants.takes(algo, key, shipped):
                raise MapError(f"axis {s.axis}={s.value}: {algo} has no hyperparameter {key!r}; "
                               f"it takes {', '.join(variants.allowed(algo, shipped))}")
            if shipped.get(key, None) != value:
                out[key] = (value, s)
    return out


def _slug(parts: list[str]) -> str:
    text = "+".join(sorted(parts))
    return text if len(text) <= 80 else hashlib.sha1(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class PlannedRun:
    root: Path                       # the pipeline root it lives under
    spec: runs.RunSpec


def plan(config: Configuration, families: dict, base: Path, scale: str,
         seeds: list[int]) -> list[PlannedRun]:
    """Every run the configuration needs, each under the root its own settings name."""
    out = []
    for family in ([config.family] if config.family else list(families)):
        group = families[family]["group"]
        settings = tuple(s for s in config.settings if s.applies_to(family))
        physics = next((s.physics for s in settings if s.physics), runs.DEFAULT_PHYSICS)
        env = _merged_env(settings)
        env_options = tuple(f"{k}={json.dumps(v, sort_keys=True)}" for k, v in sorted(env.items()))
        factor = math.prod(s.episodes_factor for s in settings)
        env_parts = [f"{s.axis}={s.value}" for s in settings if s.env]
        factor_parts = [f"{s.axis}={s.value}" for s in settings if s.episodes_factor != 1.0]
        for algo in runs.group_algos(group):
            changes = _changes_for(algo, settings, FAMILIES[family].name)
            parts = list(dict.fromkeys(env_parts + factor_parts
                                       + sorted({f"{s.axis}={s.value}" for _, s in changes.values()})))
            # A profile alone shares the figures' runs of that profile (results/physics-<name>/)
            root = runs.scale_root(scale, base if not parts else base / "verdict-map" / _slug(parts),
                                   physics=physics)
            hp_dir = _write_hyperparams(root, family, algo, changes) if changes else None
            for task in runs.group_tasks(group):
                episodes, steps = runs.budget(scale, task, algo, hp_dir)
                if scale == "paper":   # the map's episode-budget factor applies to paper runs
                    episodes = int(round(episodes * factor))
                out += [PlannedRun(root, runs.RunSpec(task, algo, seed, episodes, steps, hp_dir,
                                                      env_options, physics)) for seed in seeds]
    return out


def _write_hyperparams(root: Path, family: str, algo: str, changes: dict) -> str:
    values = {key: (value, f"assumption: verdict map, {s.axis}={s.value}: {s.why}")
              for key, (value, s) in changes.items()}
    return str(variants.write(Path(root) / "hyperparams", family, algo, values))


def check_envs(config: Configuration, planned: list[PlannedRun]) -> None:
    """Build each env the configuration's runs will use once, so that an option its scene cannot
    take (an unknown scene parameter, a unit) fails before any run starts, naming the axis."""
    seen = set()
    for p in planned:
        key = (p.spec.family, p.spec.env_options)
        if not p.spec.env_options or key in seen:
            continue
        seen.add(key)
        try:
            env = TASKS[p.spec.task].make_env(engine="reference" if p.spec.family == "cart_table"
                                              else "pybullet", **env_options(list(p.spec.env_options)))
            env.close()
        except Exception as exc:   # noqa: BLE001 - whatever the env says, said with the axis
            raise MapError(f"configuration {config.name}: its env options "
                           f"{', '.join(p.spec.env_options)} are refused: {exc}") from None


def measured_run_seconds(base: Path) -> dict[tuple[str, str, int], float]:
    """Mean wall time of the complete runs on disk, by (task, algorithm, episodes)."""
    times: dict[tuple[str, str, int], list[float]] = {}
    for manifest in Path(base).glob("**/runs/*/*/seed*/run.json"):
        try:
            m = read_manifest(manifest.parent) or {}
        except DamagedRun:
            continue
        if m.get("status") == "complete" and m.get("total_wall_time_s"):
            times.setdefault((m["task"], m["algorithm"], int(m["episodes"])), []).append(
                float(m["total_wall_time_s"]))
    return {k: sum(v) / len(v) for k, v in times.items()}


def estimate(planned: list[PlannedRun], base: Path, scale: str, workers: int) -> tuple[int, float]:
    """(runs still to make, estimated wall seconds on `workers`) from measured per-run times."""
    measured = measured_run_seconds(base)
    todo = []
    for root in dict.fromkeys(p.root for p in planned):   # what the pipeline will not reuse
        mine = [p for p in planned if p.root == root]
        reuse = set(pipeline.plan(root, [p.spec for p in mine])[0])
        todo += [p for p in mine if p.spec not in reuse]
    total = 0.0
    for p in todo:
        key = (p.spec.task, p.spec.algo, p.spec.episodes)
        near = [v * p.spec.episodes / k[2] for k, v in measured.items()
                if k[:2] == key[:2] and k[2] > 0]
        total += measured.get(key, sum(near) / len(near) if near else FALLBACK_RUN_S[scale])
    return len(todo), total / max(1, workers)


# ----------------------------------------------------------------------------- verdicts
def evaluate(config: Configuration, planned: list[PlannedRun], families: dict, base: Path,
             scale: str) -> tuple[list[dict], list[dict]]:
    """(one row per claim, one row per cart-table task on learnability) for a configuration."""
    frames = []
    for root in dict.fromkeys(p.root for p in planned):
        try:
            frames.append(runs.load_episodes(root, [p.spec for p in planned if p.root == root]))
        except FileNotFoundError:
            pass
    df = pd.concat(frames, ignore_index=True) if frames else None
    cache = runs.scale_root(scale, base / "verdict-map")
    specs = [p.spec for p in planned]
    baselines, _note = reference.baseline_episodes(cache, specs, progress=lambda m: None)
    claims, learn = [], []
    for family in ([config.family] if config.family else list(families)):
        fam_specs = [s for s in specs if s.family == family]
        for figure in families[family]["figures"]:
            for claim in diff.load_claims(str(figure))["claims"]:
                row = {"configuration": config.name, "kind": config.kind, "family": family,
                       "figure": figure, "claim": claim["id"], "summary": claim["summary"]}
                if claim["rule"]["kind"] in PROTOCOL_RULES:
                    continue
                if df is None:
                    row.update(verdict="not testable", why="no complete run")
                else:
                    o = diff.evaluate(claim, df[df.task.isin({s.task for s in fam_specs})],
                                      baselines, readings(config))
                    row.update(verdict=o.verdict, why=o.why,
                               margin=o.margin, runs=o.runs)
                claims.append(row)
        if family == "cart_table" and df is not None and baselines is not None:
            learn += _learnability(config, df[df.task.isin({s.task for s in fam_specs})], baselines)
    return claims, learn


def _learnability(config: Configuration, df: pd.DataFrame, baselines: pd.DataFrame) -> list[dict]:
    values = diff.per_run(df, "final_score")
    rows = []
    for task, t in values.groupby("task"):
        best = t.groupby("algorithm")["value"].mean().sort_values()
        b = baselines[baselines.task == task].groupby("role")["score"].mean()
        lqr = float(b.get("classical", float("nan")))
        rows.append({"configuration": config.name, "task": task,
                     "zero_force": float(b.get("do-nothing", float("nan"))), "lqr": lqr,
                     "best_algorithm": best.index[-1], "best_final": float(best.iloc[-1]),
                     # where the LQR does worse than doing nothing it is no ceiling to measure by
                     "within_10pct_of_lqr": (bool(best.iloc[-1] >= LEARNABLE * lqr)
                                             if lqr >= float(b.get("do-nothing", -math.inf)) else None)})
    return rows


# ----------------------------------------------------------------------------- report
def heatmap(table: pd.DataFrame, configs: list[Configuration], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    claims = list(dict.fromkeys(table.claim))
    names = [c.name for c in configs]
    # Fixed geometry in inches (tight_layout squeezes the grid against an outside legend).
    cell, left, right, top, bottom = 0.55, 2.4, 1.9, 0.45, 1.5
    width, height = left + cell * len(names) + right, top + 0.3 * len(claims) + bottom
    fig = plt.figure(figsize=(width, height))
    ax = fig.add_axes((left / width, bottom / height, cell * len(names) / width,
                       0.3 * len(claims) / height))
    for i, claim in enumerate(claims):
        for j, name in enumerate(names):
            cell = table[(table.claim == claim) & (table.configuration == name)]
            verdict = cell.verdict.iloc[0] if len(cell) else None
            ax.add_patch(plt.Rectangle((j, i), 1, 1, color=COLORS.get(verdict, "white"), ec="white"))
            if verdict:
                ax.text(j + 0.5, i + 0.5, SHORT[verdict], ha="center", va="center", fontsize=7)
    ax.set_xlim(0, len(names))
    ax.set_ylim(len(claims), 0)
    ax.set_xticks([j + 0.5 for j in range(len(names))])
    ax.set_xticklabels([n.replace("+", "+\n") for n in names], rotation=60, ha="right", fontsize=7)
    ax.set_yticks([i + 0.5 for i in range(len(claims))])
    ax.set_yticklabels(claims, fontsize=7)
    ax.tick_params(length=0)
    for side in ax.spines.values():
        side.set_visible(False)
    ax.legend(handles=[Patch(color=c, label=f"{SHORT[v]} {v}") for v, c in COLORS.items()],
              loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    fig.suptitle("Each claim (rows) under each reading of the paper (columns)", fontsize=9,
                 x=0.02, ha="left", y=1 - 0.12 / height, va="top")
    path = out / "verdict-map.png"
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def summary_lines(table: pd.DataFrame, configs: list[Configuration]) -> tuple[list[str], list[str]]:
    """(per claim: reproduced in k of K plausible readings, ...; the flips against the default)."""
    kinds = {c.name: c.kind for c in configs}
    per_claim, flips = [], []
    for claim, t in table.groupby("claim", sort=False):
        plausible = t[t.configuration.map(kinds).isin(["default", "unknown"])]
        k = int((plausible.verdict == "reproduced").sum())
        dev = t[t.configuration.map(kinds) == "deviation"]
        devs = ", ".join(f"{r.configuration}: {r.verdict}" for r in dev.itertuples()) or "none run"
        per_claim.append(f"**{claim}**: reproduced in {k} of {len(plausible)} plausible readings "
                         f"(unknowns only); under deviations: {devs}")
        default = t[t.configuration == DEFAULT]
        if len(default):
            d = default.verdict.iloc[0]
            for r in t[(t.configuration != DEFAULT) & (t.verdict != d)].itertuples():
                flips.append((r.verdict != "inconclusive" and d != "inconclusive",
                              f"`{r.configuration}` turns **{claim}** from {d} to {r.verdict}"))
    # decisive flips first: to or from "inconclusive" only says more runs are needed
    flips.sort(key=lambda f: not f[0])
    return per_claim, [("" if decisive else "(undecided) ") + text for decisive, text in flips]


def report(table: pd.DataFrame, learn: pd.DataFrame, configs: list[Configuration], out: Path,
           header: list[str]) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    path = out / "verdict-map.md"
    path.write_text("\n".join(report_lines(table, learn, configs, header)) + "\n")
    table.to_csv(out / "verdict-map.csv", index=False)
    if len(learn):
        learn.to_csv(out / "verdict-map-learnability.csv", index=False)
    heatmap(table, configs, out)
    return path


def docs_lines(root: Path, part: str = "report") -> list[str]:
    """The map the ledger holds (``verdict-map.csv`` and its learnability table, published from
    a ``make verdict-map``), as its report has it (``part=report``, with how many of the file's
    configurations are in: the grid accumulates, a configuration at a time), in one paragraph
    with the configurations not in yet (``part=summary``), or what each one's runs cost
    (``part=budget``)."""
    if part not in ("report", "summary", "budget"):
        raise protocol.BadArguments(f"verdict-map: no part {part!r}; known parts: report, "
                                    "summary, budget")
    path = root / "verdict-map.csv"
    if not path.exists():
        return ["(no verdict map in the ledger yet: `make verdict-map`, then `make publish`)"]
    table = pd.read_csv(path)
    learn_path = root / "verdict-map-learnability.csv"
    learn = pd.read_csv(learn_path) if learn_path.exists() else pd.DataFrame()
    every = configurations()
    held = [c for c in every if c.name in set(table.configuration)]
    seeds = table.groupby("configuration")["runs"].max()   # runs per (task, algorithm)
    header = [f"{len(held)} of the {len(every)} configurations of `paper_figures/unknowns.yaml` "
              "are in the ledger: " + ", ".join(f"`{c.name}` ({seeds[c.name]:.0f} runs per task "
                                                "and algorithm)" for c in held)]
    if part == "budget":
        return budget_lines(root, held, seeds)
    if part == "summary":
        missing = [f"`{c.name}`" for c in every if c not in held]
        return [summary_paragraph(table, learn, held)
                + (f" Not in the ledger yet: {', '.join(missing)}." if missing else "")]
    return demote_headings(report_lines(table, learn, held, header)[2:])


def budget_lines(root: Path, configs: list[Configuration], seeds: "pd.Series",
                 scale: str = "paper") -> list[str]:
    """Per configuration the ledger holds: its runs, how many of them are its own (under
    ``verdict-map/<settings>/``, made for the map; the rest are shared: the figures' runs, or
    another configuration's), and the training wall time of its own runs as their run.json
    records it, summed and over two workers; the machines they ran on. What a configuration
    not in yet would cost is read off its kind's rows."""
    families, _, _ = load_axes()
    rows, total, machines = [], 0.0, set()
    with tempfile.TemporaryDirectory() as scratch:   # plan() writes variant files: not here
        for c in configs:
            n = seeds.get(c.name)     # NaN where none of its claims counts runs: the map's own
            n = int(seeds.max() if n is None or pd.isna(n) else n)
            planned = plan(c, families, Path(scratch), scale, list(range(1, n + 1)))
            own, wall = 0, 0.0
            for p in planned:
                rel = p.root.relative_to(scratch)
                path = runs.run_dir(root / rel, p.spec.task, p.spec.algo, p.spec.seed) / "run.json"
                if "verdict-map" not in rel.parts or not path.exists():
                    continue                            # the figures' own runs, shared
                own += 1
                meta = json.loads(path.read_text())
                wall += float(meta.get("total_wall_time_s") or 0.0)
                machines.add(provenance.machine_label(meta.get("machine")))
            total += wall
            rows.append([f"`{c.name}`", len(planned), own,
                         f"{wall / 60:.1f}" if own else "–", f"{wall / 120:.1f}" if own else "–"])
    lines = markdown_table(["configuration", "runs", "its own (made for the map)",
                            "their training wall time (min)", "on two workers (min)"], rows)
    return lines + ["", f"In all {total / 60:.0f} min of training ({total / 120:.0f} min on two "
                    f"workers), on {', '.join(sorted(str(m) for m in machines)) or 'no machine'}; "
                    "a run's start-up and the judging are not in it."]


def summary_paragraph(table: pd.DataFrame, learn: pd.DataFrame, configs: list[Configuration]) -> str:
    """The map in one paragraph: the claims whose verdict no configuration changes, those it
    changes decisively (not only to or from inconclusive) and by which, and whether any
    cart-table reading is learnable."""
    names = {c.name for c in configs}
    t = table[table.configuration.isin(names)]
    _, flips = summary_lines(t, configs)
    decisive = [f for f in flips if not f.startswith("(undecided)")]
    steady = []
    for claim, rows in t.groupby("claim", sort=False):
        verdicts = set(rows.verdict)
        if len(verdicts) == 1 and len(rows) > 1:
            steady.append(f"{claim} ({verdicts.pop()})")
    held = ", ".join(f"`{c.name}`" for c in configs)
    text = (f"Over the {len(configs)} configurations the ledger holds ({held}), "
            f"{len(steady)} of the {t.claim.nunique()} claims keep one verdict in every "
            f"configuration that judges them: " + "; ".join(steady) + ". ")
    text += (("Decisive changes (not only to or from inconclusive): " + "; ".join(decisive) + ". ")
             if decisive else "No configuration changes a verdict decisively (only to or from "
             "inconclusive). ")
    undecided = len(flips) - len(decisive)
    text += f"{undecided} other change{'s' if undecided != 1 else ''} go{'es' if undecided == 1 else ''} to or from inconclusive."
    if len(learn):
        lt = learn[learn.configuration.isin(names)]
        judged = lt[lt.within_10pct_of_lqr.notna()]          # empty: the LQR below zero force
        learnable = judged[judged.within_10pct_of_lqr.astype(str) == "True"]
        text += (f" Where the LQR beats zero force ({len(judged)} of the {len(lt)} readings and "
                 "tasks), " + ("no learner comes within "
                 f"{100 * (1 - LEARNABLE):.0f} % of it in its budget" if learnable.empty else
                 "the best learner comes within it on " + ", ".join(
                     f"{r.configuration} {r.task}" for r in learnable.itertuples())))
        best = lt.loc[lt.best_final.idxmax()]
        text += (f" (the best final score anywhere: {best.best_final:.1f}, {best.best_algorithm} "
                 f"on {best.task} under `{best.configuration}`, where the LQR scores "
                 f"{best.lqr:.1f}).")
    return text


def report_lines(table: pd.DataFrame, learn: pd.DataFrame, configs: list[Configuration],
                 header: list[str]) -> list[str]:
    """The map's report: the grid of verdicts, what flips one, per claim, learnability."""
    names = [c.name for c in configs]
    md = ["# The verdict map: each claim under each reading of what the paper leaves out", ""]
    md += [f"- {h}" for h in header]
    md += ["", "Configurations: the default (every axis as the figures use it), each axis of "
           "`paper_figures/unknowns.yaml` changed alone, and the file's combinations. *unknown*: "
           "a reading of what the paper does not say; *deviation*: a change to what it prints "
           "(reported apart). Verdicts as in the figures' diffs (`reproduction.report.diff`): "
           + ", ".join(f"{SHORT[v]} = {v}" for v in diff.VERDICTS) + "; a blank cell: the "
           "claim is about another task family.", ""]
    grid = []
    for claim, t in table.groupby("claim", sort=False):
        cells = []
        for name in names:
            c = t[t.configuration == name]
            cells.append(SHORT[c.verdict.iloc[0]] if len(c) else "")
        grid.append([claim] + cells)
    md += markdown_table(["claim"] + names, grid)
    per_claim, flips = summary_lines(table, configs)
    md += ["", "## What flips a verdict", "",
           "Against the default's verdict; a change to or from *inconclusive* is marked "
           "(undecided): the runs there cannot decide either way, and the intervals say how "
           "many more would.", ""]
    if DEFAULT not in names:
        md += ["- the default configuration is not in this map: nothing to compare with"]
    else:
        md += [f"- {f}" for f in flips] or ["- nothing: every configuration gives the default's verdicts"]
    md += ["", "## Per claim", ""] + [f"- {line}" for line in per_claim]
    if len(learn):
        md += ["", "## Learnability of each cart-table reading", "",
               "Mean score per episode of zero force and of the LQR (Eq. 6, designed for that "
               "scene) on the runs' own starts; the best learner's final score (mean over runs of "
               f"the last 10 % of episodes). *learnable*: the best learner within "
               f"{100 * (1 - LEARNABLE):.0f} % of the LQR.", ""]
        md += markdown_table(
            ["configuration", "task", "zero force", "LQR", "best learner", "learnable"],
            [[r.configuration, r.task, f"{r.zero_force:.1f}", f"{r.lqr:.1f}",
              f"{runs.ALGO_LABELS.get(r.best_algorithm, r.best_algorithm)} {r.best_final:.1f}",
              "n/a: the LQR does worse than zero force here" if r.within_10pct_of_lqr is None
              else "yes" if r.within_10pct_of_lqr else "no"] for r in learn.itertuples()])
        if not (learn.within_10pct_of_lqr == True).any():  # noqa: E712 - None is "n/a"
            md += ["", "No configuration here lets any learner get within 10 % of the LQR in its "
                   "budget."]
    md += ["", "## Configurations", ""]
    md += [f"- `{c.name}` ({c.kind}): {c.why}" for c in configs]
    return md


# ----------------------------------------------------------------------------- command
def main(argv: list[str] | None = None) -> int:
    take_back_sigint()
    p = protocol.parser("verdict-map", __doc__, source=False,
                        jobs_help="runs at a time (JOBS; default: the cores)")
    p.add_argument("--configs", default=None,
                   help="only these configurations (comma-separated names, e.g. default,scene=light)")
    p.add_argument("--seeds", default=None, help="seeds (comma-separated; default unknowns.yaml's, "
                   "the first one at SCALE=smoke)")
    p.add_argument("--n-seeds", type=int, default=None, help="seeds 1..N (instead of --seeds)")
    p.add_argument("--unknowns", type=Path, default=UNKNOWNS)
    p.add_argument("--no-run", action="store_true", help="map the runs already on disk")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    if args.n_seeds:
        args.seeds = ",".join(str(s) for s in range(1, args.n_seeds + 1))
    try:
        families, _, _ = load_axes(args.unknowns)
        configs = configurations(args.unknowns, args.configs.split(",") if args.configs else None,
                                 smoke=args.scale == "smoke")
        plans = {}
        for c in configs:
            seeds = ([int(s) for s in args.seeds.split(",")] if args.seeds else
                     list(families[c.family or next(iter(families))]["seeds"]))
            if args.scale == "smoke" and not args.seeds:
                seeds = seeds[:1]
            plans[c.name] = plan(c, families, args.out, args.scale, seeds)
            check_envs(c, plans[c.name])
    except (MapError, hparams.HyperparamError) as exc:
        print(f"verdict-map: {exc}", file=sys.stderr)
        return 2
    every = {(p.root, p.spec) for planned in plans.values() for p in planned}
    workers = args.jobs or max(1, os.cpu_count() or 1)
    todo, seconds = estimate([PlannedRun(r, s) for r, s in every], args.out, args.scale, workers)
    print(f"verdict map: {len(configs)} configurations, {len(every)} distinct runs "
          f"({todo} to make); estimated {seconds / 60:.0f} min on {workers} worker(s), "
          "from the measured time of runs on disk", flush=True)
    t0 = time.monotonic()
    by_root: dict[Path, list[runs.RunSpec]] = {}
    for r, s in sorted(every, key=lambda x: (str(x[0]), x[1].name)):
        by_root.setdefault(r, []).append(s)
    code = pipeline.run_roots([] if args.no_run else list(by_root.items()), jobs=args.jobs,
                              executor=args.executor, progress=not args.no_progress)
    if code:
        return code
    rows, learn = [], []
    for c in configs:
        claims, lrn = evaluate(c, plans[c.name], families, args.out, args.scale)
        rows += claims
        learn += lrn
    table, learn_df = pd.DataFrame(rows), pd.DataFrame(learn)
    seeds_used = sorted({p.spec.seed for planned in plans.values() for p in planned})
    header = [f"scale: {args.scale}; seeds {', '.join(map(str, seeds_used))} per (task, algorithm); "
              f"{len(every)} distinct runs over {len(configs)} configurations",
              f"wall time of this command: {time.monotonic() - t0:.0f} s "
              f"(estimated beforehand: {seconds:.0f} s for {todo} runs to make)"]
    if args.scale == "smoke":
        header.append("**SCALE=smoke**: runs this short only exercise the path; no verdict "
                      "here means anything")
    out = runs.scale_root(args.scale, args.out)
    path = report(table, learn_df, configs, out, header)
    print(f"verdict map: {path} and {path.with_suffix('.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
