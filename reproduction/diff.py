"""Compare reproduced runs with what the paper says: `results/figure-N-diff.md`.

Each claim in `paper_figures/figure-N.yaml` carries a rule (`kind` plus parameters) fixed
before any run was looked at. The rule alone decides the verdict:
  reproduced / not reproduced   the rule could be evaluated on our runs;
  not testable                  the paper gives nothing measurable, or our runs are too short
                                for the rule (e.g. smoke scale has 3 episodes);
  not comparable                the paper's number is in units or on hardware we do not share;
                                our number is still reported.
Nothing here knows which verdict is expected; a claim that fails is reported as failing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from .runs import ALGO_LABELS, REPO

PAPER_FIGURES = REPO / "paper_figures"
VERDICTS = ("reproduced", "not reproduced", "not testable", "not comparable")


@dataclass
class Outcome:
    verdict: str
    numbers: str  # what we measured, with the spread across runs
    why: str  # how the rule turned the numbers into the verdict


# ---------------------------------------------------------------- per-run metrics
def per_run(df: pd.DataFrame, metric: str, last_fraction: float = 0.1) -> pd.DataFrame:
    """One value per run (task, algorithm, seed). Metrics:
    final_score: mean score over the last `last_fraction` of episodes (at least one): how
        well the trained policy does; mean_score: over all episodes, i.e. the area under the
        learning curve, which rewards learning quickly; total_time_s / total_time_h /
        time_per_episode_s: training wall time."""
    rows = []
    for (task, algo, seed), run in df.groupby(["task", "algorithm", "seed"]):
        run = run.sort_values("episode")
        if metric == "final_score":
            k = max(1, math.ceil(last_fraction * len(run)))
            value = run["score"].iloc[-k:].mean()
        elif metric == "mean_score":
            value = run["score"].mean()
        elif metric == "first_score":
            value = run["score"].iloc[0]
        elif metric in ("total_time_s", "total_time_h"):
            value = run["total_wall_time_s"].iloc[0] / (3600.0 if metric.endswith("_h") else 1.0)
        elif metric == "time_per_episode_s":
            value = run["total_wall_time_s"].iloc[0] / len(run)
        else:
            raise ValueError(f"unknown metric {metric!r}")
        rows.append({"task": task, "algorithm": algo, "seed": seed, "value": float(value)})
    return pd.DataFrame(rows)


def spread(values) -> str:
    v = np.asarray(list(values), dtype=float)
    if len(v) == 0:
        return "no runs"
    return f"{v.mean():.4g} [{v.min():.4g} – {v.max():.4g}] (n={len(v)})"


def _algo_table(values: pd.DataFrame, task: str) -> pd.Series:
    """Mean over runs per algorithm on one task, best first."""
    return values[values.task == task].groupby("algorithm")["value"].mean().sort_values(
        ascending=False)


def _lines(values: pd.DataFrame, task: str, unit: str = "") -> str:
    order = _algo_table(values, task).index
    return "; ".join(f"{ALGO_LABELS.get(a, a)} {spread(values[(values.task == task) & (values.algorithm == a)]['value'])}{unit}"
                     for a in order)


# ---------------------------------------------------------------- rules
def rule_in_top(df, tasks, algorithms, k, metric, pooled=False, **kw) -> Outcome:
    """Every listed algorithm ranks within the top k (by mean over runs) on every listed task;
    with `pooled`, on the mean over all runs of all the tasks together."""
    values = per_run(df, metric, **kw)
    if pooled:
        values = values[values.task.isin(tasks)].assign(task="+".join(tasks))
        tasks = ["+".join(tasks)]
    ok, why, numbers = True, [], []
    for task in tasks:
        ranking = list(_algo_table(values, task).index)
        for algo in algorithms:
            if algo not in ranking:
                return Outcome("not testable", "", f"no complete runs of {algo} on {task}")
            rank = ranking.index(algo) + 1
            ok &= rank <= k
            why.append(f"{ALGO_LABELS[algo]} ranks {rank} of {len(ranking)} on {task}")
        numbers.append(f"{task} ({metric}, best first): {_lines(values, task)}")
    return Outcome("reproduced" if ok else "not reproduced", "\n".join(numbers),
                   f"needs rank ≤ {k}: " + "; ".join(why))


def rule_in_bottom(df, task, algorithm, k, metric, **kw) -> Outcome:
    """The algorithm ranks among the k worst on the task."""
    values = per_run(df, metric, **kw)
    ranking = list(_algo_table(values, task).index)
    if algorithm not in ranking:
        return Outcome("not testable", "", f"no complete runs of {algorithm} on {task}")
    rank = ranking.index(algorithm) + 1
    ok = rank > len(ranking) - k
    return Outcome("reproduced" if ok else "not reproduced",
                   f"{task} ({metric}, best first): {_lines(values, task)}",
                   f"needs rank > {len(ranking) - k} of {len(ranking)}; "
                   f"{ALGO_LABELS[algorithm]} ranks {rank}")


def rule_ratio_between(df, numerator, denominator, low, high, metric, **kw) -> Outcome:
    """mean(metric of numerator runs) / mean(metric of denominator runs) lies in [low, high]."""
    values = per_run(df, metric, **kw)

    def pick(sel):
        v = values[(values.task == sel["task"]) & (values.algorithm == sel["algorithm"])]["value"]
        return v, f"{ALGO_LABELS[sel['algorithm']]} on {sel['task']}"
    num, num_name = pick(numerator)
    den, den_name = pick(denominator)
    if len(num) == 0 or len(den) == 0:
        return Outcome("not testable", "", "runs missing")
    if den.mean() == 0:
        return Outcome("not testable", "", f"{den_name} has mean {metric} 0: ratio undefined")
    ratio = num.mean() / den.mean()
    return Outcome("reproduced" if low <= ratio <= high else "not reproduced",
                   f"{metric}: {num_name} {spread(num)}; {den_name} {spread(den)}; "
                   f"ratio of means {ratio:.3g}",
                   f"needs ratio in [{low}, {high}]; got {ratio:.3g}")


def rule_task_pairs(df, better, worse, min_count, metric, **kw) -> Outcome:
    """At least min_count algorithms score higher on task `better` than on task `worse`."""
    values = per_run(df, metric, **kw)
    b, w = _algo_table(values, better), _algo_table(values, worse)
    common = [a for a in ALGO_LABELS if a in b.index and a in w.index]
    wins = [a for a in common if b[a] > w[a]]
    numbers = "; ".join(f"{ALGO_LABELS[a]} {b[a]:.4g} vs {w[a]:.4g}" for a in common)
    return Outcome("reproduced" if len(wins) >= min_count else "not reproduced",
                   f"{metric}, {better} vs {worse} (mean of runs): {numbers}",
                   f"needs ≥ {min_count} of {len(common)} higher on {better}; got {len(wins)}")


def rule_exceeds_all(df, tasks, algorithm, others, metric, **kw) -> Outcome:
    """On every listed task the algorithm's mean exceeds each of the others' means."""
    values = per_run(df, metric, **kw)
    ok, why, numbers = True, [], []
    for task in tasks:
        t = _algo_table(values, task)
        if algorithm not in t.index:
            return Outcome("not testable", "", f"no runs of {algorithm} on {task}")
        beaten = [o for o in others if o in t.index and t[algorithm] > t[o]]
        ok &= len(beaten) == len(others)
        why.append(f"{task}: above {len(beaten)} of {len(others)}")
        numbers.append(f"{task} ({metric}): {_lines(values, task)}")
    return Outcome("reproduced" if ok else "not reproduced", "\n".join(numbers),
                   f"needs {ALGO_LABELS[algorithm]} above every one of "
                   f"{', '.join(ALGO_LABELS[o] for o in others)}: " + "; ".join(why))


def rule_upright_after(df, algorithm, after_episode, min_fraction=0.0, max_fraction=1.0,
                       **_) -> Outcome:
    """Fraction of episodes after `after_episode` (all runs pooled) that lasted the full
    episode, i.e. ended upright rather than in a fall, lies in [min_fraction, max_fraction]."""
    runs = df[df.algorithm == algorithm]
    late = runs[runs.episode > after_episode]
    if len(late) == 0:
        return Outcome("not testable", f"runs have {int(runs.episode.max()) if len(runs) else 0} "
                       f"episodes", f"needs episodes after {after_episode}")
    upright = late["steps"] >= late["max_episode_steps"]
    per_seed = late.assign(up=upright).groupby("seed")["up"].mean()
    frac = float(upright.mean())
    return Outcome("reproduced" if min_fraction <= frac <= max_fraction else "not reproduced",
                   f"{ALGO_LABELS[algorithm]}: upright in {frac:.0%} of {len(late)} episodes "
                   f"after episode {after_episode}; per run {spread(per_seed)}",
                   f"needs {min_fraction:.0%} – {max_fraction:.0%}; got {frac:.0%}")


def _mean_running(df, algorithm) -> pd.Series:
    return df[df.algorithm == algorithm].groupby("episode")["running_score"].mean()


def rule_flat_after(df, algorithm, after_episode, tolerance, min_tail, **_) -> Outcome:
    """After `after_episode`, the mean running score moves by at most `tolerance` times the
    whole curve's range (flat = no more learning)."""
    curve = _mean_running(df, algorithm)
    tail = curve[curve.index >= after_episode]
    if len(tail) < min_tail:
        return Outcome("not testable", f"runs have {len(curve)} episodes",
                       f"needs ≥ {min_tail} episodes from episode {after_episode}")
    full = float(curve.max() - curve.min())
    moved = float(tail.max() - tail.min())
    ok = full == 0 or moved <= tolerance * full
    return Outcome("reproduced" if ok else "not reproduced",
                   f"{ALGO_LABELS[algorithm]} mean running score: range {full:.4g} over the run, "
                   f"{moved:.4g} from episode {after_episode} on",
                   f"needs ≤ {tolerance:.0%} of the range; got "
                   f"{(moved / full if full else 0):.0%}")


