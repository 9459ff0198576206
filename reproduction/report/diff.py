"""Compare reproduced runs with what the paper says: `results/figure-N-diff.md`.

Each claim in `paper_figures/figure-N.yaml` carries a rule (`kind` plus parameters) fixed from the
paper's text. A rule turns the runs into a **margin**: a number that is positive when the claim
holds (a rank's distance to the rank it needs, a ratio's distance to its bounds, ...). Uncertainty
is the 95 % percentile-bootstrap interval of the margin over runs: the runs of every (task,
algorithm) are resampled with replacement, independently (so pooled tasks are stratified by
task), and where several runs are aggregated the aggregate is their interquartile mean (IQM,
`reproduction.report.stats`; Agarwal et al. 2021). Verdicts:
  reproduced / not reproduced   the whole interval is on the passing / failing side;
  inconclusive                  the interval straddles the threshold; the report says how many
                                runs per algorithm and task would decide it, if the spread
                                stays as measured (n·(1.96·sd/margin)²);
  vacuous                       the rule passes, but it also passes when the claimed
                                algorithms' episodes are replaced by the do-nothing policy's on
                                the same starts (zero force, waist locked): it says nothing about
                                learning;
  not testable                  the paper gives nothing measurable, or our runs are too short;
  not comparable                the paper's number is in units, on hardware or under a reading
                                of the paper we do not share; our number is still reported.
The interval-against-zero rule itself is ``report.verdicts.margin_verdict``. Every score rule is also evaluated on the do-nothing and the classical baselines
(`reproduction.core.reference`), and both are reported beside our verdict. Nothing here knows which
verdict is expected; a claim that fails is reported as failing.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from client.hparams import read_yaml

from ..core.runs import ALGO_LABELS, REPO
from .stats import FINAL_FRACTION, N_BOOTSTRAP, final_score, iqm_rows
from .tables import markdown_table
from .verdicts import Outcome, margin_verdict

PAPER_FIGURES = REPO / "paper_figures"
VERDICTS = ("reproduced", "not reproduced", "inconclusive", "vacuous", "not testable",
            "not comparable")
SCORE_METRICS = ("final_score", "mean_score", "first_score")
# The readings of what the paper leaves open that our runs were made under (docs/decisions.md,
# Rewards and units). A claim with `only_under` a reading we do not use is not comparable.
READINGS_IN_FORCE = {"zmp_unit": "m"}


# ---------------------------------------------------------------- per-run metrics
def per_run(df: pd.DataFrame, metric: str, last_fraction: float = FINAL_FRACTION,
            first_episodes: int | None = None) -> pd.DataFrame:
    """One value per run (task, algorithm, seed). `first_episodes`: only a run's first N
    episodes count (equal budgets for algorithms that ran different numbers). Metrics:
    final_score: mean score over the last `last_fraction` of episodes (at least one,
        ``stats.final_score``; the claim files state the fraction): how
        well the trained policy does; mean_score: over all episodes, i.e. the area under the
        learning curve, which rewards learning quickly; first_score; total_time_s /
        total_time_h / time_per_episode_s: training wall time (of the first N episodes if
        `first_episodes`, else of the whole run)."""
    if first_episodes is not None:
        df = df[df.episode <= first_episodes]
    rows = []
    for (task, algo, seed), run in df.groupby(["task", "algorithm", "seed"]):
        run = run.sort_values("episode")
        if metric == "final_score":
            value = final_score(run["score"].to_numpy(), last_fraction)
        elif metric == "mean_score":
            value = run["score"].mean()
        elif metric == "first_score":
            value = run["score"].iloc[0]
        elif metric in ("total_time_s", "total_time_h", "time_per_episode_s"):
            total = (run["wall_time_s"].iloc[-1] if first_episodes is not None
                     else run["total_wall_time_s"].iloc[0])
            value = (total / len(run) if metric == "time_per_episode_s"
                     else total / (3600.0 if metric.endswith("_h") else 1.0))
        else:
            raise ValueError(f"unknown metric {metric!r}")
        rows.append({"task": task, "algorithm": algo, "seed": seed, "value": float(value)})
    return pd.DataFrame(rows, columns=["task", "algorithm", "seed", "value"])


class Sampler:
    """IQMs of per-run values per (task, algorithm), on the runs as they are (``n=None``) or on
    ``n`` bootstrap resamples of them; every method returns an array with one entry per resample."""

    def __init__(self, values: pd.DataFrame, n: int | None = None, seed: int = 0) -> None:
        self.groups = {k: g["value"].to_numpy(float)
                       for k, g in values.groupby(["task", "algorithm"])}
        rng = np.random.default_rng(seed)
        self.index = {k: (np.arange(len(v))[None] if n is None
                          else rng.integers(0, len(v), (n, len(v))))
                      for k, v in sorted(self.groups.items())}

    def has(self, task: str, algo: str) -> bool:
        return (task, algo) in self.groups

    def algorithms(self, task: str) -> list[str]:
        return [a for a in ALGO_LABELS if self.has(task, a)]

    def stat(self, algo: str, tasks: list[str]) -> np.ndarray:
        """IQM of the algorithm's runs over ``tasks`` (resampled within each task)."""
        mats = [self.groups[(t, algo)][self.index[(t, algo)]] for t in tasks]
        return iqm_rows(np.concatenate(mats, axis=1))

    def runs(self) -> int:
        return min((len(v) for v in self.groups.values()), default=0)


