"""The independent cross-check (``reproduction.studies.crosscheck``) at smoke scale, and the statistics
it reports (``reproduction.report.stats``).

The smoke run trains SB3 PPO and SAC for 2 episodes of 30 steps on cart-table task 2, over the
wire to an embedded server, then reruns to check that finished runs are reused. It needs the
``crosscheck`` extra (torch, stable-baselines3); without it those tests are skipped. The
statistics and the configuration mapping need neither.
"""
from __future__ import annotations

import importlib.util
import json
import shutil

import numpy as np
import pandas as pd
import pytest

from client.run_dir import CSV_COLUMNS, running_score
from reproduction.core import runs
from reproduction.studies import crosscheck
from reproduction.report.stats import bootstrap_ci, final_score, iqm, iqm_rows, summarize

needs_sb3 = pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None,
                               reason="crosscheck extra not installed")


# ----------------------------------------------------------------------------- statistics

def test_iqm_known_arrays():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == pytest.approx(4.5)      # mean of 3, 4, 5, 6
    assert iqm([8, 1, 7, 2, 6, 3, 5, 4]) == pytest.approx(4.5)      # order does not matter
    assert iqm([1, 2, 3, 100]) == pytest.approx(2.5)                # the outlier is cut
    assert iqm([5.0]) == 5.0
    assert iqm([1, 3]) == pytest.approx(2.0)
    # n = 3: the middle value whole, a quarter of each end: (0.25 + 2 + 2.5) / 1.5
    assert iqm([1, 2, 10]) == pytest.approx(4.75 / 1.5)
    x = np.random.default_rng(3).normal(size=400)                   # n divisible by 4:
    assert iqm(x) == pytest.approx(np.sort(x)[100:300].mean())      # a plain 25 % trimmed mean
    rows = np.random.default_rng(4).normal(size=(7, 5))
    assert iqm_rows(rows) == pytest.approx([iqm(r) for r in rows])
    with pytest.raises(ValueError):
        iqm([])
    with pytest.raises(ValueError):
        iqm([1.0, float("nan")])


def test_bootstrap_ci_known_arrays():
    assert bootstrap_ci([4.0, 4.0, 4.0]) == (4.0, 4.0)
    assert bootstrap_ci([7.0]) == (7.0, 7.0)
    lo, hi = bootstrap_ci([1.0, 2.0, 3.0], np.mean, n=20_000, seed=1)
    assert (lo, hi) == (1.0, 3.0)                   # 1/27 of resamples are all-1s or all-3s
    assert bootstrap_ci([1.0, 2.0, 3.0], seed=5) == bootstrap_ci([1.0, 2.0, 3.0], seed=5)
    # a large normal sample: the mean's percentile CI is close to ±1.96 σ/√n
    x = np.random.default_rng(0).normal(10.0, 2.0, size=2000)
    lo, hi = bootstrap_ci(x, np.mean, n=2000, seed=0)
    half = 1.96 * 2.0 / np.sqrt(x.size)
    assert lo == pytest.approx(x.mean() - half, abs=0.25 * half)
    assert hi == pytest.approx(x.mean() + half, abs=0.25 * half)
    # IQM's vectorised path agrees with calling the statistic per resample
    v = [3.0, 9.0, 1.0, 4.0, 7.0]
    assert bootstrap_ci(v, iqm, n=500, seed=2) == pytest.approx(
        bootstrap_ci(v, lambda a: iqm(a), n=500, seed=2))
    s = summarize([1.0, 2.0, 3.0, 100.0])
    assert (s.point, s.n) == (2.5, 4) and s.low <= s.point <= s.high
    # one final score everywhere: the last 10 % of the episodes, rounded up, at least one
    assert final_score(list(range(20))) == pytest.approx(np.mean([18, 19]))
    assert final_score(list(range(300))) == pytest.approx(np.mean(range(270, 300)))   # PG: 30
    assert final_score(list(range(81))) == pytest.approx(np.mean(range(72, 81)))      # ceil: 9
    assert final_score([5.0, 7.0]) == 7.0


# ----------------------------------------------------------------------------- configuration

