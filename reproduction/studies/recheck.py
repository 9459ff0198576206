"""`python -m reproduction recheck` (`make recheck`): are the ledger's runs reproducible here? The
first episodes of chosen ledger runs trained again, on this machine, and compared with the
ledger's (issue 26, item 6: cross-machine reproducibility).

    python -m reproduction recheck [--runs cart-table-1/ddpg/seed1 ...] [--episodes N] [--jobs N]

Each run is retrained from what its ``run.json`` recorded (algorithm, task, seed, episode
length, env options, physics profile) with today's hyperparameter files, which must still give
the values it recorded (a run whose values have changed since is reported, not retrained), for
its first ``--episodes`` episodes (default 5; every schedule of our algorithms advances per
step or per episode done, so a shorter budget trains the same first episodes). The retrained
episodes are compared with the ledger's, every column but the wall times: **equal**, or the
first episode that differs, beside the CPU each was made on. Exit 1 when a run differs (or
cannot be retrained); a run the ledger does not hold yet is listed, not a failure.

``--cpu-kernels avx`` retrains with the numpy kernels of a CPU without AVX2 and FMA
(``client.cpu_kernels.EMULATIONS``), run on this one: what the same seed gives on such a machine
(``native``: numpy's own choice for this CPU, without the project's pin).

``--export-agents``: retrain every chosen run whole (all its episodes), and for each that equals
the ledger's episode for episode, export the policy of its last checkpoint
(``client.run_dir.export_policy``: networks, RNG and counters; no optimiser state, no replay
buffer) to ``<out>/agents/<task>/<algo>/seed<N>/``, which ``make publish`` adds to the ledger:
the agent the ledger's run ended with, shown to be that run's by its episodes.

Output: ``<out>/recheck.md`` and ``recheck.csv`` (one row per run: the ledger's machine and
commit, this machine's, the verdict). The retrained runs live in a temporary directory and are
not kept. ``make publish`` adds ``recheck.csv`` to the ledger (beside an earlier one from
another machine), which is how the ledger comes to hold the comparison across machines.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Iterator

import pandas as pd

from client import cpu_kernels
from client.run_dir import EPISODES, MANIFEST, export_policy, git_commit, machine

from ..core import ledger, runs
from ..execute import pipeline
from ..report.tables import markdown_table
from . import protocol

# Cheap and telling: an off-policy learner and the planner on the cart-table, SAC on the biped
# (whose seed 1 learned on one machine and not on another: issue 26).
DEFAULT_RUNS = ("cart-table-1/ddpg/seed1", "cart-table-1/mbmpc/seed1", "biped/sac/seed1")
FIELDS = ["run", "episodes", "verdict", "first_difference", "ledger_cpu", "ledger_commit",
          "here_cpu", "here_commit", "here_kernels"]


def spec_of(meta: dict, episodes: int) -> runs.RunSpec:
    """The run ``meta`` (a run.json) describes, cut to its first ``episodes`` episodes."""
    options = tuple(f"{k}={json.dumps(v)}" for k, v in (meta.get("env_options") or {}).items())
    return runs.RunSpec(meta["task"], meta["algorithm"], int(meta["seed"]),
                        min(int(episodes), int(meta["episodes_done"])),
                        int(meta["max_episode_steps"]), None, options,
                        meta.get("physics_profile") or runs.DEFAULT_PHYSICS)


def compare(theirs: Path, mine: Path, episodes: int) -> int | None:
    """The first episode (1-based) at which the first ``episodes`` rows differ, else None."""
    a = pd.read_csv(theirs).head(episodes)
    b = pd.read_csv(mine).head(episodes)
    columns = [c for c in a.columns if c not in ledger.TIMING_COLUMNS]
    if len(a) != len(b) or list(a.columns) != list(b.columns):
        return 0
    differs = (a[columns] != b[columns]).any(axis=1)
    return int(a.loc[differs, "episode"].iloc[0]) if differs.any() else None


def _made_on(run: Path, meta: dict) -> str:
    """The CPU a ledger run was made on: its run.json's, else (a run from before run.json named
    its machine) the one that published it, said so."""
    cpu = (meta.get("machine") or {}).get("cpu")
    if cpu:
        return cpu
    try:
        entry = json.loads((run / ledger.ENTRY).read_text())
        return f"not recorded (published on {entry['published_by']['machine']['cpu']})"
    except (OSError, ValueError, KeyError):
        return "not recorded"


def main(argv: list[str] | None = None) -> int:
    p = protocol.parser("recheck", __doc__, source=False,
                        jobs_help="runs retrained at a time (JOBS; default the cores)")
    p.add_argument("--ledger", type=Path, default=runs.LEDGER, metavar="DIR",
                   help="the ledger whose runs are retrained (default: the repo's ledger/)")
    p.add_argument("--runs", nargs="+", default=list(DEFAULT_RUNS), metavar="TASK/ALGO/seedN",
                   help="ledger runs to retrain (default: " + ", ".join(DEFAULT_RUNS) + ")")
    p.add_argument("--episodes", type=int, default=5, help="episodes retrained per run")
    p.add_argument("--export-agents", action="store_true",
                   help="retrain whole runs and export the policy of each that equals the "
                        "ledger's to <out>/agents/ (for make publish)")
    p.add_argument("--cpu-kernels", choices=["pinned", *cpu_kernels.EMULATIONS], default="pinned",
                   help="numpy's kernels in the retrained runs: the project's pin (default), "
                        "numpy's own choice here (native), or another CPU's, emulated (avx)")
    return protocol.run("recheck", p, _main, argv)


def _short(commit: str | None) -> str:
    """A commit as the report names it: ten hex digits, and "+dirty" if it was (code that is in
    no commit must not pass for the commit's)."""
    commit = str(commit or "")
    return commit[:10] + ("+dirty" if commit.endswith("+dirty") else "")


@contextlib.contextmanager
def kernels_for_retraining(choice: str) -> Iterator[str]:
    """While open, the kernel variables the retrained runs inherit (restored after); yields how
    the report names them."""
    if choice == "pinned":
        yield "pinned" if cpu_kernels.can_pin() else "native (no AVX2/FMA)"
        return
    keys = set(cpu_kernels.PINNED) | set(cpu_kernels.EMULATIONS[choice]) | {"DRL_CPU_KERNELS"}
    saved = {k: os.environ.get(k) for k in keys}
    for key in cpu_kernels.PINNED:
        os.environ.pop(key, None)
    os.environ["DRL_CPU_KERNELS"] = "native"
    os.environ.update(cpu_kernels.EMULATIONS[choice])
    try:
        yield choice if choice == "native" else f"{choice} (emulated)"
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _main(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise protocol.BadArguments("--episodes must be at least 1")
    source = runs.scale_root(args.scale, args.ledger)
    if args.export_agents:
        args.episodes = 10 ** 9                     # every episode: spec_of cuts to the run's
    here, here_commit = machine(), _short(git_commit())   # the code this process loaded
    rows, todo = [], []
    for name in args.runs:
        d = source / "runs" / name
        if not (d / MANIFEST).exists():
            rows.append({"run": name, "verdict": "not in the ledger"})
            continue
        meta = json.loads((d / MANIFEST).read_text())
        spec = spec_of(meta, args.episodes)
        if pipeline.params_changed(meta, spec):
            rows.append({"run": name, "verdict": "not retrained: its hyperparameters differ "
                                                 "from today's files"})
            continue
        todo.append((name, d, meta, spec))
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="drl-recheck-") as scratch, \
            kernels_for_retraining(args.cpu_kernels) as kernels:
        if todo:
            pipeline.run_all(Path(scratch), [s for *_, s in todo], jobs=args.jobs,
                             executor=args.executor, progress=False)
        for name, d, meta, spec in todo:
            mine = runs.run_dir(Path(scratch), spec.task, spec.algo, spec.seed) / EPISODES
            first = compare(d / EPISODES, mine, spec.episodes)
            if args.export_agents and first is None:
                agent_out = protocol.output_root(args) / "agents" / name
                if agent_out.exists():
                    print(f"recheck: {agent_out} exists, kept")
                else:
                    kept = Path(Path(args.ledger).name) / d.relative_to(args.ledger)
                    export_policy(mine.parent, agent_out, from_run=str(kept))  # not the scratch
                    print(f"recheck: exported the policy of {name} to {agent_out}")
            rows.append({"run": name, "episodes": spec.episodes,
                         "verdict": "equal" if first is None else "differs",
                         "first_difference": "" if first is None else first,
                         "ledger_cpu": _made_on(d, meta),
                         "ledger_commit": _short(meta.get("git_commit")),
                         "here_cpu": here.get("cpu_id") or here["cpu"],
                         "here_commit": here_commit, "here_kernels": kernels})
    order = {name: i for i, name in enumerate(args.runs)}
    rows.sort(key=lambda r: order[r["run"]])
    out = protocol.output_root(args)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "recheck.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows({k: r.get(k, "") for k in FIELDS} for r in rows)
    lines = ["# Recheck: the ledger's runs trained again here", "",
             f"{len(todo)} runs retrained for their first {args.episodes} episodes on this "
             f"machine ({here.get('cpu_id') or here['cpu']}, {here['cores']} cores; numpy's "
             f"kernels {kernels}) in {time.monotonic() - t0:.0f} s, "
             "compared with the ledger's episodes (every column but wall times; "
             "`python -m reproduction recheck`).", ""]
    lines += markdown_table(["run", "episodes", "verdict", "first differing episode",
                             "ledger's CPU", "ledger's commit", "here: CPU", "here: commit",
                             "here: numpy kernels"],
                            [[r.get(k, "") for k in FIELDS] for r in rows])
    (out / "recheck.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    # A run that differs fails the check; one the ledger does not hold yet is only said.
    return 1 if any(r["verdict"] != "equal" and r["verdict"] != "not in the ledger"
                    for r in rows) else 0
