"""`python -m reproduction publish` (`make publish`): finished runs and study data from a results
root into the evidence ledger, checked, never overwriting (ledger/README.md).

    python -m reproduction publish [--scale paper|smoke] [--out results] [--ledger ledger]
                                   [--dry-run]

What goes in, from the scale's part of the results root (paper: everything outside a ``smoke``
folder; smoke: only what is inside one, for tests):

- every run directory (``run.json`` + ``episodes.csv``, at any depth: the figures' runs, those
  of another engine, the ablations', the verdict map's, the cross-check's), as its episodes and
  manifest only, after ``core.ledger.run_problems`` finds nothing wrong with it (a run that fails
  a check is named with the reason and left out; the exit code is then 1);
- the data files the reports are made from (``DATA_FILES``: the baseline episodes the diffs
  compare with, the per-impact and per-cell tables of the studies, the figures' plotted tables).
  The baseline episodes are facts keyed by (role, task, engine, scene, episode length, seed,
  episode), the fall sweep's rows by (strategy, the run evaluated, impact): rows the ledger lacks
  are added to its table, one it holds with other values is never changed (the source table
  then goes beside, said);
- the Pendulum check's run records (``pendulum-check/runs/<algo>/seed<N>.json`` and its
  variants'), after ``pendulum_check.record_problems`` finds nothing wrong with one; a record
  equal to the ledger's but for its wall times is the same run (skipped).

A path already in the ledger with the same data is skipped; with other data it goes beside the
first copy (``also/<k>``), which the output says: the ledger never loses an entry. Afterwards the
ledger's index (``ledger/INDEX.md``) is written again from what the ledger holds.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from client.run_dir import MANIFEST, POLICY_FILE

from ..core import ledger, reference
from ..core.runs import LEDGER
from ..report.tables import markdown_table
from . import fall_probability, pendulum_check, protocol, transfer

# Report data at the top of a scale root (and of an ablation's or the verdict map's).
DATA_FILES = ("baseline-episodes.csv", "figure-*.csv", "fall-probability.csv", "transfer.csv",
              "transfer.json",
              "engine-gap.csv", "engine-gap.json", "verdict-map*.csv", "ablation-*.csv", "pendulum-check*.csv",
              "recheck.csv", "bench-record.json", "profile-gap*.csv", "profile-gap.json",
              "demo.json", "video-*.json", "scene-facts.csv", "scene-facts.json")
INDEX = "INDEX.md"
# Tables of independent facts, merged row by row into the ledger's (ledger.merge_rows): their key,
# the key columns compared through what they identify, and the columns that are no part of the
# fact (a wall time: the same episode again, timed on another machine, is the same episode).
MERGED = {reference.CACHE: (reference.KEY, None),
          "fall-probability.csv": (fall_probability.MERGE_KEY,
                                   {"checkpoint": fall_probability.run_identity}),
          "transfer.csv": (transfer.MERGE_KEY, {"checkpoint": fall_probability.run_identity},
                           ("cell_wall_s",)),
          # the verdict map grows a configuration at a time: a claim's verdict per configuration
          "verdict-map.csv": (["configuration", "claim"], None),
          "verdict-map-learnability.csv": (["configuration", "task"], None)}


def in_scale(rel: Path, scale: str) -> bool:
    """Whether a path of the results root belongs to the scale's part of it."""
    return ("smoke" in rel.parts) == (scale == "smoke")


def candidates(root: Path, scale: str) -> tuple[list[Path], list[Path]]:
    """(run directories, data files) under ``root`` that belong to ``scale``, sorted."""
    run_dirs = sorted(p.parent for p in root.rglob(MANIFEST)
                      if ledger.is_run_dir(p.parent) and ledger.BESIDE not in p.parts
                      and in_scale(p.parent.relative_to(root), scale))
    data = sorted({f for pattern in DATA_FILES for f in root.rglob(pattern)
                   if f.is_file() and "runs" not in f.relative_to(root).parts
                   and in_scale(f.relative_to(root), scale)})
    return run_dirs, data


def policy_exports(root: Path, scale: str) -> list[Path]:
    """Every file of every policy export (``agents/``, client.run_dir.export_policy) under
    ``root`` that belongs to ``scale``."""
    return sorted(f for d in root.rglob(POLICY_FILE) for f in d.parent.rglob("*")
                  if f.is_file() and in_scale(f.relative_to(root), scale))