def test_budget_and_table1_mapping():
    assert crosscheck.budget("biped", "ddpg") == (80, 300, "ddpg")
    assert crosscheck.budget("biped", "ppo") == (80, 300, "ddpg")     # no PPO of ours there
    assert crosscheck.budget("cart-table-2", "ppo") == (*runs.paper_scale("cart-table-2", "ppo"), "ppo")
    assert crosscheck.budget("cart-table-1", "sac")[2] == "ddpg"
    job = crosscheck.Job("biped", "sac", "table1", 1, 80, 300, "ddpg")
    kw, record = crosscheck.sb3_kwargs(job)
    assert (kw["learning_rate"], kw["gamma"], kw["tau"], kw["batch_size"], kw["buffer_size"]) \
        == (1e-3, 0.9, 0.01, 8, 5000)
    assert kw["policy_kwargs"] == {"net_arch": {"pi": [400], "qf": [200]}}
    assert all("Table 1" in r["source"] for r in record.values())
    kw, _ = crosscheck.sb3_kwargs(crosscheck.Job("cart-table-1", "ppo", "table1", 1, 100, 300, "ppo"))
    assert "tau" not in kw and "buffer_size" not in kw
    assert kw["policy_kwargs"] == {"net_arch": {"pi": [400], "vf": [200]}}
    kw, record = crosscheck.sb3_kwargs(crosscheck.Job("biped", "td3", "defaults", 2, 80, 300, "ddpg"))
    assert kw == {"seed": 2, "device": "cpu", "verbose": 0} and record == {}
    assert len(crosscheck.jobs("paper")) == 4 * 2 * 3 * 3
    subset = crosscheck.jobs("paper", subset=True)
    assert {(j.task, j.algo, j.config) for j in subset} == {
        ("biped", "ddpg", "table1"), ("biped", "td3", "table1"), ("biped", "sac", "table1"),
        ("cart-table-2", "ppo", "defaults"), ("cart-table-2", "sac", "defaults")}
    assert len(crosscheck.jobs("smoke")) == 2


def test_verdicts():
    from reproduction.report.stats import Summary
    lines = {"do-nothing": 100.0, "classical": 300.0}
    good, bad = Summary(250, 240, 260, 3), Summary(150, 140, 160, 3)
    assert "defect of ours" in crosscheck._verdict(good, bad, True, "a", "b", lines)
    assert "clearly better (the values differ)" in crosscheck._verdict(good, bad, False, "a", "b", lines)
    assert "clearly worse" in crosscheck._verdict(bad, good, True, "a", "b", lines)
    near = Summary(165, 161, 170, 3)                       # disjoint, but 15 < 10 % of 200
    assert "no clear difference" in crosscheck._verdict(near, bad, True, "a", "b", lines)
    assert "no clear difference (CIs overlap)" in crosscheck._verdict(
        Summary(155, 145, 165, 3), bad, True, "a", "b", lines)
    assert "neither beats" in crosscheck._verdict(Summary(90, 85, 95, 3), Summary(80, 75, 85, 3),
                                                  True, "a", "b", lines)
    assert "too few runs" in crosscheck._verdict(Summary(1, 1, 1, 1), bad, True, "a", "b", lines)
    # clearly better, but both below doing nothing: two failures, not a defect shown
    failures = crosscheck._verdict(Summary(80, 75, 85, 3), Summary(20, 15, 25, 3), True, "a", "b", lines)
    assert "a difference between two failures" in failures and "defect of ours to find" not in failures


# ----------------------------------------------------------------------------- smoke run

@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("crosscheck")
    assert crosscheck.main(["--scale", "smoke", "--out", str(out)]) == 0
    return out


@needs_sb3
def test_smoke_run_directories(smoke):
    root = crosscheck.crosscheck_root("smoke", smoke)
    specs = crosscheck.specs("smoke")
    assert {s.algo for s in specs} == {"sb3-ppo-defaults", "sb3-sac-defaults"}
    for spec in specs:
        d = runs.run_dir(root, spec.task, spec.algo, spec.seed)
        assert d == smoke / "smoke" / "crosscheck" / "runs" / "cart-table-2" / spec.algo / "seed1"
        manifest = json.loads((d / "run.json").read_text())
        assert manifest["status"] == "complete"
        assert manifest["algorithm"] == spec.algo and manifest["seed"] == 1
        assert manifest["config"] == "defaults" and manifest["library"] == "stable-baselines3"
        assert manifest["budget"]["total_timesteps"] == 60
        assert {"torch", "stable-baselines3", "gymnasium"} <= set(manifest["versions"])
        df = pd.read_csv(d / "episodes.csv")
        assert list(df.columns) == CSV_COLUMNS
        assert len(df) >= 2 and df["steps"].between(1, 30).all()
        assert list(df["episode"]) == list(range(1, len(df) + 1))
        assert manifest["total_steps"] == 60 and df["steps"].sum() <= 60
        rs = None
        for score, got in zip(df["score"], df["running_score"]):
            rs = running_score(rs, score)
            assert got == pytest.approx(rs, abs=1e-5)
        assert df["wall_time_s"].is_monotonic_increasing
        assert df["sim_time_s"].to_numpy() == pytest.approx(0.01 * df["steps"].cumsum(), abs=1e-3)
        assert (df["score"] > 0).all() and (df["score"] <= df["steps"]).all()   # Eq. (23) ≤ 1
    # the figure code's loader reads them as it reads ours
    loaded = runs.load_episodes(root, specs)
    assert set(loaded["algorithm"]) == {"sb3-ppo-defaults", "sb3-sac-defaults"}


