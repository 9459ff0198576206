"""Figures 9, 10, 11 (cart-table) and 13, 14 (biped) in the paper's style, each with its CSV.

Input is the long episode table from `runs.load_episodes`. Every figure is written as
`figure-N.png` next to `figure-N.csv`, the exact numbers drawn, so a reader can re-plot or
check a curve without rerunning anything.

On Figs 9 and 13b the curves are the running score (0.95·old + 0.05·new): the paper calls
its thick line "the mean of the average scores", i.e. of the running score, and its bands
are drawn around that smooth line.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # figures are files; never needs a display
import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.ticker import MaxNLocator

from client.tasks import FAMILIES

from ..core.runs import ALGO_LABELS, TASK_LABELS

TASK_COLORS = {"cart-table-1": "tab:blue", "cart-table-2": "tab:green"}
ALGO_COLORS = {"pg": "tab:gray", "ac_mc": "tab:orange", "ac_td": "tab:brown",
               "ppo": "tab:purple", "ddpg": "tab:red", "mbmpc": "tab:blue",
               "sac": "tab:green"}   # an extension (issue 14): only in the extended figures
STYLE = {"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 8,
         "axes.spines.top": False, "axes.spines.right": False, "savefig.dpi": 150}


def band_table(df: pd.DataFrame, keys: list[str], value_cols: tuple[str, ...]) -> pd.DataFrame:
    """Per (keys..., episode): n_runs, mean/min/max of each value, and one column per seed."""
    g = df.groupby(keys + ["episode"])
    out = g.size().rename("n_runs").to_frame()
    for col in value_cols:
        stats = g[col].agg(["mean", "min", "max"])
        stats.columns = [f"{col}_{s}" for s in stats.columns]
        per_seed = df.pivot_table(index=keys + ["episode"], columns="seed", values=col)
        per_seed.columns = [f"{col}_seed{s}" for s in per_seed.columns]
        out = out.join(stats).join(per_seed)
    return out.reset_index()


def _band(ax, t: pd.DataFrame, col: str, color: str, label: str) -> None:
    ax.fill_between(t["episode"], t[f"{col}_min"], t[f"{col}_max"], color=color, alpha=0.25, lw=0)
    ax.plot(t["episode"], t[f"{col}_mean"], color=color, lw=2.2, label=label)


def _reference(ax, ref: dict | None, task: str, color: str, label: str | None,
               dotted: bool = False) -> None:
    """A baseline's mean score on ``task`` as a horizontal line: dashed for the classical
    controller, dotted for the do-nothing policy."""
    if ref and task in ref:
        # Task 2's dashes fill task 1's gaps: the two scores are often nearly equal and one
        # line would otherwise hide the other.
        offset = 4 if task == "cart-table-2" else 0
        style = (offset, (1, 2)) if dotted else (offset, (4, 4))
        ax.axhline(ref[task], color=color, ls=style, lw=1.2, label=label)


def _crosscheck(ax, others: pd.DataFrame | None, task: str | None, upto: int,
                prefix: str = "sb3-", algo: str | None = None, col: str = "running_score",
                legend: bool = False) -> list[pd.DataFrame]:
    """Stable-Baselines3's curves on our env (``reproduction.studies.crosscheck``), thin grey, mean over
    its runs: in the panel of the algorithm of the same name (``algo``), or all of them. Only
    its first ``upto`` episodes (the panel's own runs' count): it counts a step budget, so where
    its episodes are short it has several times ours, and drawn whole they would squeeze the
    paper's curves into a corner (its whole runs: ``results/crosscheck.md``). Returns the curves
    drawn (``panel``, ``sb3_agent``, ``column``, ``episode``, ``value``), for the figure's
    overlay table."""
    drawn: list[pd.DataFrame] = []
    if others is None or not len(others):
        return drawn
    rows = others if task is None else others[others.task == task]
    rows = rows[rows.episode <= upto]
    styles = ("-", "--", ":", "-.")
    for i, (label, runs) in enumerate(rows.groupby("algorithm")):
        name = label[len(prefix):] if label.startswith(prefix) else label
        if algo is not None and name.split("-")[0] != algo:
            continue
        curve = runs.groupby("episode")[col].mean()
        ax.plot(curve.index, curve.values, color="0.45", lw=0.9, ls=styles[i % len(styles)],
                label=f"SB3 {name}" if legend else None)
        drawn.append(pd.DataFrame({"panel": f"{task or 'all'}/{algo or 'all'}", "sb3_agent": label,
                                   "column": col, "episode": curve.index, "value": curve.values}))
    return drawn


def _save(fig, table: pd.DataFrame, out_dir: Path, name: str,
          overlay: list[pd.DataFrame] | None = None) -> Path:
    """The figure's PNG and the table it was drawn from (``<name>.csv``); the grey
    Stable-Baselines3 curves it drew, if any, in ``<name>-overlay.csv`` (so that a check of the
    picture through its data sees them too)."""
    for ax in fig.axes:
        if ax.get_xlabel() == "Episode":  # episodes are counted, never fractional
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    out_dir.mkdir(parents=True, exist_ok=True)
    table.to_csv(out_dir / f"{name}.csv", index=False)
    overlay_csv = out_dir / f"{name}-overlay.csv"
    if overlay:
        pd.concat(overlay, ignore_index=True).to_csv(overlay_csv, index=False)
    else:
        overlay_csv.unlink(missing_ok=True)   # never one left from an earlier drawing
    fig.savefig(out_dir / f"{name}.png", bbox_inches="tight")
    plt.close(fig)
    return out_dir / f"{name}.png"


def _with_reference(table: pd.DataFrame, ref: dict | None, floor: dict | None = None) -> pd.DataFrame:
    table = table.copy()
    table["reference_score"] = table["task"].map(ref or {})
    table["do_nothing_score"] = table["task"].map(floor or {})
    return table


def figure_9(df: pd.DataFrame, out_dir: Path, ref: dict[str, float] | None = None,
             floor: dict[str, float] | None = None, others: pd.DataFrame | None = None,
             name: str = "figure-9") -> Path:
    """One panel per algorithm; task 1 blue, task 2 green; thick mean, min-max band of 3 runs;
    dashed: the LQR's score (``ref``), dotted: zero force's (``floor``), per task.
    ``name="figure-9-extended"``: the same for the runs of the extension group (DDPG and SAC)."""
    table = band_table(df, ["algorithm", "task"], ("running_score", "score"))
    algos = [a for a in ALGO_LABELS if a in set(df["algorithm"])]
    cols = min(3, len(algos))
    rows = (len(algos) + cols - 1) // cols
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(rows, cols, figsize=(3 * cols, 2.6 * rows + (0.6 if rows == 1 else 0)),
                                 sharey=True, squeeze=False)
        overlay: list[pd.DataFrame] = []
        for ax, algo in zip(axes.flat, algos):
            for task, color in TASK_COLORS.items():
                t = table[(table.algorithm == algo) & (table.task == task)]
                if len(t):
                    _band(ax, t, "running_score", color, TASK_LABELS[task].split(" (")[0])
                _reference(ax, ref, task, color, None)
                _reference(ax, floor, task, color, None, dotted=True)
                overlay += _crosscheck(ax, others, task,
                                       int(table[table.algorithm == algo].episode.max()), algo=algo)
            ax.set_title(ALGO_LABELS[algo])
            ax.set_xlabel("Episode")
        for ax in axes[:, 0]:
            ax.set_ylabel("Running score")
        for ax in list(axes.flat)[len(algos):]:
            ax.set_visible(False)
        handles, labels = axes.flat[0].get_legend_handles_labels()
        if ref:
            handles.append(plt.Line2D([], [], color="k", ls="--", lw=1.2))
            labels.append("LQR reference (task colour)")
        if floor:
            handles.append(plt.Line2D([], [], color="k", ls=(0, (1, 2)), lw=1.2))
            labels.append("zero force (task colour)")
        if others is not None and len(others):
            handles.append(plt.Line2D([], [], color="0.45", lw=0.9))
            labels.append("Stable-Baselines3, same algorithm (grey; as many episodes)")
        if name != "figure-9":
            fig.suptitle("Extension beyond the paper: SAC beside the paper's DDPG")
        fig.legend(handles, labels, loc="lower center", ncol=4, frameon=False)
        fig.tight_layout(rect=(0, 0.06 * 2 / rows, 1, 1))
        return _save(fig, _with_reference(table, ref, floor), Path(out_dir), name, overlay)


def figure_10(df: pd.DataFrame, out_dir: Path, ref: dict[str, float] | None = None,
              floor: dict[str, float] | None = None) -> Path:
    """One panel per task with the six algorithms' mean running-score curves; dashed: the LQR's
    score, dotted: zero force's."""
    table = band_table(df, ["algorithm", "task"], ("running_score",))
    table = table[["algorithm", "task", "episode", "n_runs", "running_score_mean"]]
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), sharey=True)
        for ax, task in zip(axes, TASK_COLORS):
            for algo in ALGO_LABELS:
                t = table[(table.algorithm == algo) & (table.task == task)]
                if len(t):
                    ax.plot(t["episode"], t["running_score_mean"], color=ALGO_COLORS[algo],
                            lw=1.8, label=ALGO_LABELS[algo])
            _reference(ax, ref, task, "k", "LQR reference")
            _reference(ax, floor, task, "k", "zero force", dotted=True)
            ax.set_title(TASK_LABELS[task])
            ax.set_xlabel("Episode")
        axes[0].set_ylabel("Mean running score (3 runs)")
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=len(labels), frameon=False)
        fig.tight_layout(rect=(0, 0.08, 1, 1))
        return _save(fig, _with_reference(table, ref, floor), Path(out_dir), "figure-10")


