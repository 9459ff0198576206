"""`python -m bench.ab` (bench/ab.py): one benchmark at two commits, side by side. Its parsing is
checked on what a real benchmark printed (the ledger's bench record), its worktrees on this
repository: made at the commit asked for, removed afterwards."""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

from bench import ab

REPO = Path(__file__).resolve().parents[1]
RECORD = REPO / "ledger" / "bench" / "also" / "1" / "bench-record.json"


def test_rows_are_the_labelled_measurements_of_a_real_output():
    output = json.loads(RECORD.read_text())["bench_vector"]["output"]
    got = ab.rows(output)
    # every measurement line of the cart-table vector section is a row, its number its value
    lines = [line for line in output.splitlines() if line.strip().startswith("vector env, 64")]
    assert len(lines) >= 2
    for line in lines:
        label, value = line.strip().rsplit(" /s", 1)[0].rsplit(None, 1)
        assert got[label.strip() + " [/s]"] == float(value.replace(",", ""))
    assert "raw pyzmq round trip [µs]" in got and "one episode at a time [s]" in got
    # verdict lines (a target met or missed) are not measurements
    assert not any("target" in k for k in got)


def test_compare_takes_medians_and_sets_apart_what_one_side_lacks():
    a = [{"x": 1.0, "y": 10.0}, {"x": 3.0, "y": 10.0}, {"x": 2.0, "y": 10.0}]
    b = [{"x": 4.0, "z": 1.0}, {"x": 4.0, "z": 1.0}, {"x": 6.0, "z": 1.0}]
    table, apart = ab.compare(a, b)
    assert table == [("x", 2.0, 4.0, 2.0)] and apart == ["y", "z"]


def test_a_worktree_holds_the_commit_and_is_removed_afterwards():
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    with ab.worktree(head) as tree:
        assert (tree / "bench" / "ab.py").parent.is_dir()
        got = subprocess.run(["git", "-C", str(tree), "rev-parse", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
        assert got == head
    assert not tree.exists()
    listed = subprocess.run(["git", "-C", str(REPO), "worktree", "list"], capture_output=True,
                            text=True, check=True).stdout
    assert str(tree) not in listed
