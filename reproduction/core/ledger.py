"""The evidence ledger (``ledger/``, ledger/README.md): what an entry is, the checks a run must
pass to enter it, and how an entry is added without ever overwriting one.

The ledger's tree mirrors a results root's (``runs/<task>/<algo>/seed<N>/``, ``engine-<name>/``,
``ablation/...``, study data at the top), so that a command reads it as it reads ``results/``
(``--from ledger``). A run enters as its ``episodes.csv`` and ``run.json`` only (checkpoints and
replay buffers stay behind), with ``ledger.json`` beside them: when and from where it was
published, the machine that published it, and the SHA-256 of each file.

An entry is never overwritten. The same data again is skipped; different data for the same path
(the same configuration rerun on another machine, a study output made again) goes beside the
first, under ``<entry>/also/<k>/``, and the difference is reported: it is itself evidence.
"""
from __future__ import annotations

import csv
import hashlib
import json
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from client.run_dir import EPISODES, MANIFEST, machine, git_commit

ENTRY = "ledger.json"
BESIDE = "also"
# What the ledger promises of every run's run.json.
MANIFEST_FIELDS = ("algorithm", "task", "seed", "episodes", "max_episode_steps", "hyperparameters",
                   "engine", "versions", "git_commit", "status", "episodes_done",
                   "total_wall_time_s")
# Columns of episodes.csv that measure the machine, not the run: not compared.
TIMING_COLUMNS = ("wall_time_s",)
SIZE_BUDGET_BYTES = 50 * 1024 * 1024


def is_run_dir(path: Path) -> bool:
    return (path / MANIFEST).is_file() and (path / EPISODES).is_file()


def record_problems(record: dict[str, Any], fields: tuple[str, ...],
                    uncommitted_ok: bool = False) -> list[str]:
    """What any record entering the ledger must be (a run's ``run.json``, a study's per-run
    record): complete, with every promised field, made from code that is in a commit
    (``uncommitted_ok``: allowed, for a scratch ledger such as a test's)."""
    problems = []
    if record.get("status") != "complete":
        problems.append(f"status {record.get('status')!r}, not complete")
    missing = [k for k in fields if k not in record]
    if missing:
        problems.append("lacks " + ", ".join(missing))
    commit = str(record.get("git_commit") or "")
    if not commit:
        problems.append("no git commit recorded: its code cannot be found")
    elif commit.endswith("+dirty") and not uncommitted_ok:
        problems.append(f"made from uncommitted code ({commit}): its code cannot be found")
    return problems


def run_problems(run: Path, uncommitted_ok: bool = False) -> list[str]:
    """Why the run directory cannot enter the ledger (empty: it can): ``record_problems`` of its
    run.json, or its CSV not holding exactly its episodes."""
    try:
        meta = json.loads((run / MANIFEST).read_text())
    except (OSError, ValueError) as exc:
        return [f"run.json unreadable: {exc}"]
    problems = [f"run.json {p}" if p.startswith("lacks") else p
                for p in record_problems(meta, MANIFEST_FIELDS, uncommitted_ok)]
    try:
        episodes = pd.read_csv(run / EPISODES)
    except (OSError, ValueError) as exc:
        return problems + [f"episodes.csv unreadable: {exc}"]
    done = meta.get("episodes_done")
    if list(episodes.get("episode", [])) != list(range(1, len(episodes) + 1)) or len(episodes) != done:
        problems.append(f"episodes.csv holds {len(episodes)} rows, run.json says {done} episodes")
    return problems


def first_difference(a: Path, b: Path) -> int | None:
    """The first episode at which two runs' episodes.csv differ (every column but the timing
    ones), 0 when their lengths or columns differ, None when they are equal."""
    x, y = pd.read_csv(a), pd.read_csv(b)
    columns = [c for c in x.columns if c not in TIMING_COLUMNS]
    if list(x.columns) != list(y.columns) or len(x) != len(y):
        return 0
    differs = (x[columns] != y[columns]).any(axis=1)
    return int(x.loc[differs, "episode"].iloc[0]) if differs.any() else None


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file, as ledger.json records it."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass(frozen=True)
class Added:
    path: Path          # where it went in the ledger
    outcome: str        # "added", "beside", "already"
    note: str = ""


def _copies(dest: Path) -> list[Path]:
    """The entry at ``dest`` and every copy beside it."""
    beside = sorted((dest / BESIDE).glob("*")) if (dest / BESIDE).is_dir() else []
    return [dest] + beside