def run_times(df: pd.DataFrame) -> pd.DataFrame:
    """One row per run: episodes, total training time, time per episode."""
    g = df.groupby(["task", "algorithm", "seed"])
    out = g.agg(episodes=("episode", "max"), total_wall_time_s=("total_wall_time_s", "first"))
    out["time_per_episode_s"] = out["total_wall_time_s"] / out["episodes"]
    return out.reset_index()


def _dots_and_bars(ax, times: pd.DataFrame, groups: list[tuple[str, str, str]], col: str,
                   scale: float, width: float = 0.38) -> None:
    """Mean as a bar, every run as a dot on it, so the spread of the runs stays visible."""
    algos = [a for a in ALGO_LABELS if a in set(times["algorithm"])]
    for k, (task, color, label) in enumerate(groups):
        offset = (k - (len(groups) - 1) / 2) * width
        for i, algo in enumerate(algos):
            v = times[(times.task == task) & (times.algorithm == algo)][col] / scale
            if len(v) == 0:
                continue
            c = color or ALGO_COLORS[algo]  # no group colour: colour by algorithm
            ax.bar(i + offset, v.mean(), width * 0.9, color=c, alpha=0.45,
                   label=label if i == 0 else None)
            ax.plot([i + offset] * len(v), v, "o", ms=3.5, color=c, mec="k", mew=0.4)
    ax.set_xticks(range(len(algos)), [ALGO_LABELS[a] for a in algos], rotation=20, ha="right")


