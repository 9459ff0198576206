"""`python -m reproduction docs` (`make docs`): the blocks of the README and docs/ that publish
results, regenerated from the evidence ledger (issue 26, item 4).

A generated block sits between two markers in the Markdown; the prose around it is written by
hand, the block never is:

    <!-- ledger: verdicts figures=9,10,11 -->
    ... written by this command ...
    <!-- /ledger -->

The word after ``ledger:`` names the generator (``GENERATORS``), the ``key=value`` words are its
arguments. ``--check`` writes nothing: it regenerates every block and fails (exit 1), naming the
file, the block and the first line that differs, when a committed block is not what the ledger
gives (``tests/test_ledger.py`` runs it in ``make test``).

Generators:

- ``verdicts figures=9,10,11``: per figure, the verdict totals, then every claim with its
  verdict and the margin and 95 % interval it rests on, from the ledger's paper-scale runs
  (the same rules and baselines as ``make figure-N``; docs/decisions.md, Verdicts);
- ``verdicts ... physics=vrep``: the same from the ledger's runs of another physics profile;
- ``physics-flips figures=9,13 physics=vrep``: per claim, its verdict under the default profile
  and under another, and which flip (issue 27);
- ``physics-wall-times group=biped physics=vrep``: the mean training wall time per run under
  each profile, from the runs' own records;
- ``bench name=bench_physics_profile``: what that benchmark printed in its newest published
  run, with its machine and load;
- ``verdict-changes against=FILE``: per figure and verdict, the claims that had it as published
  (a ledger table transcribed from the docs of an earlier commit) and on the ledger's runs;
- ``figure-runs group=cart-table|biped``: per task, the do-nothing and classical policies and
  each algorithm's runs: final score, how many final episodes last the full episode, their length;
- ``reference-scores group=cart-table``: per task, the do-nothing and classical policies' mean
  score and their episodes' lengths, in one sentence;
- ``table1``: the values the biped's hyperparameter files take from Table 1 (read from the
  files, the one place they live);
- ``ledger-runs``: what the ledger holds, per group of runs, with the machines and commits;
- ``zmp-unit seeds=1,2``: the biped's runs under Eq. (24) in metres and in centimetres: first
  scores, episode lengths, standing episodes;
- ``training-rates group=cart-table``: per algorithm, the ledger's runs' training steps/s and
  longest run, and the group's training time;
- ``no-data``: every block of the docs marked *No data*, per document (what the ledger lacks);
- ``recheck``: every published ``make recheck``: ledger runs trained again, on which machine,
  equal or from which episode they differ;
- ``fall-summary``: one sentence on that sweep, the learned waists against the classical one;
- ``fall-probability``: the ledger's sweep, per strategy, and the abstract's claim on it;
- ``fall-thresholds``: per strategy of that sweep, the impact momenta it saves;
- ``fall-slides strategies=locked,model_zmp``: how far their feet slid there, and the sweep's span;
- ``profile-gap part=source|cart-table|calibration|sweep|disagreements``: what the vrep physics
  profile does to the scenes, from ``python -m bench.profile_gap --sweep``'s data (issue 27);
- ``crosscheck-saturation task=biped``: every DDPG-family run of the task in the ledger, ours
  at every seed there: final score and final episodes' length per run, and the rule on all of
  them;
- ``extension group=biped-extended``: an extension figure's report table (SAC beside the
  paper's algorithms), from the ledger's runs of the group;
- ``ablation study=ddpg-biped``: an ablation's table (one change at a time) from its per-run data;
- ``engine-gap part=source|summary|disagreements``: the same impacts on pybullet and MuJoCo
  (``python -m reproduction engine-gap``'s data);
- ``pendulum-check part=results|summary|variants``: the Pendulum check's table from the ledger's
  run records, one sentence of its verdicts, and each ``--set`` variant beside the check's own runs at the same seeds;
- ``transfer part=source|report|summary``: the transfer matrix the ledger holds (who evaluated
  which cells; the report's matrix, change of simulator and headline; one paragraph);
- ``video task=biped``: the newest published ``make video``: who filmed it, the impact, how each
  panel's episode ended;
- ``verdict-map``: the verdict map the ledger holds, as its report has it, with how many of the
  configurations are in; ``verdict-map part=summary``: in one paragraph, with those not in yet;
  ``verdict-map part=budget``: what each configuration's own runs cost, from their records;
- ``scene-facts part=agreement|balance|zmp|source``: the cart-table engines against the reference
  engine, the LQR's peak tilt and force, the fall with no force, the biped's ZMP (``make scene-facts``);
- ``demo``: what the newest published ``make demo`` printed, with its machine;
- ``crosscheck tasks=biped,cart-table-2``: the Stable-Baselines3 grid on those tasks as far as
  the ledger holds it (how much is in, final scores beside ours, verdicts).
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
from client.hparams import read_yaml
from client.run_dir import MANIFEST

from ..core import ledger as ledger_core
from ..core import provenance, reference, runs
from ..core.runs import LEDGER, REPO
from ..report import diff, stats
from ..report.tables import demote_headings, markdown_table
from . import (ablation, crosscheck, demo, engine_gap, extensions, fall_probability,
               figure_targets, numerals, pendulum_check, profile_gap, protocol, scene_facts,
               transfer, verdict_map, video)
from .figure_targets import SCORE_FIGURES, TARGETS

DOCUMENTS = ("README.md", "docs/*.md", "ledger/README.md")
BLOCK = re.compile(r"(<!-- ledger: (?P<spec>[^>]*?) -->\n)(?P<body>.*?)(<!-- /ledger -->)", re.S)


# One docs run judges each figure's claims once, whichever blocks print them (cleared per run).
_JUDGED: dict[tuple[Path, str, str], tuple[int, list[tuple[dict, diff.Outcome]]]] = {}


def _figure_results(ledger: Path, figure: str, physics: str = runs.DEFAULT_PHYSICS
                    ) -> tuple[int, list[tuple[dict, diff.Outcome]]]:
    """(runs, every claim of the figure with its outcome) from the ledger's paper-scale runs
    (of the physics profile), with the same rules and baselines as ``make figure-N``."""
    key = (Path(ledger), figure, physics)
    if key not in _JUDGED:
        _JUDGED[key] = _judge(ledger, figure, physics)
    return _JUDGED[key]


def _judge(ledger: Path, figure: str, physics: str) -> tuple[int, list[tuple[dict, diff.Outcome]]]:
    group = TARGETS[f"figure-{figure}"][0]
    specs = runs.specs(group, "paper", physics=physics)
    root = runs.scale_root("paper", ledger, physics=physics)
    df = runs.load_episodes(root, specs)
    baselines = None
    if figure in SCORE_FIGURES:
        with reference.read_only_cache(root) as cache:
            baselines, _ = reference.baseline_episodes(cache, specs,
                                                       progress=lambda _m: None)
    return (len(df.groupby(["task", "algorithm", "seed"])),
            [(c, diff.evaluate(c, df, baselines))
             for c in diff.load_claims(f"figure-{figure}")["claims"]])


def _verdicts(ledger: Path, figures: str, physics: str = runs.DEFAULT_PHYSICS) -> list[str]:
    out: list[str] = []
    totals, claims = [], []
    for figure in figures.split(","):
        n_runs, results = _figure_results(ledger, figure, physics)
        counts = pd.Series([o.verdict for _, o in results]).value_counts()
        totals.append([figure, n_runs, *[counts.get(v, 0) for v in diff.VERDICTS]])
        for c, o in results:
            number = (f"{o.margin:.4g} [{o.ci[0]:.4g}, {o.ci[1]:.4g}]"
                      if o.margin is not None and o.ci is not None else "–")
            claims.append([figure, f"{c['id']}: {c['summary']}", f"**{o.verdict}**", number])
    out += markdown_table(["figure", "runs", *diff.VERDICTS], totals)
    out += ["", "Per claim (margin: positive when the claim holds; 95 % bootstrap interval over "
            "runs; `results/figure-N-diff.md` has each rule and its numbers):", ""]
    out += markdown_table(["figure", "claim", "verdict", "margin [95 % interval]"], claims)
    return out


def _physics_flips(ledger: Path, figures: str, physics: str) -> list[str]:
    """Per claim, its verdict on the ledger's runs of the default physics profile and of
    ``physics`` (the same figures, seeds and rules), and whether it flips."""
    rows, flips, missing = [], 0, []
    for figure in figures.split(","):
        try:
            _, other = _figure_results(ledger, figure, physics)
        except FileNotFoundError:          # no run of that profile published for the figure
            missing.append(figure)
            continue
        _, mine = _figure_results(ledger, figure)
        for (c, o_default), (_, o_other) in zip(mine, other):
            flipped = o_default.verdict != o_other.verdict
            flips += flipped
            rows.append([figure, f"{c['id']}: {c['summary']}", o_default.verdict, o_other.verdict,
                         "**flips**" if flipped else ""])
    out = [f"{flips} of {len(rows)} claims change verdict under `{physics}`"
           + (f"; not in the ledger yet under it: Figure {', '.join(missing)}" if missing else "")
           + ".", ""]
    return out + markdown_table(["figure", "claim", runs.DEFAULT_PHYSICS, physics, ""], rows)


def _physics_wall_times(ledger: Path, group: str, physics: str) -> list[str]:
    """Per task and algorithm of the figure group, the mean training wall time per run of the
    ledger's runs under the default profile and under ``physics`` (run.json's
    total_wall_time_s), over the seeds both profiles have (a seed run under one only is no
    comparison), and their ratio."""
    rows = []
    for task in runs.group_tasks(group):
        for algo in runs.group_algos(group):
            walls = []
            for profile in (runs.DEFAULT_PHYSICS, physics):
                root = runs.scale_root("paper", ledger, physics=profile)
                walls.append({m.parent.name: float(json.loads(m.read_text()).get("total_wall_time_s") or 0)
                              for m in sorted((root / "runs" / task / algo).glob(f"seed*/{MANIFEST}"))})
            seeds = sorted(set(walls[0]) & set(walls[1]))
            n = len(seeds)
            t0, t1 = (sum(w[s] for s in seeds) / n if n else None for w in walls)
            rows.append([task, runs.ALGO_LABELS.get(algo, algo),
                         f"{t0:.0f} ({n})" if t0 else "–", f"{t1:.0f} ({n})" if t1 else "–",
                         f"{t1 / t0:.2f}" if t0 and t1 else "–"])
    return markdown_table(["task", "algorithm", f"{runs.DEFAULT_PHYSICS}: s per run (runs)",
                           f"{physics}: s per run (runs)", f"{physics} / {runs.DEFAULT_PHYSICS}"],
                          rows)


def _bench(ledger: Path, name: str) -> list[str]:
    """What ``python -m bench.<name>`` printed in its newest published run (``make bench``),
    with when, where and at what load it ran."""
    newest = None
    for record in [ledger / "bench" / "bench-record.json",
                   *sorted(ledger.glob("bench/also/*/bench-record.json"))]:
        entry = json.loads(record.read_text()).get(name) if record.exists() else None
        if entry and (newest is None or entry.get("started_unix", 0) >= newest.get("started_unix", 0)):
            newest = entry
    if newest is None:
        return [f"(no run of `python -m bench.{name}` in the ledger yet: `make bench "
                f"BENCHES={name}`, then `make publish`)"]
    return [provenance.sentence(newest, ":"), "", "```",
            *newest["output"].strip("\n").splitlines(), "```"]


def _verdict_changes(ledger: Path, against: str) -> list[str]:
    """Per figure and verdict, how many claims had it as published (``against``: a table of
    the ledger, one row per figure) and how many have it on the ledger's runs."""
    published = pd.read_csv(ledger / against, dtype={"figure": str}).set_index("figure")
    rows, changed = [], 0
    for figure in published.index:
        _, results = _figure_results(ledger, figure)
        counts = pd.Series([o.verdict for _, o in results]).value_counts()
        for verdict in diff.VERDICTS:
            before, now = int(published.loc[figure, verdict]), int(counts.get(verdict, 0))
            if before or now:
                changed += before != now
                rows.append([figure, verdict, before, now, "**changed**" if before != now else ""])
    return ([f"{changed} of {len(rows)} counts differ from the published ones.", ""]
            + markdown_table(["figure", "verdict", "claims, as published", "claims, from the ledger",
                              ""], rows))