def _summary(values: pd.DataFrame, unit: str = "") -> str:
    """'DDPG 123 [98, 140] (n=3); PPO ...' per task, best first: IQM and its 95 % interval."""
    point, boot = Sampler(values), Sampler(values, N_BOOTSTRAP, seed=1)
    lines = []
    for task in dict.fromkeys(values.task):
        cells = []
        for a in point.algorithms(task):
            p = float(point.stat(a, [task])[0])
            lo, hi = np.percentile(boot.stat(a, [task]), [2.5, 97.5])
            cells.append((p, f"{ALGO_LABELS.get(a, a)} {p:.4g} [{lo:.4g}, {hi:.4g}]"
                             f"{unit} (n={len(point.groups[(task, a)])})"))
        lines.append(f"{task}: " + "; ".join(c for _, c in sorted(cells, reverse=True)))
    return "\n".join(lines)


def _decide(margin_of: Callable[[Sampler], np.ndarray], values: pd.DataFrame, numbers: str,
            needs: str) -> Outcome:
    """Verdict from the margin on the runs and its bootstrap interval."""
    point = float(margin_of(Sampler(values))[0])
    boot = margin_of(Sampler(values, N_BOOTSTRAP, seed=2))
    boot = boot[np.isfinite(boot)]
    return margin_verdict(point, boot, Sampler(values).runs(), numbers, needs)


def _not_testable(why: str, numbers: str = "") -> Outcome:
    return Outcome("not testable", numbers, why)


# ---------------------------------------------------------------- rules
def _kth_highest(stack: np.ndarray, k: int) -> np.ndarray:
    """Per column, the k-th highest of the rows (k = 1: the highest); -inf if there are fewer."""
    if k > len(stack):
        return np.full(stack.shape[1], -np.inf)
    return np.sort(stack, axis=0)[-k]


def rule_in_top(df, tasks, algorithms, k, metric, pooled=False, last_fraction=FINAL_FRACTION,
                first_episodes=None, **_) -> Outcome:
    """Every listed algorithm ranks within the top k (by IQM over runs) on every listed task;
    with `pooled`, on all the tasks' runs together. Margin: the algorithm's IQM minus the k-th
    best of the others' (rank ≤ k exactly when it is positive)."""
    values = per_run(df, metric, last_fraction, first_episodes)
    sets = [list(tasks)] if pooled else [[t] for t in tasks]
    probe = Sampler(values)
    for ts in sets:
        for algo in algorithms:
            if not all(probe.has(t, algo) for t in ts):
                return _not_testable(f"no complete runs of {algo} on {'+'.join(ts)}")

    def margin(s: Sampler) -> np.ndarray:
        out = []
        for ts in sets:
            everyone = [a for a in ALGO_LABELS if all(s.has(t, a) for t in ts)]
            for algo in algorithms:
                others = np.stack([s.stat(o, ts) for o in everyone if o != algo])
                out.append(s.stat(algo, ts) - _kth_highest(others, k))
        return np.min(np.stack(out), axis=0)
    ranks = []
    for ts in sets:
        everyone = [a for a in ALGO_LABELS if all(probe.has(t, a) for t in ts)]
        order = sorted(everyone, key=lambda a: -float(probe.stat(a, ts)[0]))
        ranks += [f"{ALGO_LABELS[a]} ranks {order.index(a) + 1} of {len(order)} on "
                  f"{'+'.join(ts)}" for a in algorithms]
    shown = values.assign(task="+".join(tasks)) if pooled else values
    return _decide(margin, values, f"{metric}, IQM [95 % interval]:\n{_summary(shown)}",
                   f"needs rank ≤ {k} ({'; '.join(ranks)})")