def _time_unit(seconds: float) -> tuple[float, str]:
    return (3600.0, "h") if seconds >= 2 * 3600 else (60.0, "min") if seconds >= 120 else (1.0, "s")


def figure_11(df: pd.DataFrame, out_dir: Path) -> Path:
    """Training time per algorithm and task, total per run and per episode, each run a dot."""
    times = run_times(df)
    groups = [(t, c, TASK_LABELS[t].split(" (")[0]) for t, c in TASK_COLORS.items()]
    with plt.rc_context(STYLE):
        fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.4))
        scale, unit = _time_unit(times["total_wall_time_s"].max())
        _dots_and_bars(a, times, groups, "total_wall_time_s", scale)
        a.set_ylabel(f"Training time per run ({unit})")
        a.set_title("(a) Whole run")
        _dots_and_bars(b, times, groups, "time_per_episode_s", 1.0)
        b.set_ylabel("Training time per episode (s)")
        b.set_title("(b) One episode")
        a.legend(frameon=False)
        fig.tight_layout()
        return _save(fig, times, Path(out_dir), "figure-11")


def figure_13(df: pd.DataFrame, out_dir: Path, ref: dict | None = None,
              others: pd.DataFrame | None = None, name: str = "figure-13") -> Path:
    """(a) per-episode score, (b) running score: min-max band over the 5 runs and their mean;
    dotted: the waist locked, dashed: the classical controller, scored on the same episodes
    (``reference.baseline_episodes``). ``name="figure-13-extended"``: every algorithm in ``df``
    (the extension group: DDPG, MB-MPC and SAC)."""
    table = band_table(df, ["algorithm"], ("score", "running_score"))
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), sharey=True)
        overlay: list[pd.DataFrame] = []
        for ax, col, title in zip(axes, ("score", "running_score"),
                                  ("(a) Score of each episode", "(b) Running score")):
            algos = FAMILIES["biped"].algorithms if name == "figure-13" else \
                [a for a in ALGO_LABELS if a in set(df["algorithm"])]
            for algo in algos:
                color = ALGO_COLORS[algo]
                t = table[table.algorithm == algo]
                if len(t):
                    _band(ax, t, col, color, ALGO_LABELS[algo])
            for (policy, score), style in zip((ref or {}).items(), ((0, (2, 2)), (0, (6, 3)))):
                ax.axhline(score, color="0.35", ls=style, lw=1.2, label=policy)
            overlay += _crosscheck(ax, others, "biped", int(table.episode.max()), col=col,
                                   legend=True)
            ax.set_title(title)
            ax.set_xlabel("Episode")
        axes[0].set_ylabel("Score (5 runs: mean, min–max)")
        handles, labels = axes[1].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=4, frameon=False)  # off the curves
        if name != "figure-13":
            fig.suptitle("Extension beyond the paper: SAC beside the paper's DDPG and MB-MPC")
        fig.tight_layout(rect=(0, 0.02 + 0.06 * ((len(labels) + 3) // 4), 1, 1))
        table = table.assign(**{f"reference_{k.replace(' ', '_').replace('-', '_')}": v
                                for k, v in (ref or {}).items()})
        return _save(fig, table, Path(out_dir), name, overlay)


def figure_14(df: pd.DataFrame, out_dir: Path) -> Path:
    """(a) cumulative training time of every run, (b) total per run with the mean."""
    times = run_times(df)
    scale, unit = _time_unit(times["total_wall_time_s"].max())
    with plt.rc_context(STYLE):
        fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.4))
        for (algo, seed), run in df.groupby(["algorithm", "seed"]):
            a.plot(run["episode"], run["wall_time_s"] / scale, color=ALGO_COLORS.get(algo, "k"),
                   lw=1, alpha=0.8, label=ALGO_LABELS[algo] if seed == run_seed_min(df, algo) else None)
        a.set_xlabel("Episode")
        a.set_ylabel(f"Cumulative training time ({unit})")
        a.set_title("(a) Every run")
        a.legend(frameon=False)
        _dots_and_bars(b, times, [("biped", None, None)], "total_wall_time_s", scale, 0.6)
        b.set_ylabel(f"Training time per run ({unit})")
        b.set_title("(b) Per run, bar = mean")
        fig.tight_layout()
        return _save(fig, times, Path(out_dir), "figure-14")


def run_seed_min(df: pd.DataFrame, algo: str) -> int:
    return int(df[df.algorithm == algo]["seed"].min())