def _write_entry(files: list[Path], dest: Path, source: Path, extra: dict[str, Any]) -> None:
    """Copy ``files`` into a fresh ``dest`` (staged, then renamed: never half there)."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{dest.name}.incoming-", dir=dest.parent))
    try:
        for f in files:
            shutil.copy2(f, stage / f.name)
        entry = {"published_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                 "source": str(source), "published_by": {"machine": machine(),
                                                         "git_commit": git_commit()},
                 "sha256": {f.name: file_sha256(stage / f.name) for f in files}, **extra}
        (stage / ENTRY).write_text(json.dumps(entry, indent=1, sort_keys=True) + "\n")
        stage.rename(dest)
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)


def add_run(run: Path, dest: Path) -> Added:
    """The run directory ``run`` into the ledger at ``dest`` (its episodes.csv and run.json):
    added if new, skipped if a copy there has the same episodes, else beside the first copy
    (``also/<k>``) with the first differing episode said. Check ``run_problems`` first."""
    for copy in _copies(dest) if dest.exists() else []:
        if first_difference(copy / EPISODES, run / EPISODES) is None:
            return Added(copy, "already")
    files = [run / EPISODES, run / MANIFEST]
    if not dest.exists():
        _write_entry(files, dest, run, {})
        return Added(dest, "added")
    k = len(_copies(dest))
    where = dest / BESIDE / str(k)
    first = first_difference(dest / EPISODES, run / EPISODES)
    note = ("a different number of episodes" if first == 0 else f"from episode {first} on")
    theirs = json.loads((dest / MANIFEST).read_text()).get("machine", {}).get("cpu", "unknown")
    mine = json.loads((run / MANIFEST).read_text()).get("machine", {}).get("cpu", "unknown")
    _write_entry(files, where, run, {"differs_from_first": note})
    return Added(where, "beside", f"differs from the ledger's first copy {note} "
                                  f"(CPU {theirs} there, {mine} here)")


def add_file(src: Path, dest: Path, same: Callable[[Path, Path], bool] | None = None) -> Added:
    """A study's data file into the ledger at ``dest``: added, already there (the same bytes,
    or what ``same(copy, src)`` calls the same: e.g. a record equal but for its wall times), or
    beside the first (``<dest's folder>/also/<k>/<name>``)."""
    folder = dest.parent
    copies = [dest] + (sorted((folder / BESIDE).glob(f"*/{dest.name}"))
                       if (folder / BESIDE).is_dir() else [])
    digest = file_sha256(src)
    for copy in copies:
        if copy.exists() and (file_sha256(copy) == digest or (same and same(copy, src))):
            return Added(copy, "already")
    if not dest.exists():
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dest)
        return Added(dest, "added")
    k = 1
    while (folder / BESIDE / str(k) / dest.name).exists():
        k += 1
    where = folder / BESIDE / str(k) / dest.name
    where.parent.mkdir(parents=True, exist_ok=True)   # another file may be beside already
    shutil.copy2(src, where)
    return Added(where, "beside", "differs from the ledger's first copy")


def merge_rows(src: Path, dest: Path, key: list[str],
               identity: dict[str, Callable[[str], str]] | None = None,
               ignore: tuple[str, ...] = ()) -> Added:
    """A table whose rows are independent facts keyed by ``key`` (the baseline episodes' cache,
    the fall sweep's impacts) into the ledger's table at ``dest``: rows it lacks are added; a
    row it holds with other values is not changed, and the source table goes beside
    (``add_file``), said. ``identity``: key columns compared through a function (a checkpoint's
    path on the machine that evaluated it -> the run it is), kept as written. ``ignore``: value
    columns a row may differ in and still be the same fact (a wall time)."""
    if not dest.exists():
        return add_file(src, dest)
    theirs, mine = pd.read_csv(dest), pd.read_csv(src)
    if set(theirs.columns) != set(mine.columns):
        added = add_file(src, dest)
        return Added(added.path, added.outcome, "other columns than the ledger's: kept apart")
    identity = identity or {}
    if identity:      # join on the identities; the columns themselves are neither key nor value
        theirs, mine = theirs.copy(), mine.copy()
        for column, of in identity.items():
            for table in (theirs, mine):
                table[f"{column}_identity"] = table[column].fillna("").astype(str).map(of)
        key = [f"{c}_identity" if c in identity else c for c in key]
    joined = mine.merge(theirs.drop(columns=list(identity)), on=key, how="left",
                        suffixes=("", "_ledger"), indicator=True)
    new = mine[(joined["_merge"] == "left_only").to_numpy()]
    both = joined[joined["_merge"] == "both"]
    values = [c for c in mine.columns
              if c not in key and c not in ignore and f"{c}_ledger" in both.columns]
    # (a left join turns the ledger's integer columns to floats: compare in the source's types;
    # an empty cell on both sides, a claim's margin where it is not testable, is the same value)
    clash = any(((both[c] != (theirs_c := both[f"{c}_ledger"].astype(both[c].dtype)))
                 & ~(both[c].isna() & theirs_c.isna())).any() for c in values)
    if clash:
        added = add_file(src, dest)
        return Added(added.path, added.outcome,
                     "some rows differ from the ledger's for the same key: kept apart")
    if new.empty:
        return Added(dest, "already")
    _append_rows(src, dest, [int(i) for i in new.index])
    return Added(dest, "added", f"{len(new)} rows added to the {len(theirs)} there")


def _append_rows(src: Path, dest: Path, rows: list[int]) -> None:
    """Rows ``rows`` (0-based, after the header) of the CSV ``src`` appended to ``dest`` as
    ``src`` wrote them, in ``dest``'s column order and line ending: the rows already there keep
    their bytes (staged, then renamed: never half written)."""
    with open(src, newline="") as f:
        header, *body = list(csv.reader(f))
    raw = dest.read_bytes()
    with open(dest, newline="") as f:
        order = [header.index(c) for c in next(csv.reader(f))]
    ending = "\r\n" if raw.split(b"\n", 1)[0].endswith(b"\r") else "\n"
    stage = dest.with_name(f".{dest.name}.incoming")
    with open(stage, "wb") as f:
        f.write(raw if raw.endswith(b"\n") else raw + ending.encode())
    with open(stage, "a", newline="") as f:
        writer = csv.writer(f, lineterminator=ending)
        writer.writerows([body[i][k] for k in order] for i in rows)
    stage.replace(dest)


def size_bytes(ledger: Path) -> int:
    return sum(p.stat().st_size for p in Path(ledger).rglob("*") if p.is_file())