def _figure_runs(ledger: Path, group: str) -> list[str]:
    """Per task of the figure group, the do-nothing and classical policies and each algorithm's
    runs as the ledger holds them: final score (last 10 % of a run's episodes), the share of
    those episodes that last the full episode, and their mean length."""
    specs = runs.specs(group, "paper")
    df = runs.load_episodes(ledger, specs)
    with reference.read_only_cache(ledger) as cache:
        baselines, _ = reference.baseline_episodes(cache, specs, progress=lambda _m: None)
    rows = []
    for task in dict.fromkeys(s.task for s in specs):
        full = max(s.max_steps for s in specs if s.task == task)
        if baselines is not None:
            for role, b in baselines[baselines.task == task].groupby("role", sort=False):
                rows.append([task, f"{role}: {b['policy'].iloc[0]}", "–", f"{b['score'].mean():.1f}",
                             f"{(b['steps'] >= full).mean():.0%}", f"{b['steps'].mean():.0f}"])
        for algo, g in df[df.task == task].groupby("algorithm", sort=False):
            finals, standing, length = [], [], []
            for _, r in g.groupby("seed"):
                last = r.sort_values("episode").tail(stats.final_window(len(r)))
                finals.append(stats.final_score(r.sort_values("episode")["score"]))
                standing.append((last["steps"] >= full).mean())
                length.append(last["steps"].mean())
            rows.append([task, runs.ALGO_LABELS.get(algo, algo), len(finals),
                         f"{stats.iqm(finals):.1f} ({min(finals):.0f}–{max(finals):.0f})",
                         f"{np.mean(standing):.0%} ({min(standing):.0%}–{max(standing):.0%})",
                         f"{np.mean(length):.0f}"])
    return markdown_table(["task", "policy", "runs", "final score: IQM (per-run range)",
                           "final episodes lasting the full episode: mean (per-run range)",
                           "mean length of the final episodes (steps)"], rows)