def rule_bands_apart(df, lower, upper, first_episode, last_episode, **_) -> Outcome:
    """Over the episode window, every run of `lower` stays below every run of `upper`
    (the min-max bands of the running score do not touch): 'far below', not just below."""
    window = df[(df.episode >= first_episode) & (df.episode <= last_episode)]
    lo = window[window.algorithm == lower].groupby("episode")["running_score"].max()
    hi = window[window.algorithm == upper].groupby("episode")["running_score"].min()
    common = lo.index.intersection(hi.index)
    if len(common) == 0:
        return Outcome("not testable", f"runs end at episode {int(df.episode.max())}",
                       f"needs episodes {first_episode}–{last_episode} of both")
    gap = hi[common] - lo[common]
    ok = bool((gap > 0).all())
    return Outcome(
        "reproduced" if ok else "not reproduced",
        f"episodes {int(common.min())}–{int(common.max())}: {ALGO_LABELS[upper]} band bottom "
        f"{spread(hi[common])}, {ALGO_LABELS[lower]} band top {spread(lo[common])}",
        f"needs the bands apart in every episode; apart in {int((gap > 0).sum())} of {len(gap)}")


def rule_first_episode_low(df, algorithm, **_) -> Outcome:
    """At least one run's first-episode score is negative and the lowest of that run."""
    hits, firsts = [], []
    for seed, run in df[df.algorithm == algorithm].groupby("seed"):
        first = float(run.sort_values("episode")["score"].iloc[0])
        firsts.append(first)
        if first < 0 and first <= run["score"].min():
            hits.append(seed)
    if not firsts:
        return Outcome("not testable", "", f"no runs of {algorithm}")
    return Outcome("reproduced" if hits else "not reproduced",
                   f"{ALGO_LABELS[algorithm]} first-episode scores: {spread(firsts)}; "
                   f"overall minimum {df[df.algorithm == algorithm]['score'].min():.4g}",
                   f"needs ≥ 1 such run; found {len(hits)} (seeds {hits})")


