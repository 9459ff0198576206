"""``make bench``: every benchmark, each printing side-by-side ratios measured in this run.

    python -m bench.run_all [--only NAME ...] [--record DIR]

``--record DIR`` (``make bench`` gives ``results/bench``) also keeps, in ``DIR/bench-record.json``,
per benchmark: what it printed, when it ran and how long, the machine (``client.run_dir.machine``:
CPU model and kernels) and its load average before and after, the code's commit and the command. ``make publish`` adds both to the evidence ledger,
whose docs blocks (``<!-- ledger: bench name=... -->``) print them with their machine.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import sys
from pathlib import Path

from reproduction.core import provenance

BENCHES = ["bench.bench_startup", "bench.bench_forkserver", "bench.bench_session_run",
           "bench.bench_checkpoint",
           "bench.bench_protocol", "bench.bench_vector", "bench.bench_train", "bench.bench_biped",
           "bench.bench_vision", "bench.bench_ray", "bench.bench_engines",
           "bench.bench_physics_profile"]
RECORD = "bench-record.json"


class _Tee(io.TextIOBase):
    """Writes to the terminal and keeps a copy."""

    def __init__(self, out: io.TextIOBase) -> None:
        self.out, self.kept = out, io.StringIO()

    def write(self, text: str) -> int:
        self.kept.write(text)
        return self.out.write(text)

    def flush(self) -> None:
        self.out.flush()


def run_one(name: str, record: Path | None) -> None:
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        print(f"\n== {name}: not available ({exc}) ==")
        return
    tee = _Tee(sys.stdout)
    measurement = provenance.Measurement(f"python -m {name}")
    argv, sys.argv = sys.argv, [name]        # each benchmark with its own defaults
    try:
        with contextlib.redirect_stdout(tee):
            module.main()
    finally:
        sys.argv = argv
    if record is None:
        return
    short = name.rsplit(".", 1)[-1]
    record.mkdir(parents=True, exist_ok=True)
    path = record / RECORD
    runs = json.loads(path.read_text()) if path.exists() else {}
    runs[short] = {**measurement.record(), "output": tee.kept.getvalue()}
    path.write_text(json.dumps(runs, indent=1, sort_keys=True) + "\n")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.run_all", description=__doc__.split("\n")[0])
    p.add_argument("--only", nargs="+", metavar="NAME", help="these benchmarks (e.g. "
                   "bench_physics_profile), not all")
    p.add_argument("--record", type=Path, metavar="DIR", help="keep each output and its machine "
                   "in DIR (make bench: results/bench), for make publish")
    args = p.parse_args(argv)
    chosen = [b for b in BENCHES if not args.only or b.rsplit(".", 1)[-1] in args.only]
    if args.only and len(chosen) != len(args.only):
        known = ", ".join(b.rsplit(".", 1)[-1] for b in BENCHES)
        print(f"bench: unknown benchmark in {args.only}; known: {known}", file=sys.stderr)
        return 2
    for name in chosen:
        run_one(name, args.record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
