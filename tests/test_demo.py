"""`make demo` (reproduction/studies/demo.py): the cart-table balanced with no force and with the
LQR through a real embedded server, and what it printed kept with its machine, published into a
ledger and printed from there by the README's generated block."""
from __future__ import annotations

import json

from reproduction.studies import demo
from reproduction.studies.publish import main as publish_main


def test_demo_balances_keeps_its_output_and_the_docs_print_it_from_the_ledger(tmp_path, capsys):
    results, ledger = tmp_path / "results", tmp_path / "ledger"
    assert demo.main(["--out", str(results), "--max-seconds", "5"]) == 0
    printed = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in printed.splitlines()
            if line.startswith(("no force", "LQR"))}
    assert not rows["no"][2].endswith("+") and float(rows["no"][2]) < 5     # falls by itself
    assert rows["LQR"][3] == "5.00+"                                       # the LQR holds it
    record = json.loads((results / demo.RECORD).read_text())
    assert record["output"].strip() == printed.strip() and record["machine"]["cpu"]
    assert publish_main(["--out", str(results), "--ledger", str(ledger), "--uncommitted-ok"]) == 0
    lines = demo.docs_lines(ledger)
    assert lines[0].startswith("Measured ") and "python -m reproduction demo" in lines[0]
    table = lines[lines.index("```") + 1:-1]
    assert [line for line in printed.splitlines() if line.startswith(("no force", "LQR"))] == [
        line for line in table if line.startswith(("no force", "LQR"))]
