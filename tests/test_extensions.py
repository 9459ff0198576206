"""The extensions beyond the paper (issue 14): the ablation path (variant hyperparameter
directories, env options, reports), the extension figure and its report, SAC in the fall
probability. Runs are SCALE=smoke over real embedded servers: they exercise the path, not the
numbers (those are in docs/extensions.md, with the commands that made them)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from client import hparams
from reproduction.core import runs
from reproduction.studies import ablation

REPO = Path(__file__).resolve().parents[1]


def _run(args: list[str], timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout)


def test_a_variant_naming_a_value_the_file_cannot_take_fails_before_any_run(tmp_path):
    bad = ablation.Variant("typo", {"gama": 0.99}, "a typo")
    with pytest.raises(ValueError, match=r"ddpg has no value 'gama'; it takes .*gamma"):
        ablation.write_hyperparams(tmp_path, "ddpg-biped", bad)
    assert not (tmp_path / "ablation" / "ddpg-biped" / "typo" / "runs").exists()
    out = _run(["-m", "reproduction", "ablation", "ddpg-biped", "--variants", "nope",
                "--out", str(tmp_path)], timeout=60)
    assert out.returncode == 2 and "unknown variant(s) nope" in out.stderr
    assert "table1" in out.stderr


def test_variant_files_carry_the_change_and_its_reason(tmp_path):
    v = next(v for v in ablation.STUDIES["ddpg-biped"].variants if v.name == "critic-l2")
    d = ablation.write_hyperparams(tmp_path, "ddpg-biped", v)
    hp = hparams.load("biped", "ddpg", d)
    shipped = hparams.load("biped", "ddpg")
    assert hp.params["critic_l2"] == 0.01 and "critic_l2" not in shipped.params
    assert hp.sources["params.critic_l2"].startswith("assumption: ablation ddpg-biped/critic-l2")
    assert {k: v for k, v in hp.params.items() if k != "critic_l2"} == shipped.params


def test_ablation_smoke_trains_variants_and_reports_the_saturation_probe(tmp_path):
    out = _run(["-m", "reproduction", "ablation", "ddpg-biped", "--scale", "smoke", "--variants",
                "table1,critic-l2", "--out", str(tmp_path), "--no-progress"])
    assert out.returncode == 0, out.stderr[-3000:]
    md = (tmp_path / "smoke" / "ablation-ddpg-biped.md").read_text()
    assert "| table1 | none |" in md and "| critic-l2 | critic_l2 = 0.01 |" in md
    table = pd.read_csv(tmp_path / "smoke" / "ablation-ddpg-biped.csv")
    assert set(table["variant"]) == {"table1", "critic-l2"}
    assert table["probe_steps"].between(1, 300).all()
    assert table["probe_saturated"].between(0.0, 1.0).all()
    # the docs' table is drawn again from the CSV alone (what the ledger keeps), row for row
    from reproduction.studies import ablation
    drawn = ablation.docs_lines(tmp_path / "smoke", "ddpg-biped")
    assert drawn[0].startswith("2 of the study's ")
    assert [l for l in drawn if l.startswith("|")] == [l for l in md.splitlines() if l.startswith("|")]
    run = json.loads((tmp_path / "ablation" / "ddpg-biped" / "critic-l2" / "smoke" / "runs" /
                      "biped" / "ddpg" / "seed1" / "run.json").read_text())
    assert run["hyperparameters"]["params"]["critic_l2"]["value"] == 0.01
    assert "ablation" in run["hyperparameter_file"]


def test_env_options_reach_the_trainer_and_a_change_of_them_makes_a_run_stale(tmp_path):
    out = _run(["-m", "reproduction", "ablation", "sac-biped", "--scale", "smoke", "--variants",
                "random-impacts", "--out", str(tmp_path), "--no-progress"])
    assert out.returncode == 0, out.stderr[-3000:]
    d = tmp_path / "ablation" / "sac-biped" / "random-impacts" / "smoke" / "runs" / "biped" / "sac" / "seed1"
    run = json.loads((d / "run.json").read_text())
    assert run["env_options"] == {"ball_mass_range": [3.2, 4.7], "release_angle_range": [0.0, 30.0]}
    from reproduction.execute.pipeline import params_changed
    spec = runs.RunSpec("biped", "sac", 1, runs.SMOKE_EPISODES, runs.SMOKE_MAX_STEPS,
                        str(d.parents[5] / "hyperparams"),
                        ("ball_mass_range=[3.2, 4.7]", "release_angle_range=[0.0, 30.0]"))
    assert not params_changed(run, spec)
    assert params_changed(run, runs.RunSpec(*list(spec.__dict__.values())[:6], ()))


def test_extension_figure_draws_sac_beside_ddpg_with_a_report_not_a_diff(tmp_path):
    out = _run(["-m", "reproduction", "figure-9-extended", "--scale", "smoke", "--seeds", "1",
                "--engine", "reference", "--out", str(tmp_path), "--no-progress"])
    assert out.returncode == 0, out.stderr[-3000:]
    smoke = runs.scale_root("smoke", tmp_path, "reference")   # runs of another engine: own tree
    assert (smoke / "figure-9-extended.png").stat().st_size > 10_000
    md = (smoke / "figure-9-extended.md").read_text()
    assert "extension beyond the paper" in md and "| SAC (extension) |" in md and "| DDPG |" in md
    assert not (smoke / "figure-9-extended-diff.md").exists()
    curves = pd.read_csv(smoke / "figure-9-extended.csv")
    assert set(curves["algorithm"]) == {"ddpg", "sac"}
    assert set(curves["task"]) == {"cart-table-1", "cart-table-2"}


def test_the_paper_figures_never_include_the_extension():
    for group in ("cart-table", "biped"):
        assert "sac" not in runs.group_algos(group)
        assert all(s.algo != "sac" for s in runs.specs(group, "smoke"))
    assert "sac" in runs.group_algos("biped-extended")