def rule_runs_per_group(df, tasks, algorithms, n, **_) -> Outcome:
    """Every (task, algorithm) has exactly n complete runs: the paper's protocol."""
    counts = {(t, a): df[(df.task == t) & (df.algorithm == a)]["seed"].nunique()
              for t in tasks for a in algorithms}
    bad = {k: v for k, v in counts.items() if v != n}
    return Outcome("reproduced" if not bad else "not reproduced",
                   f"complete runs per algorithm and task: {spread(counts.values())}",
                   f"needs {n} each; " + (f"off in {bad}" if bad else "all have it"))


def rule_not_comparable(df, reason, report=None, **_) -> Outcome:
    """The paper's number cannot be compared with ours (units, hardware); report ours anyway."""
    numbers = ""
    if report:
        values = per_run(df, report["metric"])
        v = values[values.algorithm == report["algorithm"]]["value"]
        numbers = f"ours: {ALGO_LABELS[report['algorithm']]} {report['metric']} {spread(v)}"
        if "paper_value" in report and len(v):
            numbers += f"; paper {report['paper_value']}; ours/paper {v.mean() / report['paper_value']:.3g}"
    return Outcome("not comparable", numbers, reason)


def rule_not_testable(df, reason, **_) -> Outcome:
    return Outcome("not testable", "", reason)


