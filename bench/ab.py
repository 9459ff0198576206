"""One benchmark at two commits, side by side in one run: is a number that moved the code or the
machine? (the README's speed blocks are of their machine; an old table's are of another)

    python -m bench.ab BASE [--head REV] [--rounds 3] [--bench bench.bench_vector]
                       [--record DIR] [-- ARGS...]

Checks BASE (and ``--head``, default the working tree as it is) out into temporary git
worktrees, then runs ``python -m BENCH ARGS`` in each, alternating A, B, A, B, ... so that the
machine's load hits both alike, with this interpreter and its installed packages (only the
project's own code differs). Every line of a benchmark's output that names a measurement and a
number (``label  12,345 /s ...``) becomes one row: the median over rounds of its first number at
each commit, and their ratio B/A. A row whose label only one side prints is listed apart.
The worktrees are removed afterwards, on success and on failure. ``--record DIR`` keeps what it
printed with its machine and load in ``DIR/bench-record.json`` as ``ab-<benchmark>``, as
``bench.run_all`` keeps a benchmark's (``make publish`` adds it to the ledger; the docs print
it with ``<!-- ledger: bench name=ab-bench_vector -->``).
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Iterator

from reproduction.core import provenance

REPO = Path(__file__).resolve().parents[1]
# "  label text   12,345.6 /s ..." -> ("label text", 12345.6): the label is what precedes the
# first number that stands alone (not part of a word such as "64 instances" inside the label:
# such numbers are kept in the label when text follows them before the value's gap)
ROW = re.compile(r"^\s*(?P<label>\S.*?\S)\s{2,}(?P<value>[-+]?\d[\d,]*(?:\.\d+)?)\b"
                 r"(?:\s?(?P<unit>(?:/|[^\W\d])\S*))?")


def rows(output: str) -> dict[str, float]:
    """The first number after each labelled line's gap, by label with the number's unit when
    one follows it (``label [/s]``; the last line wins)."""
    out = {}
    for line in output.splitlines():
        m = ROW.match(line)
        if m:
            key = m["label"] + (f" [{m['unit']}]" if m["unit"] else "")
            out[key] = float(m["value"].replace(",", ""))
    return out


@contextlib.contextmanager
def worktree(rev: str) -> Iterator[Path]:
    """A detached checkout of ``rev`` in a temporary directory, removed afterwards."""
    where = Path(tempfile.mkdtemp(prefix="bench-ab-"))
    tree = where / "tree"
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "-q", str(tree), rev],
                   check=True, capture_output=True, text=True)
    try:
        yield tree
    finally:
        subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)],
                       capture_output=True, text=True)
        shutil.rmtree(where, ignore_errors=True)


def run_bench(tree: Path, bench: str, args: list[str], timeout_s: float) -> str:
    """``python -m bench`` with ``tree``'s code first on the path; its output (an error names
    the tree and the tail of what it printed)."""
    env_path = str(tree)
    proc = subprocess.run([sys.executable, "-m", bench, *args], cwd=tree, capture_output=True,
                          text=True, timeout=timeout_s,
                          env={**os.environ, "PYTHONPATH": env_path})
    if proc.returncode != 0:
        raise RuntimeError(f"{bench} at {tree} exited {proc.returncode}:\n{proc.stderr[-2000:]}")
    return proc.stdout


def compare(a: list[dict[str, float]], b: list[dict[str, float]]) -> tuple[list[tuple], list[str]]:
    """(label, median A, median B, B/A) for every label both sides print in every round, in A's
    order; and the labels only one side prints."""
    common = [k for k in a[0] if all(k in r for r in a + b)]
    table = []
    for k in common:
        ma, mb = statistics.median(r[k] for r in a), statistics.median(r[k] for r in b)
        table.append((k, ma, mb, mb / ma if ma else float("nan")))
    seen = {k for r in a + b for k in r}
    return table, sorted(seen - set(common))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[:argv.index("--")] if "--" in argv else argv
    p = argparse.ArgumentParser(prog="python -m bench.ab", description=__doc__.split("\n")[0])
    p.add_argument("base", help="the commit to compare with (A)")
    p.add_argument("--head", default=None, help="the other commit (B; default: this working tree)")
    p.add_argument("--bench", default="bench.bench_vector", help="the benchmark module")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--timeout", type=float, default=900.0, help="seconds per benchmark run")
    p.add_argument("--record", type=Path, metavar="DIR", help="keep the output and its machine "
                   "in DIR/bench-record.json (e.g. results/bench, for make publish)")
    args = p.parse_args(argv)
    if args.rounds < 1:
        p.error("--rounds must be at least 1")
    measurement = provenance.Measurement("python -m bench.ab " + " ".join(
        sys.argv[1:] if argv is None else argv))
    with contextlib.ExitStack() as stack:
        tree_a = stack.enter_context(worktree(args.base))
        tree_b = REPO if args.head is None else stack.enter_context(worktree(args.head))
        out_a, out_b = [], []
        for k in range(args.rounds):
            for tree, out in ((tree_a, out_a), (tree_b, out_b)):
                out.append(rows(run_bench(tree, args.bench, extra, args.timeout)))
            print(f"round {k + 1}/{args.rounds} done", file=sys.stderr)
    table, apart = compare(out_a, out_b)
    head = args.head or "the working tree"
    lines = [f"== {args.bench} {' '.join(extra)}: A = {args.base}, B = {head}; medians of "
             f"{args.rounds} interleaved rounds (A first in each) =="]
    width = max((len(k) for k, *_ in table), default=10)
    lines += [f"  {k:<{width}}  A {_number(ma):>10}  B {_number(mb):>10}  B/A {ratio:5.2f}"
              for k, ma, mb, ratio in table]
    if apart:
        lines.append("  printed by one side only: " + "; ".join(apart))
    print("\n".join(lines))
    if args.record is not None:
        args.record.mkdir(parents=True, exist_ok=True)
        path = args.record / "bench-record.json"
        kept = json.loads(path.read_text()) if path.exists() else {}
        kept[f"ab-{args.bench.rsplit('.', 1)[-1]}"] = {**measurement.record(),
                                                       "output": "\n".join(lines) + "\n"}
        path.write_text(json.dumps(kept, indent=1, sort_keys=True) + "\n")
    return 0


def _number(x: float) -> str:
    """Thousands with separators, smaller values to four significant digits."""
    return f"{x:,.0f}" if abs(x) >= 1000 else f"{x:.4g}"


if __name__ == "__main__":
    sys.exit(main())