def _reference_scores(ledger: Path, group: str) -> list[str]:
    """One sentence per task of the figure group: the do-nothing and classical policies' mean
    score over the starts of the figures' episodes, and how long their episodes last (the
    ceiling and the floor a learner is read against)."""
    specs = runs.specs(group, "paper")
    with reference.read_only_cache(ledger) as cache:
        baselines, note = reference.baseline_episodes(cache, specs, progress=lambda _m: None)
    if baselines is None:
        return [f"(no reference scores in the ledger: {note})"]
    step_s = scene_facts.DT                         # one env step: the paper's 10 ms
    parts = []
    for task in dict.fromkeys(s.task for s in specs):
        starts = baselines[baselines.task == task]
        said = []
        for role, b in starts.groupby("role", sort=False):
            lo, hi = int(b["steps"].min()), int(b["steps"].max())
            lasts = (f"every episode {lo} steps ({lo * step_s:.2f} s)" if lo == hi else
                     f"episodes of {lo}–{hi} steps ({lo * step_s:.2f}–{hi * step_s:.2f} s)")
            said.append(f"{b['policy'].iloc[0]} ({role}) {b['score'].mean():.1f}, {lasts}")
        n = starts.groupby("role").size().max()
        parts.append(f"{task}, the mean over the {n} episodes of its runs: " + "; ".join(said))
    return ["Reference scores in the ledger (`ledger/baseline-episodes.csv`, each policy on the "
            "starts of the figures' episodes): " + ". ".join(parts) + "."]