def rule_in_bottom(df, task, algorithm, k, metric, last_fraction=FINAL_FRACTION, first_episodes=None,
                   **_) -> Outcome:
    """The algorithm ranks among the k worst on the task."""
    values = per_run(df, metric, last_fraction, first_episodes)
    probe = Sampler(values)
    if not probe.has(task, algorithm):
        return _not_testable(f"no complete runs of {algorithm} on {task}")
    n_algos = len(probe.algorithms(task))

    def margin(s: Sampler) -> np.ndarray:
        others = np.stack([s.stat(o, [task]) for o in s.algorithms(task) if o != algorithm])
        return _kth_highest(others, n_algos - k) - s.stat(algorithm, [task])
    return _decide(margin, values, f"{metric}, IQM [95 % interval]:\n{_summary(values)}",
                   f"needs {ALGO_LABELS[algorithm]} among the {k} worst of {n_algos}")


def rule_ratio_between(df, numerator, denominator, low, high, metric, last_fraction=FINAL_FRACTION,
                       first_episodes=None, **_) -> Outcome:
    """IQM(metric of numerator runs) / IQM(metric of denominator runs) lies in [low, high].
    Margin: the distance of the ratio to the nearer bound (positive inside)."""
    values = per_run(df, metric, last_fraction, first_episodes)
    probe = Sampler(values)
    num, den = (numerator["task"], numerator["algorithm"]), (denominator["task"], denominator["algorithm"])
    if not (probe.has(*num) and probe.has(*den)):
        return _not_testable("runs missing")
    if float(probe.stat(den[1], [den[0]])[0]) == 0:
        return _not_testable(f"{ALGO_LABELS[den[1]]} on {den[0]} has {metric} 0: ratio undefined")

    def ratio(s: Sampler) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return s.stat(num[1], [num[0]]) / s.stat(den[1], [den[0]])

    def margin(s: Sampler) -> np.ndarray:
        r = ratio(s)
        return np.minimum(r - low, high - r)
    r = float(ratio(probe)[0])
    boot_r = ratio(Sampler(values, N_BOOTSTRAP, seed=2))
    lo, hi = np.nanpercentile(boot_r, [2.5, 97.5])
    sub = values[((values.task == num[0]) & (values.algorithm == num[1]))
                 | ((values.task == den[0]) & (values.algorithm == den[1]))]
    numbers = (f"{metric}, IQM [95 % interval]:\n{_summary(sub)}\nratio "
               f"{ALGO_LABELS[num[1]]} on {num[0]} / {ALGO_LABELS[den[1]]} on {den[0]}: "
               f"{r:.3g} [{lo:.3g}, {hi:.3g}]")
    return _decide(margin, values, numbers, f"needs the ratio in [{low}, {high}]")


def rule_task_pairs(df, better, worse, min_count, metric, last_fraction=FINAL_FRACTION,
                    first_episodes=None, **_) -> Outcome:
    """At least min_count algorithms score higher on task `better` than on task `worse`.
    Margin: the min_count-th largest of the algorithms' differences (better − worse)."""
    values = per_run(df, metric, last_fraction, first_episodes)
    probe = Sampler(values)
    common = [a for a in ALGO_LABELS if probe.has(better, a) and probe.has(worse, a)]
    if len(common) < min_count:
        return _not_testable(f"only {len(common)} algorithms have runs on both tasks")

    def margin(s: Sampler) -> np.ndarray:
        diffs = np.stack([s.stat(a, [better]) - s.stat(a, [worse]) for a in common])
        return _kth_highest(diffs, min_count)
    wins = sum(float(probe.stat(a, [better])[0]) > float(probe.stat(a, [worse])[0]) for a in common)
    return _decide(margin, values, f"{metric}, IQM [95 % interval]:\n{_summary(values)}",
                   f"needs ≥ {min_count} of {len(common)} higher on {better} than on {worse} "
                   f"(got {wins})")


