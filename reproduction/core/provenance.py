"""Where a study's or a benchmark's measurement came from: the one record every measured data file
of the ledger carries beside it (``<name>.json``), and the one sentence the docs print from it.

A record holds when the measurement started, how long it took, the load average before and
after (a 2-core VM shared with other jobs: the load is part of the number), the machine
(``client.run_dir.machine``: CPU model and numpy kernels), the code's commit and the command.
``bench.run_all`` keeps the same fields per benchmark, with what it printed.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

from client.run_dir import git_commit, machine


class Measurement:
    """Started when made; ``record()`` when the measurement is done. The commit is read when it
    starts: the code that measured is the code this process loaded, even if the checkout moves
    on (a `git pull` in the clone) while a long measurement runs."""

    def __init__(self, command: str) -> None:
        self.command = command
        self.started, self.t0, self.load_before = time.time(), time.monotonic(), os.getloadavg()
        self.git_commit = git_commit()

    def record(self) -> dict[str, Any]:
        return {"started": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(self.started)),
                "started_unix": round(self.started, 3),
                "wall_s": round(time.monotonic() - self.t0, 1),
                "load_before": [round(x, 2) for x in self.load_before],
                "load_after": [round(x, 2) for x in os.getloadavg()],
                "machine": machine(), "git_commit": self.git_commit, "command": self.command}

    def write(self, path: Path) -> dict[str, Any]:
        """The record, written as JSON to ``path`` (and returned)."""
        record = self.record()
        path.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
        return record


def machine_label(machine: dict[str, Any] | None, missing: str = "?") -> str:
    """The CPU a record names: its family/model/stepping when recorded, else its brand."""
    machine = machine or {}
    return str(machine.get("cpu_id") or machine.get("cpu") or missing)


def sentence(record: dict[str, Any], end: str = ".") -> str:
    """"Measured <when> by `<command>` at commit <c>, on <CPU> (<n> cores), load average <a>
    before and <b> after, in <s> s" + ``end``."""
    m = record["machine"]
    return (f"Measured {record['started'][:16].replace('T', ' ')} by `{record['command']}` at "
            f"commit {str(record['git_commit'])[:7]}, on {machine_label(m)} "
            f"({m['cores']} cores), load average {record['load_before'][0]:.1f} before and "
            f"{record['load_after'][0]:.1f} after, in {record['wall_s']:.0f} s{end}")


def sentence_of(path: Path, missing: str) -> str:
    """``sentence`` of the record at ``path``, or ``missing`` when there is none."""
    return sentence(json.loads(path.read_text())) if path.exists() else missing