def _table1(_ledger: Path) -> list[str]:
    """The values the biped's hyperparameter files take from the paper's Table 1, as the files
    hold them (not the ledger: the files are the one place they live)."""
    out = []
    for algo in ("ddpg", "mbmpc"):
        params = read_yaml(REPO / "hyperparams" / "biped" / f"{algo}.yaml")
        values = [f"{name} {entry['value']}" for section in params.values()
                  if isinstance(section, dict) for name, entry in section.items()
                  if isinstance(entry, dict) and str(entry.get("source", "")).startswith("Table 1")]
        out.append(f"- {runs.ALGO_LABELS.get(algo, algo)}: " + ", ".join(values))
    return out


def _ledger_runs(ledger: Path) -> list[str]:
    groups: dict[tuple[str, str], list[dict]] = {}
    for manifest in sorted(ledger.rglob(MANIFEST)):
        if "also" in manifest.relative_to(ledger).parts:
            continue
        meta = json.loads(manifest.read_text())
        groups.setdefault((str(manifest.parent.parent.parent.relative_to(ledger)),
                           meta["algorithm"]), []).append(meta)
    rows = []
    for (where, algo), metas in sorted(groups.items()):
        cpus = sorted({(m.get("machine") or {}).get("cpu", "not recorded") for m in metas})
        commits = sorted({str(m.get("git_commit", ""))[:7] for m in metas})
        rows.append([f"`{where}`", algo, len(metas),
                     f"{sum(float(m.get('total_wall_time_s') or 0) for m in metas):.0f}",
                     ", ".join(cpus), ", ".join(commits)])
    return markdown_table(["runs under", "algorithm", "runs", "training wall time (s)",
                           "CPU", "commit"], rows)


def _fall_probability(ledger: Path) -> list[str]:
    """The fall-probability sweep the ledger holds: per strategy, and the abstract's claim."""
    path = ledger / "fall-probability.csv"
    if not path.exists():
        return ["(no fall-probability sweep in the ledger yet)"]
    rows = fall_probability.read_rows(path)
    verdicts = [line for line in fall_probability.claim_lines(rows) if line.startswith("- **")]
    return (fall_probability.strategy_table(rows)
            + ["", f"Against the {fall_probability.BASELINE} waist, impact by impact (the same "
               f"{sum(r['strategy'] == fall_probability.BASELINE for r in rows)} impacts for "
               "every strategy):", ""] + fall_probability.paired_table(rows)
            + ["", "Falls per impact-momentum band (N·s): falls / impacts, probability [95 % "
               "Wilson]:", ""] + fall_probability.band_table(rows)
            + ["", "The abstract's claim (`paper_figures/fall-probability.yaml`: P(fall | locked) "
               "− P(fall | strategy) > 0, paired bootstrap over impacts and runs), on this sweep:",
               ""] + verdicts)


