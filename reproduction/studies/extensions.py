"""Reports of the extension figures (`make figure-9-extended`, `make figure-13-extended`): SAC,
an algorithm the paper does not use, beside the paper's algorithms on the same tasks, seeds and
budgets. The paper makes no claim about them, so there is no diff: the report states what each
algorithm reached, with intervals over runs, next to the do-nothing and classical baselines.

Per task and algorithm: the final score (``stats.final_score``: mean of a run's last 10 % of
episodes; IQM over runs with
its 95 % bootstrap CI), the final score normalised to the baselines,
(score − do-nothing) / (classical − do-nothing), and how many of the last 20 episodes ran to the
episode cap ("stood the full 3 s" on the biped), per run; a run *stays up* when at least 18 of
its last 20 do (issue 14's target for SAC on the biped: 4 of 5 runs).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..core import reference
from ..core.runs import ALGO_LABELS, TASK_LABELS
from ..report import stats
from ..report.tables import markdown_table

LAST_STAND = 20
STAND_MIN = 18


def run_rows(df: pd.DataFrame) -> pd.DataFrame:
    """One row per run: final score, full-length episodes among its last LAST_STAND."""
    out = []
    for (task, algo, seed), run in df.groupby(["task", "algorithm", "seed"]):
        run = run.sort_values("episode")
        tail = run.tail(LAST_STAND)
        full = int((tail["steps"] >= run["max_episode_steps"].iloc[0]).sum())
        out.append({"task": task, "algorithm": algo, "seed": int(seed),
                    "final_score": stats.final_score(run["score"]),
                    "full_length_last": full, "last_n": len(tail),
                    "stays_up": full >= STAND_MIN and len(tail) == LAST_STAND,
                    "mean_steps_last": float(tail["steps"].mean())})
    return pd.DataFrame(out)


def task_lines(rows: pd.DataFrame, baselines: pd.DataFrame | None) -> list[str]:
    """Per task of ``rows`` (``run_rows``): the baselines, then per algorithm its final score,
    normalised score, per-run finals, full-length episodes and the runs that stay up."""
    floor = reference.lines(baselines, "do-nothing")
    ceiling = reference.lines(baselines, "classical")
    md: list[str] = []
    for task, t in rows.groupby("task", sort=False):
        lo, hi = floor.get(task), ceiling.get(task)
        md += [f"## {TASK_LABELS.get(task, task)}", ""]
        if lo is not None and hi is not None:
            md += [f"do-nothing {lo:.1f}, classical {hi:.1f} (mean over the runs' own starts)", ""]
        table = []
        for algo in [a for a in ALGO_LABELS if a in set(t["algorithm"])]:
            r = t[t.algorithm == algo].sort_values("seed")
            s = stats.summarize(r["final_score"].to_numpy())
            norm = "–"
            if lo is not None and hi is not None and abs(hi - lo) > 1e-6 * max(1.0, abs(hi)):
                ns = stats.summarize((r["final_score"].to_numpy() - lo) / (hi - lo))
                norm = ns.format(2)
            per = ", ".join(f"{v:.0f}" for v in r["final_score"])
            full = ", ".join(str(v) for v in r["full_length_last"])
            table.append([ALGO_LABELS[algo], s.format(), norm, per, full,
                          f"{int(r['stays_up'].sum())} of {len(r)}"])
        md += markdown_table(["algorithm", "final score", "normalised", "per run",
                              "full-length, last 20, per run", "runs that stay up"], table)
        md.append("")
    return md


def write_report(name: str, df: pd.DataFrame, out_dir: Path, header: list[str],
                 baselines: pd.DataFrame | None) -> Path:
    rows = run_rows(df)
    md = [f"# {name}: an extension beyond the paper", "",
          "SAC (Haarnoja et al. 2018, automatic entropy tuning; `client/algorithms/sac.py`, values "
          "in `hyperparams/*/sac.yaml`) beside the paper's algorithms on the same tasks, seeds and "
          "episode budgets. The paper makes no claim about SAC: no verdicts here, only what each "
          "algorithm reached.", ""]
    md += [f"- {h}" for h in header]
    md += ["", f"Final score = mean of a run's last {stats.FINAL_FRACTION:.0%} of episodes (at least "
           "one); IQM over runs "
           "[95 % bootstrap CI]. Normalised = (final − do-nothing) / (classical − do-nothing). "
           f"Full-length = episodes among the last {LAST_STAND} that ran to the episode cap; a run "
           f"stays up when ≥ {STAND_MIN} of {LAST_STAND} do.", ""]
    md += task_lines(rows, baselines)
    out = Path(out_dir) / f"{name}.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(md) + "\n")
    rows.to_csv(out.with_suffix(".runs.csv"), index=False)
    return out


def stays_up_fraction(df: pd.DataFrame, algo: str) -> float:
    """Fraction of ``algo``'s runs that stay up (for tests and the docs)."""
    r = run_rows(df)
    r = r[r.algorithm == algo]
    return float(np.mean(r["stays_up"])) if len(r) else float("nan")