def write_index(target: Path) -> Path:
    """``INDEX.md``: every run the ledger holds, one row each, with the machine and the code it
    was made on (read from the ledger itself)."""
    rows = []
    for manifest in sorted(target.rglob(MANIFEST)):
        run = manifest.parent
        meta = json.loads(manifest.read_text())
        rel = run.relative_to(target)
        rows.append([f"`{rel}`", meta.get("episodes_done", ""), meta.get("engine", ""),
                     (meta.get("machine") or {}).get("cpu", "not recorded"),
                     str(meta.get("git_commit", ""))[:10],
                     f"{float(meta.get('total_wall_time_s') or 0):.0f}"])
    lines = ["# The ledger's runs", "",
             "Written by `python -m reproduction publish` from the ledger itself; do not edit. "
             f"{len(rows)} runs, {ledger.size_bytes(target) / 2**20:.1f} MiB in all (budget "
             f"{ledger.SIZE_BUDGET_BYTES / 2**20:.0f} MiB). A path under `also/` is a second copy "
             "of the run above it, from another machine or code, whose episodes differ.", ""]
    lines += markdown_table(["run", "episodes", "engine", "CPU", "commit", "wall (s)"], rows)
    path = target / INDEX
    path.write_text("\n".join(lines) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    p = protocol.parser("publish", __doc__, executor=False, source=False)
    p.add_argument("--ledger", type=Path, default=LEDGER, metavar="DIR",
                   help="the ledger to add to (default: the repo's ledger/)")
    p.add_argument("--dry-run", action="store_true", help="check and say what publishing would do (into a scratch copy of the "
                   "ledger); the ledger is not touched")
    p.add_argument("--uncommitted-ok", action="store_true",
                   help="accept runs made from uncommitted code (a scratch ledger, e.g. a test's: "
                        "such a run's code is in no commit)")
    return protocol.run("publish", p, _main, argv)


def _main(args: argparse.Namespace) -> int:
    root = Path(args.out)
    if not root.is_dir():
        raise protocol.BadArguments(f"no results root at {root}")
    if not args.dry_run:
        return _publish(args, root, Path(args.ledger))
    # A dry run publishes into a copy of the ledger: it says exactly what publishing would do
    # (added, beside, already there), and the ledger itself is not touched.
    with tempfile.TemporaryDirectory(prefix="publish-dry-run-") as scratch:
        copy = Path(scratch) / "ledger"
        if Path(args.ledger).is_dir():
            shutil.copytree(args.ledger, copy, symlinks=True)
        return _publish(args, root, copy, would="would be ")


def _publish(args: argparse.Namespace, root: Path, target: Path, would: str = "") -> int:
    run_dirs, data = candidates(root, args.scale)
    data += policy_exports(root, args.scale)      # each file of an agent, never over another
    refused, counts = 0, {"added": 0, "beside": 0, "already": 0}

    def add_data(src: Path, dest: Path) -> ledger.Added:
        if src.name in MERGED:
            return ledger.merge_rows(src, dest, *MERGED[src.name])
        return ledger.add_file(src, dest)

    def add_record(src: Path, dest: Path) -> ledger.Added:
        return ledger.add_file(src, dest, same=pendulum_check.same_record)

    # (what, the check it must pass first or None, how it is added)
    entries = ([(run, ledger.run_problems, ledger.add_run) for run in run_dirs]
               + [(f, pendulum_check.record_problems, add_record)
                  for f in pendulum_check.record_files(root, args.scale)]
               + [(f, None, add_data) for f in data])
    for src, check, add in entries:
        rel = src.relative_to(root)
        problems = check(src, args.uncommitted_ok) if check else []
        if problems:
            refused += 1
            print(f"publish: not {rel}: {'; '.join(problems)}", file=sys.stderr)
            continue
        added = add(src, target / rel)
        counts[added.outcome] += 1
        if added.outcome != "already":
            print(f"publish: {would}{added.outcome} {added.path.relative_to(target)}"
                  + (f": {added.note}" if added.note else ""))
    if counts["added"] or counts["beside"] or (target / INDEX).exists():
        write_index(target)
    size = ledger.size_bytes(target) if target.exists() else 0
    print(f"publish{' (dry run: nothing written)' if would else ''}: {counts['added']} "
          f"{would}added, {counts['beside']} {would}beside an earlier copy, {counts['already']} "
          f"already in the ledger, {refused} refused; the ledger {'would hold' if would else 'holds'} "
          f"{size / 2**20:.1f} MiB (budget {ledger.SIZE_BUDGET_BYTES / 2**20:.0f} MiB)")
    if size > ledger.SIZE_BUDGET_BYTES:
        print("publish: the ledger is over its size budget", file=sys.stderr)
        return 1
    return 1 if refused else 0