def _fall_summary(ledger: Path) -> list[str]:
    """One sentence on the ledger's sweep: the learned waists against the classical controller
    and the locked waist (fall probability, 95 % Wilson interval, checkpoints pooled)."""
    path = ledger / "fall-probability.csv"
    if not path.exists():
        return ["(no fall-probability sweep in the ledger yet)"]
    rows = fall_probability.read_rows(path)

    def p(name: str) -> tuple[float, float, float, int]:
        rs = [r for r in rows if r["strategy"] == name]
        k = sum(r["fallen"] for r in rs)
        return (k / len(rs), *stats.wilson_interval(k, len(rs)), len(rs))

    fmt = lambda v: f"{v[0]:.2f} [{v[1]:.2f}, {v[2]:.2f}]"   # noqa: E731
    names = list(dict.fromkeys(r["strategy"] for r in rows))
    learned = [n for n in names if n in fall_probability.LEARNED]
    classical, locked = p("model_zmp"), p(fall_probability.BASELINE)
    beats = [n for n in learned if p(n)[2] < classical[1]]     # interval wholly below
    n_impacts = locked[3]
    head = (f"over the ledger's {n_impacts}-impact sweep, " +
            ("no learned waist beats" if not beats else ", ".join(beats) + " beat")
            + f" the classical controller's {fmt(classical)}; the locked waist "
            f"{fmt(locked)}; ")
    parts = []
    for n in learned:
        k = len({r["checkpoint"] for r in rows if r["strategy"] == n})
        parts.append(f"{runs.ALGO_LABELS.get(n, n)} {fmt(p(n))} ({k} checkpoints pooled)")
    return [f"- **Fall probability** {head}" + ", ".join(parts) + " (`docs/results.md`, Fall "
            "probability)."]


def _fall_thresholds(ledger: Path) -> list[str]:
    """Per strategy of the ledger's sweep, the impact momenta it saves (below which every
    impact, above which none), and the largest any strategy saves."""
    path = ledger / "fall-probability.csv"
    if not path.exists():
        return ["(no fall-probability sweep in the ledger yet)"]
    return fall_probability.threshold_lines(fall_probability.read_rows(path))


def _fall_slides(ledger: Path, strategies: str) -> list[str]:
    """How far the feet of ``strategies`` slid on the ledger's sweep (``slide_summary``), and
    the impact momenta the sweep spans."""
    path = ledger / "fall-probability.csv"
    if not path.exists():
        return ["(no fall-probability sweep in the ledger yet)"]
    rows = fall_probability.read_rows(path)
    names = strategies.split(",")
    first = [r for r in rows if r["strategy"] == names[0]]
    momenta = [r["impact_momentum"] for r in first]
    return ([f"- {fall_probability.slide_summary(rows, n)}" for n in names]
            + [f"- the sweep: {len(first)} impacts per strategy and checkpoint, "
               f"{min(momenta):.1f}–{max(momenta):.1f} N·s of impact momentum"])


def _zmp_unit(ledger: Path, seeds: str = "1,2") -> list[str]:
    """Eq. (24)'s unit, read on the biped's runs of the ledger (the figures' in metres, the
    verdict map's ``zmp_unit=cm``): per algorithm and unit, the first episode's score, the
    mean episode length over the run and over its last 20 episodes, and how many of those
    last 20 stand the full episode."""
    wanted = [int(x) for x in seeds.split(",")]
    where = {"m": ledger / "runs" / "biped",
             "cm": ledger / "verdict-map" / "zmp_unit=cm" / "runs" / "biped"}
    rows = []
    for algo in ("ddpg", "mbmpc"):
        for unit, base in where.items():
            found = [base / algo / f"seed{k}" / "episodes.csv" for k in wanted]
            if not all(f.exists() for f in found):
                rows.append([runs.ALGO_LABELS.get(algo, algo), unit, "not in the ledger yet", "", "", ""])
                continue
            eps = [pd.read_csv(f) for f in found]
            full = max(int(e["steps"].max()) for e in eps)
            rows.append([runs.ALGO_LABELS.get(algo, algo), unit,
                         ", ".join(f"{e['score'].iloc[0]:,.0f}" for e in eps),
                         ", ".join(f"{e['steps'].mean():.0f}" for e in eps),
                         ", ".join(f"{e['steps'].tail(20).mean():.0f}" for e in eps),
                         ", ".join(f"{int((e['steps'].tail(20) >= full).sum())}" for e in eps)])
    return markdown_table(["algorithm", "ZMP unit", f"first-episode score (seeds {seeds})",
                           "mean episode length (steps)", "last 20 episodes: mean length",
                           "last 20 standing the full episode"], rows)


