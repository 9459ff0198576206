"""`make scene-facts` (reproduction/studies/scene_facts.py): the scenes' physical facts that the
docs argue from, measured on the real engines (the biped over its real server), published into a
ledger, printed from there;
a second measurement goes beside the first and the docs print the newer."""
from __future__ import annotations

import csv
import json
import math

from reproduction.studies import scene_facts
from reproduction.studies.publish import main as publish_main


def test_facts_are_measured_published_and_printed_from_the_ledger(tmp_path, capsys):
    results, ledger = tmp_path / "results", tmp_path / "ledger"
    assert scene_facts.main(["--out", str(results)]) == 0
    with open(results / scene_facts.CSV, newline="") as f:
        value = {(r["fact"], r["engine"], r["condition"]): float(r["value"]) for r in csv.DictReader(f)}
    pb = [v for (fact, engine, _), v in value.items() if engine == "pybullet" and fact.startswith("max")]
    assert len(pb) == 4 and 0 < max(pb) < 1e-3   # test_cart_table_engines' bound; another scheme
    assert value[("held 10 s", "reference", "LQR from 1°")] == 1.0
    limit = value[("force limit", "reference", "the scene")]
    assert value[("largest force", "reference", "LQR from 1°")] <= limit
    assert 0.9 < value[("falls past 15° after", "reference", "no force from 1°")] < 1.3
    impact = scene_facts.IMPACT_CONDITION     # the biped, over its real server (test_biped's bounds)
    assert value[(scene_facts.WEIGHT_FACT, "pybullet", "standing")] < 0.02
    assert value[(scene_facts.COP_FACT, "pybullet", "standing")] < 1e-3
    assert 0 < value[(scene_facts.COP_FACT, "pybullet", impact)] < 1e-2
    assert value[(scene_facts.STEPS_FACT, "pybullet", impact)] > 20
    assert publish_main(["--out", str(results), "--ledger", str(ledger), "--uncommitted-ok"]) == 0
    zmp = scene_facts.docs_lines(ledger, "zmp")
    assert zmp[0].startswith("| engine | standing: sensors' Σ F_z") and zmp[2].startswith("| pybullet | ")
    lines = scene_facts.docs_lines(ledger, "agreement")
    assert lines[0].startswith("Over 1 s from 1°, with no force and with force steps of ±5 N")
    table = [line for line in lines if line.startswith("|")]
    assert table[0].startswith("| engine vs reference") and any(r.startswith("| pybullet | ") for r in table)
    assert table[2].startswith("| reference at 0.1 ms | ")     # the reference's own error first
    sentence = scene_facts.docs_lines(ledger, "balance")[0]
    assert f"{limit:g} N force limit" in sentence and "holds the table" in sentence
    assert "python -m reproduction scene-facts" in scene_facts.docs_lines(ledger, "source")[0]
    # Another measurement (here: the same facts, later, one of them changed) goes beside the
    # first; the docs print the newer one.
    record = json.loads((results / scene_facts.RECORD).read_text())
    record["started_unix"] += 60
    (results / scene_facts.RECORD).write_text(json.dumps(record))
    text = (results / scene_facts.CSV).read_text().replace("LQR from 1°,9.", "LQR from 1°,19.", 1)
    (results / scene_facts.CSV).write_text(text)
    before = sorted(p.relative_to(ledger) for p in ledger.rglob("*"))
    assert publish_main(["--out", str(results), "--ledger", str(ledger), "--uncommitted-ok",
                         "--dry-run"]) == 0        # says what it would do, writes nothing
    assert "would be beside also/1/scene-facts.csv" in capsys.readouterr().out
    assert sorted(p.relative_to(ledger) for p in ledger.rglob("*")) == before
    assert publish_main(["--out", str(results), "--ledger", str(ledger), "--uncommitted-ok"]) == 0
    assert (ledger / "also" / "1" / scene_facts.CSV).exists()
    assert "peak tilt 19." in scene_facts.docs_lines(ledger, "balance")[0]
    assert math.isfinite(value[("peak tilt", "reference", "LQR from 0.5°")])