@needs_sb3
def test_smoke_report_and_reuse(smoke, capsys):
    text = (smoke / "smoke" / "crosscheck.md").read_text()
    assert "## Task 2" in text
    for label in ("SB3 PPO (defaults)", "SB3 SAC (defaults)", "zero force", "LQR"):
        assert label in text
    run = runs.run_dir(crosscheck.crosscheck_root("smoke", smoke), "cart-table-2",
                       "sb3-sac-defaults", 1)
    finals = final_score(pd.read_csv(run / "episodes.csv")["score"])
    assert f"{finals:.1f} (1 run)" in text
    before = (run / "episodes.csv").read_bytes()
    capsys.readouterr()
    assert crosscheck.main(["--scale", "smoke", "--out", str(smoke)]) == 0
    assert capsys.readouterr().out.count("complete, reused") == 2
    assert (run / "episodes.csv").read_bytes() == before


@needs_sb3
def test_report_from_the_ledger_trains_nothing_and_says_how_much_of_the_grid_is_in(
        smoke, tmp_path, capsys):
    """The grid accumulates in the ledger (issue 26, item 5): published runs are reported from
    it without training, the ledger is only read, and the report counts the runs still missing."""
    from reproduction.__main__ import main as repro
    ledger_dir, out = tmp_path / "ledger", tmp_path / "out"
    assert repro(["publish", "--scale", "smoke", "--out", str(smoke), "--ledger", str(ledger_dir),
                  "--uncommitted-ok"]) == 0
    sac = runs.run_dir(crosscheck.crosscheck_root("smoke", ledger_dir), "cart-table-2",
                       "sb3-sac-defaults", 1)
    shutil.rmtree(sac)                                   # only PPO's piece is published
    before = {p: p.read_bytes() for p in ledger_dir.rglob("*") if p.is_file()}
    capsys.readouterr()
    assert crosscheck.main(["--scale", "smoke", "--from", "ledger", "--ledger", str(ledger_dir),
                            "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "steps ..." not in said                        # no run was started
    assert not (out / "smoke" / "crosscheck" / "runs").exists()
    text = (out / "smoke" / "crosscheck.md").read_text()
    assert "**1 of the 2 SB3 runs of this grid are in**" in text
    assert "| SB3 SAC (defaults) | 0 | not run |" in text and "| SB3 PPO (defaults) | 1 |" in text
    assert {p: p.read_bytes() for p in ledger_dir.rglob("*") if p.is_file()} == before


def test_our_runs_are_each_counted_once():
    """A run is in its figure's group and in the extension's (biped DDPG and MB-MPC): the report
    loads it once, or its episodes and steps would count twice."""
    ours = crosscheck._ours_specs(["biped", "cart-table-2"])
    assert len(ours) == len(set(ours))
    assert {(s.task, s.algo) for s in ours} >= {("biped", "ddpg"), ("biped", "mbmpc")}


def test_a_stop_marks_the_runs_left_running(tmp_path):
    """A spawned worker stopped by its parent never reaches train()'s own handler; the stop path
    marks its run interrupted (so publish and a rerun see it for what it is), and leaves a
    finished run alone."""
    from client import run_dir as rd
    job_list = crosscheck.jobs("smoke")
    assert len(job_list) == 2
    root = crosscheck.crosscheck_root("smoke", tmp_path)
    dirs = [runs.run_dir(root, j.task, j.label, j.seed) for j in job_list]
    for d, status in zip(dirs, ("running", "complete")):
        d.mkdir(parents=True)
        rd.write_json(d / rd.MANIFEST, {"status": status, "message": None, "seed": 1})
    assert crosscheck.mark_interrupted(root, job_list) == [job_list[0].name]
    first, second = (json.loads((d / rd.MANIFEST).read_text()) for d in dirs)
    assert first["status"] == "interrupted" and "rerun starts over" in first["message"]
    assert second["status"] == "complete" and second["message"] is None
    assert crosscheck.mark_interrupted(root, job_list) == []


def test_our_extensions_are_compared_where_the_ledger_has_their_runs():
    """Our SAC (an extension) is set beside SB3's SAC on the biped, whose runs the ledger holds;
    on a task without runs of it, no row of it (an extension not run is no gap of the grid)."""
    if not (runs.LEDGER / "runs" / "biped" / "sac").is_dir():
        pytest.skip("no SAC biped runs in this checkout's ledger")

    def report(task: str) -> str:
        return "\n".join(crosscheck.sections(runs.LEDGER, "paper",
                                             crosscheck.jobs("paper", tasks=[task]), baselines=False))
    biped = report("biped")
    assert "| ours: SAC (extension) | 5 |" in biped
    assert "- SB3 SAC (defaults) vs our SAC (extension) (its own values): " in biped
    if not (runs.LEDGER / "runs" / "cart-table-2" / "sac").is_dir():
        assert "ours: SAC" not in report("cart-table-2")