def _training_rates(ledger: Path, group: str) -> list[str]:
    """Per algorithm of the figure group, as the ledger's runs recorded it (run.json): the
    training steps per second over the wire (median over its runs) and its longest run; and
    the group's runs in all, one at a time and on two workers."""
    rows, total, n, machines = [], 0.0, 0, set()
    specs = runs.specs(group, "paper")
    for algo in dict.fromkeys(s.algo for s in specs):
        rates, walls = [], []
        for s in (s for s in specs if s.algo == algo):
            path = runs.run_dir(ledger, s.task, s.algo, s.seed) / MANIFEST
            if not path.exists():
                continue
            meta = json.loads(path.read_text())
            machines.add(provenance.machine_label(
                meta.get("machine"), "a machine their run.json does not name (ledger/README.md, Pieces)"))
            wall, steps = float(meta.get("total_wall_time_s") or 0), int(meta.get("total_steps") or 0)
            if wall > 0:
                rates.append(steps / wall)
                walls.append(wall)
        if walls:
            rows.append([runs.ALGO_LABELS.get(algo, algo), len(walls), f"{np.median(rates):,.0f}",
                         f"{max(walls):.0f}"])
            total, n = total + sum(walls), n + len(walls)
    if not rows:
        return [f"(no runs of {group} in the ledger yet)"]
    return markdown_table(["algorithm", "runs", "training steps/s over the wire (median)",
                           "longest run (s)"], rows) + [
        "", f"The {n} runs' training took {total / 60:.1f} min one at a time, "
            f"{total / 120:.1f} min on two workers (start-ups and baselines not counted), on "
            f"{', '.join(sorted(machines))}."]


def _no_data(_ledger: Path, repo: Path = REPO) -> list[str]:
    """Every block of the README and docs/ marked *No data*, per document: what the ledger does
    not hold yet (a measurement to make again, or a number to drop), so it reaches whoever plans
    the next piece."""
    rows = []
    for path in documents(repo):
        blocks = [m["body"] for m in numerals.NO_DATA.finditer(path.read_text())]
        for body in blocks:
            said = " ".join(body.split())
            said = re.sub(r"^\*No data in the ledger:?\*:?\s*", "", said)
            rows.append([f"`{path.relative_to(repo)}`", said[:110].rstrip() + ("…" if len(said) > 110 else "")])
    if not rows:
        return ["Nothing: every measured number of the docs is generated from the ledger."]
    per_doc = pd.Series([r[0] for r in rows]).value_counts(sort=False)
    return ([f"{len(rows)} blocks of the docs are marked *No data* ("
             + ", ".join(f"{doc} {n}" for doc, n in per_doc.items()) + "); each begins:", ""]
            + markdown_table(["document", "the block begins"], rows))


def _recheck(ledger: Path) -> list[str]:
    """Every recheck the ledger holds (``make recheck``, published), one row per run and
    machine."""
    rows = []
    for path in [ledger / "recheck.csv", *sorted(ledger.glob("also/*/recheck.csv"))]:
        if path.exists():
            rows += [[r["run"], r["episodes"], r["verdict"], r["first_difference"] or "–",
                      r["ledger_cpu"], r["here_cpu"],
                      r.get("here_kernels") or "not recorded (before the pin)", r["here_commit"][:7]]
                     for r in pd.read_csv(path, dtype=str, keep_default_na=False).to_dict("records")]
    return markdown_table(["ledger run", "episodes retrained", "verdict", "first difference",
                           "made on", "retrained on", "numpy's kernels", "retrained at commit"],
                          rows)


def _crosscheck(ledger: Path, tasks: str) -> list[str]:
    """The Stable-Baselines3 grid on ``tasks`` as far as the ledger holds it: how much is in,
    each agent's final scores beside ours, the verdicts (``crosscheck.sections``)."""
    job_list = crosscheck.jobs("paper", tasks=tasks.split(","))
    return demote_headings(crosscheck.sections(ledger, "paper", job_list))