def rule_exceeds_all(df, tasks, algorithm, others, metric, last_fraction=FINAL_FRACTION,
                     first_episodes=None, **_) -> Outcome:
    """On every listed task the algorithm's IQM exceeds each of the others'."""
    values = per_run(df, metric, last_fraction, first_episodes)
    probe = Sampler(values)
    for t in tasks:
        for a in [algorithm, *others]:
            if not probe.has(t, a):
                return _not_testable(f"no runs of {a} on {t}")

    def margin(s: Sampler) -> np.ndarray:
        return np.min(np.stack([s.stat(algorithm, [t]) - s.stat(o, [t])
                                for t in tasks for o in others]), axis=0)
    return _decide(margin, values, f"{metric}, IQM [95 % interval]:\n{_summary(values)}",
                   f"needs {ALGO_LABELS[algorithm]} above every one of "
                   f"{', '.join(ALGO_LABELS[o] for o in others)} on {', '.join(tasks)}")


def rule_best_of_exceeds(df, tasks, group, algorithm, metric, last_fraction=FINAL_FRACTION,
                         first_episodes=None, **_) -> Outcome:
    """On at least one listed task, the best of `group` beats `algorithm` ("performs better
    in some tasks"). Margin: the largest, over tasks, of best-of-group minus the algorithm."""
    values = per_run(df, metric, last_fraction, first_episodes)
    probe = Sampler(values)
    present = {t: [g for g in group if probe.has(t, g)] for t in tasks}
    tasks = [t for t in tasks if present[t] and probe.has(t, algorithm)]
    if not tasks:
        return _not_testable(f"no task has runs of {algorithm} and of the group")

    def margin(s: Sampler) -> np.ndarray:
        return np.max(np.stack([np.max(np.stack([s.stat(g, [t]) for g in present[t]]), axis=0)
                                - s.stat(algorithm, [t]) for t in tasks]), axis=0)
    return _decide(margin, values, f"{metric}, IQM [95 % interval]:\n{_summary(values)}",
                   f"needs the best of {', '.join(ALGO_LABELS[g] for g in group)} above "
                   f"{ALGO_LABELS[algorithm]} on at least one of {', '.join(tasks)}")


def _seed_resamples(seeds: np.ndarray, n: int | None, seed: int = 2) -> np.ndarray:
    if n is None:
        return np.arange(len(seeds))[None]
    return np.random.default_rng(seed).integers(0, len(seeds), (n, len(seeds)))


def rule_upright_after(df, algorithm, after_episode, min_fraction=0.0, max_fraction=1.0,
                       **_) -> Outcome:
    """Fraction of episodes after `after_episode` (all runs pooled) that lasted the full
    episode, i.e. ended upright rather than in a fall, lies in [min_fraction, max_fraction].
    Bootstrap over runs."""
    runs = df[df.algorithm == algorithm]
    late = runs[runs.episode > after_episode]
    if len(late) == 0:
        return _not_testable(f"needs episodes after {after_episode}",
                             f"runs have {int(runs.episode.max()) if len(runs) else 0} episodes")
    per_seed = late.assign(up=late["steps"] >= late["max_episode_steps"]).groupby("seed")["up"]
    up, count = per_seed.sum().to_numpy(float), per_seed.count().to_numpy(float)

    def fraction(idx: np.ndarray) -> np.ndarray:
        return up[idx].sum(axis=1) / count[idx].sum(axis=1)

    def margin(idx: np.ndarray) -> np.ndarray:
        f = fraction(idx)
        return np.minimum(f - min_fraction, max_fraction - f)
    point_idx, boot_idx = _seed_resamples(up, None), _seed_resamples(up, N_BOOTSTRAP)
    frac = float(fraction(point_idx)[0])
    lo, hi = np.percentile(fraction(boot_idx), [2.5, 97.5])
    numbers = (f"{ALGO_LABELS[algorithm]}: upright in {frac:.0%} [{lo:.0%}, {hi:.0%}] of "
               f"{len(late)} episodes after episode {after_episode}; per run "
               + ", ".join(f"{u / c:.0%}" for u, c in zip(up, count)))
    return margin_verdict(float(margin(point_idx)[0]), margin(boot_idx), len(up), numbers,
                         f"needs {min_fraction:.0%} – {max_fraction:.0%}")