RULES = {name[len("rule_"):]: fn for name, fn in globals().items() if name.startswith("rule_")}


# ---------------------------------------------------------------- report
def evaluate(claim: dict, df: pd.DataFrame) -> Outcome:
    rule = dict(claim["rule"])
    kind = rule.pop("kind")
    if kind not in RULES:
        raise ValueError(f"claim {claim['id']}: unknown rule kind {kind!r}")
    return RULES[kind](df, **rule)


def load_claims(figure: str, directory: Path = PAPER_FIGURES) -> dict:
    return yaml.safe_load((Path(directory) / f"figure-{figure}.yaml").read_text())


def write_diff(figure: str, df: pd.DataFrame, out_dir: Path, header: list[str] | None = None,
               directory: Path = PAPER_FIGURES) -> Path:
    """Evaluate every claim of `paper_figures/figure-<figure>.yaml` on `df` and write the report."""
    spec = load_claims(figure, directory)
    results = [(c, evaluate(c, df)) for c in spec["claims"]]
    md = [f"# Figure {figure}: paper vs reproduction", "", spec.get("description", "").strip(), ""]
    md += [f"- {h}" for h in (header or [])]
    counts = pd.Series([o.verdict for _, o in results]).value_counts()
    md += ["", "| claim | verdict |", "|---|---|"]
    md += [f"| {c['id']}: {c['summary']} | **{o.verdict}** |" for c, o in results]
    md += ["", "Totals: " + ", ".join(f"{counts.get(v, 0)} {v}" for v in VERDICTS), ""]
    for c, o in results:
        src = c["source"]
        md += [f"## {c['id']}: {o.verdict}", "",
               f"> {c['statement'].strip()}", "",
               f"Source: Section {src['section']}, \"{src['sentence'].strip()}\"", "",
               f"Rule: {c['rule_text'].strip()}", ""]
        if o.numbers:
            md += ["Reproduced numbers (mean [min – max] over runs):", ""]
            md += [f"- {line}" for line in o.numbers.splitlines()] + [""]
        md += [f"Verdict: **{o.verdict}**: {o.why}", ""]
        if c.get("note"):
            md += [f"Note: {c['note'].strip()}", ""]
    out = Path(out_dir) / f"figure-{figure}-diff.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(md))
    return out