def _extension(ledger: Path, group: str) -> list[str]:
    """An extension figure's report table (SAC beside the paper's algorithms) from the ledger's
    runs of the group, with how many of its runs the ledger holds."""
    specs = runs.specs(group, "paper")
    try:
        df = runs.load_episodes(ledger, specs)
    except FileNotFoundError:
        return [f"(no runs of {group} in the ledger yet)"]
    with reference.read_only_cache(ledger) as cache:
        baselines, _ = reference.baseline_episodes(cache, specs, progress=lambda _m: None)
    held = df[["task", "algorithm", "seed"]].drop_duplicates()
    lines = [f"The ledger holds {len(held)} of the group's {len(specs)} runs.", ""]
    return lines + demote_headings(extensions.task_lines(extensions.run_rows(df), baselines))


GENERATORS: dict[str, Callable[..., list[str]]] = {"verdicts": _verdicts,
                                                   "verdict-changes": _verdict_changes,
                                                   "physics-flips": _physics_flips,
                                                   "bench": _bench,
                                                   "physics-wall-times": _physics_wall_times,
                                                   "figure-runs": _figure_runs,
                                                   "reference-scores": _reference_scores,
                                                   "crosscheck": _crosscheck,
                                                   "ledger-runs": _ledger_runs,
                                                   "table1": _table1,
                                                   "recheck": _recheck,
                                                   "no-data": _no_data,
                                                   "fall-summary": _fall_summary,
                                                   "fall-probability": _fall_probability,
                                                   "fall-thresholds": _fall_thresholds,
                                                   "fall-slides": _fall_slides,
                                                   "zmp-unit": _zmp_unit,
                                                   "training-rates": _training_rates,
                                                   "profile-gap": profile_gap.lines,
                                                   "engine-gap": engine_gap.docs_lines,
                                                   "transfer": transfer.docs_lines,
                                                   "crosscheck-saturation": crosscheck.saturation_lines,
                                                   "ablation": ablation.docs_lines,
                                                   "pendulum-check": pendulum_check.docs_lines,
                                                   "demo": demo.docs_lines,
                                                   "video": video.docs_lines,
                                                   "verdict-map": verdict_map.docs_lines,
                                                   "scene-facts": scene_facts.docs_lines,
                                                   "extension": _extension}


# Pictures the docs show that the ledger draws: docs/img/<name>, drawn by `python -m reproduction
# <command> --from ledger` (which writes <name> and the tables it is drawn from: the figure's own,
# and the grey Stable-Baselines3 curves it overlays, when it draws any); PICTURES_FILE records each
# picture's hash and its tables' hashes, so the check can follow a picture to its data (PNG bytes
# vary with the font libraries, a table's do not).
PICTURES = {"figure-9.png": ("figure-9", ("figure-9.csv", "figure-9-overlay.csv")),
            "figure-13.png": ("figure-13", ("figure-13.csv", "figure-13-overlay.csv")),
            "figure-9-extended.png": ("figure-9-extended", ("figure-9-extended.csv",)),
            "figure-13-extended.png": ("figure-13-extended", ("figure-13-extended.csv",)),
            "fall-probability.png": ("fall-probability", ("fall-probability.csv",)),
            "pendulum-check.png": ("pendulum-check", ("pendulum-check.csv",)),
            "transfer.png": ("transfer", ("transfer.csv",))}
DRAWING_STUDIES = {"fall-probability": fall_probability.main, "pendulum-check": pendulum_check.main,
                   "transfer": transfer.main}   # the studies among PICTURES' commands
IMG = "docs/img"
PICTURES_FILE = "docs/img/pictures.json"


def draw_pictures(ledger: Path, scratch: Path) -> dict[str, dict]:
    """Draw every picture of ``PICTURES`` from the ledger into ``scratch``; returns, per
    picture, its hash and the hash of each table it was drawn from (that the drawing wrote)."""
    drawn = {}
    for name, (command, tables) in PICTURES.items():
        said = io.StringIO()       # in this process: one import of the libraries for every picture
        argv = ["--from", "ledger", "--ledger", str(ledger), "--out", str(scratch)]
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            code = (figure_targets.main([command, *argv]) if command in TARGETS
                    else DRAWING_STUDIES[command](argv))
        if code != 0:
            raise protocol.BadArguments(f"{command} --from ledger failed: "
                                        f"{said.getvalue().strip()[-300:]}")
        drawn[name] = {"sha256": ledger_core.file_sha256(scratch / name),
                       "drawn_by": f"python -m reproduction {command} --from ledger",
                       "tables": {t: ledger_core.file_sha256(scratch / t) for t in tables
                                  if (scratch / t).exists()}}
    return drawn