def _running_curves(df, algorithm) -> pd.DataFrame:
    """Running score per episode (rows) and run (columns) of one algorithm."""
    return df[df.algorithm == algorithm].pivot_table(index="episode", columns="seed",
                                                     values="running_score")


def rule_flat_after(df, algorithm, after_episode, tolerance, min_tail, **_) -> Outcome:
    """After `after_episode`, the mean running score moves by at most `tolerance` times the
    whole curve's range (flat = no more learning). Bootstrap over runs."""
    curves = _running_curves(df, algorithm).dropna()
    tail_mask = curves.index.to_numpy() >= after_episode
    if tail_mask.sum() < min_tail:
        return _not_testable(f"needs ≥ {min_tail} episodes from episode {after_episode}",
                             f"runs have {len(curves)} episodes")
    c = curves.to_numpy(float)                        # episodes × runs

    def moved_share(idx: np.ndarray) -> np.ndarray:
        mean = c[:, idx].mean(axis=2)                 # episodes × resamples
        full = mean.max(axis=0) - mean.min(axis=0)
        tail = mean[tail_mask]
        moved = tail.max(axis=0) - tail.min(axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(full > 0, moved / full, 0.0)
    point_idx = _seed_resamples(c[0], None)
    boot_idx = _seed_resamples(c[0], N_BOOTSTRAP)
    share = float(moved_share(point_idx)[0])
    lo, hi = np.percentile(moved_share(boot_idx), [2.5, 97.5])
    numbers = (f"{ALGO_LABELS[algorithm]} mean running score: from episode {after_episode} on "
               f"it moves by {share:.0%} [{lo:.0%}, {hi:.0%}] of its range over the run")
    return margin_verdict(tolerance - share, tolerance - moved_share(boot_idx), c.shape[1],
                         numbers, f"needs ≤ {tolerance:.0%} of the range")


def rule_bands_apart(df, lower, upper, first_episode, last_episode, **_) -> Outcome:
    """Over the episode window, every run of `lower` stays below every run of `upper`
    (the min-max bands of the running score do not touch): 'far below', not just below.
    A statement about every observed run: no interval (resampling runs could only widen the
    gap)."""
    window = df[(df.episode >= first_episode) & (df.episode <= last_episode)]
    lo = window[window.algorithm == lower].groupby("episode")["running_score"].max()
    hi = window[window.algorithm == upper].groupby("episode")["running_score"].min()
    common = lo.index.intersection(hi.index)
    if len(common) == 0:
        return _not_testable(f"needs episodes {first_episode}–{last_episode} of both",
                             f"runs end at episode {int(df.episode.max())}")
    gap = hi[common] - lo[common]
    ok = bool((gap > 0).all())
    return Outcome(
        "reproduced" if ok else "not reproduced",
        f"episodes {int(common.min())}–{int(common.max())}: {ALGO_LABELS[upper]} band bottom "
        f"{float(hi[common].min()):.4g} – {float(hi[common].max()):.4g}, {ALGO_LABELS[lower]} "
        f"band top {float(lo[common].min()):.4g} – {float(lo[common].max()):.4g}",
        f"needs the bands apart in every episode; apart in {int((gap > 0).sum())} of {len(gap)} "
        "(a statement about every observed run: no interval)", float(gap.min()))


def rule_first_episode_low(df, algorithm, **_) -> Outcome:
    """At least one run's first-episode score is negative and the lowest of that run."""
    hits, firsts = [], []
    for seed, run in df[df.algorithm == algorithm].groupby("seed"):
        first = float(run.sort_values("episode")["score"].iloc[0])
        firsts.append(first)
        if first < 0 and first <= run["score"].min():
            hits.append(seed)
    if not firsts:
        return _not_testable(f"no runs of {algorithm}")
    return Outcome("reproduced" if hits else "not reproduced",
                   f"{ALGO_LABELS[algorithm]} first-episode scores: "
                   + ", ".join(f"{f:.4g}" for f in firsts),
                   f"needs ≥ 1 such run; found {len(hits)} (seeds {hits})")


def rule_first_episode_about(df, algorithm, value, factor, **_) -> Outcome:
    """At least one run's first-episode score is "about" ``value``: within a factor of
    ``factor`` of it, on the same side of zero (the paper's "at a certain start of training")."""
    low, high = sorted((value * factor, value / factor))
    firsts = {seed: float(run.sort_values("episode")["score"].iloc[0])
              for seed, run in df[df.algorithm == algorithm].groupby("seed")}
    if not firsts:
        return _not_testable(f"no runs of {algorithm}")
    hits = [seed for seed, f in firsts.items() if low <= f <= high]
    return Outcome("reproduced" if hits else "not reproduced",
                   f"{ALGO_LABELS[algorithm]} first-episode scores: "
                   + ", ".join(f"{f:.4g}" for f in firsts.values()),
                   f"needs ≥ 1 run within [{low:.4g}, {high:.4g}]; found {len(hits)} (seeds {hits})")


def rule_runs_per_group(df, tasks, algorithms, n, **_) -> Outcome:
    """Every (task, algorithm) has exactly n complete runs: the paper's protocol."""
    counts = {(t, a): df[(df.task == t) & (df.algorithm == a)]["seed"].nunique()
              for t in tasks for a in algorithms}
    bad = {k: v for k, v in counts.items() if v != n}
    return Outcome("reproduced" if not bad else "not reproduced",
                   f"complete runs per algorithm and task: {sorted(set(counts.values()))}",
                   f"needs {n} each; " + (f"off in {bad}" if bad else "all have it"))


def rule_not_comparable(df, reason, report=None, **_) -> Outcome:
    """The paper's number cannot be compared with ours (units, hardware); report ours anyway."""
    numbers = ""
    if report:
        values = per_run(df, report["metric"])
        v = values[values.algorithm == report["algorithm"]]
        if len(v):
            numbers = f"ours, {report['metric']}: " + _summary(v)
            if "paper_value" in report:
                numbers += (f"; paper {report['paper_value']}; ours/paper "
                            f"{v['value'].mean() / report['paper_value']:.3g} (mean)")
    return Outcome("not comparable", numbers, reason)


def rule_not_testable(df, reason, **_) -> Outcome:
    return _not_testable(reason)


RULES = {name[len("rule_"):]: fn for name, fn in globals().items() if name.startswith("rule_")}


# ---------------------------------------------------------------- baselines
def _subjects(rule: dict, df: pd.DataFrame) -> list[str] | None:
    """The algorithms a score rule is about (replaced by a baseline to test the rule itself);
    None for rules that are not about scores (times, run counts, reported-only)."""
    kind = rule["kind"]
    if kind in ("runs_per_group", "not_comparable", "not_testable"):
        return None
    if "metric" in rule and rule["metric"] not in SCORE_METRICS:
        return None
    names = []
    for key in ("algorithm", "lower", "upper"):
        if key in rule:
            names.append(rule[key])
    names += list(rule.get("algorithms", []))
    names += [rule[k]["algorithm"] for k in ("numerator", "denominator") if k in rule]
    if kind == "best_of_exceeds":
        names = list(rule["group"])        # "some stochastic method": replace the group
    return list(dict.fromkeys(names)) or sorted(set(df.algorithm))


def substitute(df: pd.DataFrame, baseline: pd.DataFrame, algorithms: list[str]) -> pd.DataFrame:
    """``df`` with every run of ``algorithms`` replaced by the baseline's episodes on the same
    starts (same task, seed and episode numbers), keeping the run's labels and times."""
    keep = df[~df.algorithm.isin(algorithms)]
    runs = df[df.algorithm.isin(algorithms)].drop(columns=["score", "steps", "running_score"])
    swapped = runs.merge(baseline[["task", "seed", "episode", "score", "steps", "running_score"]],
                         on=["task", "seed", "episode"], how="inner")
    return pd.concat([keep, swapped], ignore_index=True)


# ---------------------------------------------------------------- report
def evaluate(claim: dict, df: pd.DataFrame, baselines: pd.DataFrame | None = None,
             readings: dict | None = None) -> Outcome:
    """The claim's outcome on our runs; with ``baselines`` (``reference.baseline_episodes``)
    also on the do-nothing and classical policies, and `vacuous` where doing nothing passes."""
    rule = dict(claim["rule"])
    kind = rule.pop("kind")
    if kind not in RULES:
        raise ValueError(f"claim {claim['id']}: unknown rule kind {kind!r}")
    readings = READINGS_IN_FORCE if readings is None else readings
    other = {k: v for k, v in (claim.get("only_under") or {}).items() if readings.get(k) != v}
    if other:
        reading = ", ".join(f"{k} = {v}" for k, v in other.items())
        in_force = ", ".join(f"{k} = {readings.get(k)}" for k in other)
        return Outcome("not comparable", "",
                       f"testable only under the reading {reading}; our runs use {in_force}. "
                       + claim.get("only_under_reason", "").strip())
    outcome = RULES[kind](df, **rule)
    subjects = _subjects(claim["rule"], df)
    if baselines is None or subjects is None:
        return outcome
    for role, base in baselines.groupby("role"):
        outcome.baselines[role] = RULES[kind](substitute(df, base, subjects), **rule)
    nothing = outcome.baselines.get("do-nothing")
    outcome.own_verdict = outcome.verdict
    if (nothing is not None and nothing.verdict == "reproduced"
            and outcome.verdict in ("reproduced", "inconclusive")):
        outcome.why = (f"{outcome.why}. The do-nothing policy on the same starts passes too "
                       "(below): the rule cannot tell learning from not learning")
        outcome.verdict = "vacuous"
    elif nothing is not None and nothing.verdict == "reproduced":
        outcome.why += ". (The do-nothing policy passes this rule; ours does not.)"
    return outcome


def load_claims(figure: str, directory: Path = PAPER_FIGURES) -> dict:
    """``paper_figures/figure-<N>.yaml`` for a figure number, else ``paper_figures/<name>.yaml``."""
    name = f"figure-{figure}" if str(figure).isdigit() else str(figure)
    return read_yaml(Path(directory) / f"{name}.yaml")


def _baseline_cell(outcome: Outcome, role: str) -> str:
    b = outcome.baselines.get(role)
    return b.verdict if b is not None else "–"


def write_diff(figure: str, df: pd.DataFrame, out_dir: Path, header: list[str] | None = None,
               directory: Path = PAPER_FIGURES, baselines: pd.DataFrame | None = None) -> Path:
    """Evaluate every claim of `paper_figures/figure-<figure>.yaml` on `df` and write the report."""
    spec = load_claims(figure, directory)
    results = [(c, evaluate(c, df, baselines)) for c in spec["claims"]]
    md = [f"# Figure {figure}: paper vs reproduction", "", spec.get("description", "").strip(), ""]
    md += [f"- {h}" for h in (header or [])]
    if baselines is None and any(_subjects(c["rule"], df) for c in spec["claims"]):
        md += ["- no baseline policies could be run: `vacuous` cannot be told apart"]
    counts = pd.Series([o.verdict for _, o in results]).value_counts()
    md += ["", "Each verdict is decided on a 95 % bootstrap interval over runs; the do-nothing and "
           "classical columns are the same rule with the claimed algorithms' episodes replaced by "
           "that policy's on the same starts (– where the rule is not about scores).", ""]
    md += markdown_table(
        ["claim", "our runs", "do-nothing", "classical", "verdict"],
        [[f"{c['id']}: {c['summary']}", o.own_verdict or o.verdict, _baseline_cell(o, "do-nothing"),
          _baseline_cell(o, "classical"), f"**{o.verdict}**"] for c, o in results])
    md += ["", "Totals: " + ", ".join(f"{counts.get(v, 0)} {v}" for v in VERDICTS), ""]
    for c, o in results:
        src = c["source"]
        md += [f"## {c['id']}: {o.verdict}", "",
               f"> {c['statement'].strip()}", "",
               f"Source: Section {src['section']}, \"{src['sentence'].strip()}\"", "",
               f"Rule: {c['rule_text'].strip()}", ""]
        if o.numbers:
            md += ["Reproduced numbers:", ""]
            md += [f"- {line}" for line in o.numbers.splitlines()] + [""]
        md += [f"Verdict: **{o.verdict}**: {o.why}", ""]
        for role, b in o.baselines.items():
            md += [f"With the {role} policy in place of the claimed algorithms: {b.verdict} "
                   f"({b.why})", ""]
        if c.get("note"):
            md += [f"Note: {c['note'].strip()}", ""]
    out = Path(out_dir) / f"figure-{figure}-diff.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(md))
    return out