def picture_problems(drawn: dict[str, dict], repo: Path = REPO) -> list[str]:
    """Where a committed picture is not the one drawn from the ledger's data: a table it was
    drawn from differs from the one the ledger gives now (or one came or went), or the picture
    is not the one recorded."""
    path = repo / PICTURES_FILE
    recorded = json.loads(path.read_text()) if path.exists() else {}
    problems = []
    for name, now in drawn.items():
        was = recorded.get(name)
        png = repo / IMG / name
        if was is None or not png.exists():
            problems.append(f"{IMG}/{name}: not drawn by make docs")
            continue
        tables = was.get("tables", {})
        changed = sorted(t for t in set(tables) | set(now["tables"])
                         if tables.get(t) != now["tables"].get(t))
        if changed:
            problems.append(f"{IMG}/{name}: drawn from a {', '.join(changed)} the ledger no longer "
                            "gives")
        elif ledger_core.file_sha256(png) != was["sha256"]:
            problems.append(f"{IMG}/{name}: not the picture make docs drew (its hash differs)")
    return problems


def generate(spec: str, ledger: Path) -> str:
    """The body of the block ``spec`` (``NAME key=value ...``), ending in a newline."""
    name, *words = spec.split()
    if name not in GENERATORS:
        raise protocol.BadArguments(f"unknown generated block {name!r}; known: "
                                    f"{', '.join(GENERATORS)}")
    kwargs = dict(w.split("=", 1) for w in words)
    return "\n".join(GENERATORS[name](ledger, **kwargs)) + "\n"


def documents(repo: Path = REPO) -> list[Path]:
    return sorted({p for pattern in DOCUMENTS for p in repo.glob(pattern)})


def regenerate(text: str, ledger: Path) -> tuple[str, list[str]]:
    """(the text with every block regenerated, the specs of the blocks it holds)."""
    specs: list[str] = []

    def fill(m: re.Match) -> str:
        specs.append(m["spec"])
        return m.group(1) + generate(m["spec"], ledger) + m.group(4)
    return BLOCK.sub(fill, text), specs


def main(argv: list[str] | None = None) -> int:
    # Not a study of runs: no --scale, --out or --jobs, only the ledger it reads.
    p = argparse.ArgumentParser(prog="python -m reproduction docs",
                                description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--ledger", type=Path, default=LEDGER, metavar="DIR")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 naming each block that differs from the ledger's")
    return protocol.run("docs", p, _main, argv)


def _first_difference(a: str, b: str) -> str:
    for x, y in zip(a.splitlines(), b.splitlines()):
        if x != y:
            return f"committed: {x.strip()[:160]}\n    ledger:    {y.strip()[:160]}"
    return "the blocks differ in length"


def _main(args: argparse.Namespace) -> int:
    stale = 0
    _JUDGED.clear()      # the ledger may have grown since an earlier run in this process
    for path in documents():
        text = path.read_text()
        new, specs = regenerate(text, args.ledger)
        if not specs:
            continue
        if new == text:
            print(f"docs: {path.relative_to(REPO)}: {len(specs)} block(s) as the ledger gives")
            continue
        if args.check:
            for old_m, new_m in zip(BLOCK.finditer(text), BLOCK.finditer(new)):
                if old_m["body"] != new_m["body"]:
                    stale += 1
                    print(f"docs: {path.relative_to(REPO)}: block '{old_m['spec']}' differs from "
                          f"the ledger's:\n    {_first_difference(old_m['body'], new_m['body'])}",
                          file=sys.stderr)
            continue
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(new)
        shutil.move(tmp, path)
        print(f"docs: {path.relative_to(REPO)}: {len(specs)} block(s) regenerated")
    with tempfile.TemporaryDirectory(prefix="drl-docs-pictures-") as scratch:
        drawn = draw_pictures(args.ledger, Path(scratch))
        if args.check:
            for problem in picture_problems(drawn):
                stale += 1
                print(f"docs: {problem}", file=sys.stderr)
        else:
            for name in drawn:
                shutil.copy2(Path(scratch) / name, REPO / IMG / name)
            (REPO / PICTURES_FILE).write_text(json.dumps(drawn, indent=1, sort_keys=True) + "\n")
            print(f"docs: {IMG}: {len(drawn)} picture(s) drawn from the ledger")
    problems, notes = numerals.check(REPO, documents())
    for note in notes:
        print(f"docs: {note}")
    for problem in problems:
        stale += 1
        print(f"docs: {problem}", file=sys.stderr)
    if stale:
        print(f"docs: {stale} problem(s): `make docs` regenerates blocks and pictures; a typed "
              "number goes into a generated or no-data block (reproduction/studies/numerals.py)",
              file=sys.stderr)
        return 1
    return 0
