"""The evidence ledger (ledger/README.md, issue 26): `publish` checks runs and never overwrites an
entry, `--from ledger` draws a figure from it without training, and the repo's ledger keeps its
promises (every run complete with its lineage, within the size budget).

The runs published here are real: two short DDPG runs of the cart-table task, trained by
``client.train`` against an embedded server.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from client import train
from reproduction.__main__ import main as repro
from reproduction.core import ledger, runs

REPO = Path(__file__).resolve().parent.parent
# One worker for the module (make test: --dist loadgroup), so its two trained runs are made once.
pytestmark = pytest.mark.xdist_group("ledger")


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """A results root with the smoke runs of figure 9's DDPG on both tasks (seed 1)."""
    root = tmp_path_factory.mktemp("results")
    for task in ("cart-table-1", "cart-table-2"):
        d = runs.run_dir(runs.scale_root("smoke", root), task, "ddpg", 1)
        assert train.main(["--algo", "ddpg", "--task", task, "--seed", "1",
                           "--episodes", str(runs.SMOKE_EPISODES),
                           "--max-episode-steps", str(runs.SMOKE_MAX_STEPS),
                           "--out", str(d), "--no-progress"]) == 0
    return root


def _publish(results: Path, target: Path, capsys) -> tuple[int, str]:
    # this checkout may hold uncommitted changes while it is worked on: a scratch ledger
    code = repro(["publish", "--scale", "smoke", "--out", str(results), "--ledger", str(target),
                  "--uncommitted-ok"])
    captured = capsys.readouterr()
    return code, captured.out + captured.err


def test_publish_adds_checked_runs_once_and_never_overwrites(results, tmp_path, capsys):
    work = tmp_path / "results"
    shutil.copytree(results, work)
    target = tmp_path / "ledger"
    code, said = _publish(work, target, capsys)
    assert code == 0, said
    run = runs.run_dir(target / "smoke", "cart-table-1", "ddpg", 1)
    assert sorted(p.name for p in run.iterdir()) == ["episodes.csv", "ledger.json", "run.json"]
    entry = json.loads((run / "ledger.json").read_text())
    assert set(entry["sha256"]) == {"episodes.csv", "run.json"} and entry["published_by"]["machine"]
    assert "machine" in json.loads((run / "run.json").read_text())   # the run's own machine
    assert "2 added" in said and (target / "INDEX.md").exists()
    # the same data again: nothing added
    code, said = _publish(work, target, capsys)
    assert code == 0 and "0 added, 0 beside an earlier copy, 2 already in the ledger" in said
    # the same configuration with other episodes (another machine, say): beside, said, and the
    # first copy untouched
    first = (run / "episodes.csv").read_bytes()
    mine = runs.run_dir(runs.scale_root("smoke", work), "cart-table-1", "ddpg", 1) / "episodes.csv"
    df = pd.read_csv(mine)
    df.loc[df.episode == 2, "score"] += 1.0
    df.to_csv(mine, index=False)
    code, said = _publish(work, target, capsys)
    assert code == 0 and "beside" in said and "from episode 2 on" in said
    assert (run / "episodes.csv").read_bytes() == first
    assert (run / "also" / "1" / "episodes.csv").exists()
    # a run that is not complete is refused, by name and reason, and nothing of it copied
    bad = runs.run_dir(runs.scale_root("smoke", work), "cart-table-2", "ddpg", 1)
    meta = json.loads((bad / "run.json").read_text())
    (bad / "run.json").write_text(json.dumps(dict(meta, status="running")))
    shutil.rmtree(runs.run_dir(target / "smoke", "cart-table-2", "ddpg", 1))
    code, said = _publish(work, target, capsys)
    assert code == 1 and "not smoke/runs/cart-table-2/ddpg/seed1: status 'running'" in said
    assert not runs.run_dir(target / "smoke", "cart-table-2", "ddpg", 1).exists()


def test_a_figure_from_the_ledger_trains_nothing(results, tmp_path, capsys):
    target = tmp_path / "ledger"
    assert _publish(results, target, capsys)[0] == 0
    out = tmp_path / "out"
    code = repro(["figure-9", "--scale", "smoke", "--from", "ledger", "--ledger", str(target),
                  "--out", str(out), "--algos", "ddpg", "--no-progress"])
    said = capsys.readouterr().out
    assert code == 0 and "read from the ledger" in said and "nothing trained" in said
    assert (out / "smoke" / "figure-9-diff.md").exists() and (out / "smoke" / "figure-9.png").exists()
    assert not (out / "smoke" / "runs").exists()          # nothing trained, nothing copied
    assert not (target / "smoke" / "figure-9-diff.md").exists()   # the ledger is only read
    # what the figure drew is the ledger's runs, episode for episode
    drawn = runs.load_episodes(target / "smoke", runs.specs("cart-table", "smoke", ["ddpg"], [1]))
    assert len(drawn) == 2 * runs.SMOKE_EPISODES


def test_the_repos_ledger_keeps_its_promises():
    """Every run in ledger/ passes publish's checks, its files match their recorded hashes, and
    the whole ledger is within its size budget."""
    root = runs.LEDGER
    if not root.is_dir():
        pytest.skip("no ledger in this checkout")
    assert ledger.size_bytes(root) <= ledger.SIZE_BUDGET_BYTES
    manifests = sorted(root.rglob("run.json"))
    assert manifests, "a ledger with no runs"
    for manifest in manifests:
        run = manifest.parent
        assert ledger.run_problems(run) == [], run
        assert not any(run.glob("checkpoint*")), f"{run}: checkpoints do not belong in the ledger"
        entry = json.loads((run / "ledger.json").read_text())
        for name, digest in entry["sha256"].items():
            assert ledger.file_sha256(run / name) == digest, f"{run / name} changed after publish"


def test_the_cart_table_figures_and_the_docs_come_from_the_repos_ledger(tmp_path, capsys):
    """`make figure-9 FROM=ledger` (and 10, 11, 13, 14): from the paper-scale runs in ledger/, in
    seconds, nothing trained, every claim of the five figures judged; and the published blocks
    of the docs are what the ledger gives."""
    if not (runs.LEDGER / "runs" / "cart-table-1").is_dir():
        pytest.skip("no cart-table runs in this checkout's ledger")
    assert repro(["figures-cart-table", "--from", "ledger", "--out", str(tmp_path),
                  "--no-progress"]) == 0
    assert "nothing trained" in capsys.readouterr().out
    assert not (tmp_path / "runs").exists()
    for figure in ("13", "14"):          # piece 2: the biped's ten runs
        assert repro([f"figure-{figure}", "--from", "ledger", "--out", str(tmp_path),
                      "--no-progress"]) == 0
    capsys.readouterr()
    for figure, n in (("9", 36), ("10", 36), ("11", 36), ("13", 10), ("14", 10)):
        text = (tmp_path / f"figure-{figure}-diff.md").read_text()
        assert f"runs under `{runs.LEDGER / 'runs'}`" in text and f"complete runs: {n} of {n}" in text
        assert "Verdict: **" in text and (tmp_path / f"figure-{figure}.png").stat().st_size > 0
    # `make docs` on this checkout would change nothing: every generated block of the README and
    # docs/ is what the ledger gives now (docs --check)
    code = repro(["docs", "--check"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    blocks = (runs.REPO / "docs" / "results.md").read_text().count("<!-- ledger: ")
    assert f"docs/results.md: {blocks} block(s) as the ledger gives" in captured.out


def test_a_stale_block_is_found_and_regenerated(results, tmp_path, capsys):
    """A block whose committed body is not the ledger's is regenerated (and --check would name
    it); the prose around it is left as it is."""
    from reproduction.studies import docs

    target = tmp_path / "ledger"
    assert _publish(results, target, capsys)[0] == 0
    text = ("Prose by hand, 12 runs.\n<!-- ledger: ledger-runs -->\n| stale | table |\n"
            "<!-- /ledger -->\nMore prose.\n")
    new, specs = docs.regenerate(text, target)
    assert specs == ["ledger-runs"] and new != text
    assert new.startswith("Prose by hand, 12 runs.\n") and new.endswith("<!-- /ledger -->\nMore prose.\n")
    assert "| `smoke/runs/cart-table-1` | ddpg | 1 |" in new and "stale" not in new
    assert docs.regenerate(new, target)[0] == new        # regenerating again changes nothing


def test_the_fall_probability_report_from_the_ledger_is_the_report_of_its_sweep(tmp_path, capsys):
    """`make fall-probability FROM=ledger`: the published sweep's report again, nothing
    evaluated, the same text as the report of the sweep itself."""
    from reproduction.studies import fall_probability as fp

    work, target = tmp_path / "results", tmp_path / "ledger"
    assert fp.main(["--scale", "smoke", "--out", str(work), "--no-default-agents"]) == 0
    assert _publish(work, target, capsys)[0] == 0
    out = tmp_path / "again"
    assert fp.main(["--scale", "smoke", "--from", "ledger", "--ledger", str(target),
                    "--out", str(out)]) == 0
    assert "nothing evaluated" in capsys.readouterr().out
    assert ((out / "smoke" / "fall-probability.md").read_text()
            == (work / "smoke" / "fall-probability.md").read_text())
    # the docs' block of the sweep: its table as the report has it, and the claim's verdicts
    from reproduction.studies import docs
    block = docs.generate("fall-probability", target / "smoke")
    assert "| locked | 4 | " in block and block.split("\n")[0] in (work / "smoke" / "fall-probability.md").read_text()
    assert "- **ddpg**: not testable" in block


def test_recheck_finds_equal_runs_equal_and_names_the_first_difference(results, tmp_path, capsys):
    """`make recheck`: a ledger run's first episodes trained again here equal the ledger's; a
    ledger whose episode 2 was made elsewhere (here: edited) is found to differ from episode 2."""
    target = tmp_path / "ledger"
    assert _publish(results, target, capsys)[0] == 0
    args = ["recheck", "--scale", "smoke", "--ledger", str(target), "--out", str(tmp_path / "out"),
            "--runs", "cart-table-1/ddpg/seed1", "biped/sac/seed9", "--episodes", "2"]
    assert repro(args) == 0
    said = capsys.readouterr().out
    assert "| cart-table-1/ddpg/seed1 | 2 | equal |" in said and "| biped/sac/seed9 |" in said
    csv_path = runs.run_dir(target / "smoke", "cart-table-1", "ddpg", 1) / "episodes.csv"
    df = pd.read_csv(csv_path)
    df.loc[df.episode == 2, "steps"] += 1
    df.to_csv(csv_path, index=False)
    assert repro(args) == 1
    assert "| cart-table-1/ddpg/seed1 | 2 | differs | 2 |" in capsys.readouterr().out
    assert (tmp_path / "out" / "smoke" / "recheck.csv").exists()


def test_baseline_episodes_are_merged_by_key_and_never_changed(tmp_path):
    """The baseline cache holds independent rows (one per role, task, ..., episode): a second
    task's rows are added to the ledger's table, a row the ledger holds with another score is
    not changed (the table goes beside)."""
    from reproduction.core import reference

    row = dict(role="do-nothing", task="cart-table-1", engine="pybullet", scene="abc",
               max_episode_steps=300, seed=1, episode=1, policy="zero force", steps=300,
               score=106.9)
    dest, src = tmp_path / "ledger.csv", tmp_path / "new.csv"
    pd.DataFrame([row]).to_csv(dest, index=False)
    pd.DataFrame([row, dict(row, task="biped", score=1777.1)]).to_csv(src, index=False)
    added = ledger.merge_rows(src, dest, reference.KEY)
    assert added.outcome == "added" and "1 rows added to the 1 there" in added.note
    assert sorted(pd.read_csv(dest)["task"]) == ["biped", "cart-table-1"]
    assert ledger.merge_rows(src, dest, reference.KEY).outcome == "already"
    pd.DataFrame([dict(row, score=0.0)]).to_csv(src, index=False)
    clash = ledger.merge_rows(src, dest, reference.KEY)
    assert clash.outcome == "beside" and "differ" in clash.note
    assert pd.read_csv(dest)["score"].tolist() == [106.9, 1777.1]


@pytest.mark.skipif(not __import__("client.cpu_kernels").cpu_kernels.can_pin(),
                    reason="the pinned kernels need an x86-64 CPU with AVX2 and FMA")
def test_recheck_of_a_paper_run_is_equal_pinned_and_differs_with_another_cpus_kernels(
        tmp_path, capsys):
    """The repo's ledger, retrained here: biped DDPG seed 1's first episode (its actor acts
    through numpy from the start) is the ledger's with the pinned kernels, and not with those of
    a CPU without AVX2/FMA, emulated (client/cpu_kernels.py). Both in one process, so the fork
    server is replaced between them; the environment is as before afterwards."""
    import os
    before = {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES",
                                             "DRL_CPU_KERNELS")}
    args = ["recheck", "--out", str(tmp_path), "--runs", "biped/ddpg/seed1", "--episodes", "1"]
    assert repro(args) == 0
    assert "| biped/ddpg/seed1 | 1 | equal |" in capsys.readouterr().out
    assert repro(args + ["--cpu-kernels", "avx"]) == 1
    said = capsys.readouterr().out
    assert "| biped/ddpg/seed1 | 1 | differs | 1 |" in said and "avx (emulated)" in said
    assert {k: os.environ.get(k) for k in before} == before


def test_a_policy_export_acts_as_its_checkpoint_and_keeps_no_training_state(results, tmp_path):
    """The ledger keeps agents as policies (issue 26, item 1): an export of a run's last
    checkpoint acts exactly as the checkpoint does, holds no optimiser slot and no replay
    buffer, is smaller, and is never written over."""
    import numpy as np

    from client.algorithms.common import ReplayBuffer
    from client.run_dir import export_policy, load_agent, policy_state

    run = runs.run_dir(runs.scale_root("smoke", results), "cart-table-1", "ddpg", 1)
    out = tmp_path / "agents" / "cart-table-1" / "ddpg" / "seed1"
    info = export_policy(run, out)
    assert info["algorithm"] == "ddpg" and any("Adam" in n for n in info["dropped"])
    assert "buf" in info["dropped"] and not any("Adam" in n for n in info["kept_variables"])
    size = lambda d: sum(f.stat().st_size for f in d.rglob("*") if f.is_file())   # noqa: E731
    assert size(out) < size((run / "checkpoint").resolve())
    a, b = load_agent(run), load_agent(out)
    try:
        obs = np.random.default_rng(0).normal(size=(8, 5)).astype(np.float32)
        assert all(np.array_equal(a.act(o, explore=False), b.act(o, explore=False)) for o in obs)
    finally:
        a.close()
        b.close()
    with pytest.raises(FileExistsError):
        export_policy(run, out)
    kept = policy_state({"tf": {"pi/w:0": 1, "pi/w/Adam:0": 2, "pi/w/Adam_1:0": 3,
                                "beta1_power:0": 4}, "rng": {"s": 1},
                         "extra": {"buf": ReplayBuffer(4, 1, 1), "episodes": 7}})
    assert kept == {"tf": {"pi/w:0": 1}, "rng": {"s": 1}, "extra": {"episodes": 7}}


def test_recheck_exports_the_agents_of_runs_it_finds_equal_and_publish_keeps_them(
        results, tmp_path, capsys):
    """`recheck --export-agents`: the whole run retrained, found equal to the ledger's, and the
    policy it ended with exported; `publish` adds the export to the ledger, never over another."""
    target, out = tmp_path / "ledger", tmp_path / "out"
    assert _publish(results, target, capsys)[0] == 0
    assert repro(["recheck", "--scale", "smoke", "--ledger", str(target), "--out", str(out),
                  "--runs", "cart-table-1/ddpg/seed1", "--export-agents"]) == 0
    said = capsys.readouterr().out
    assert f"| cart-table-1/ddpg/seed1 | {runs.SMOKE_EPISODES} | equal |" in said
    agent = out / "smoke" / "agents" / "cart-table-1" / "ddpg" / "seed1"
    info = json.loads((agent / "policy.json").read_text())
    assert info["run"]["seed"] == 1        # named by the ledger run it equals, not its scratch copy
    assert info["from_run"] == "ledger/smoke/runs/cart-table-1/ddpg/seed1"
    assert repro(["publish", "--scale", "smoke", "--out", str(out), "--ledger", str(target),
                  "--uncommitted-ok"]) == 0
    kept = target / "smoke" / "agents" / "cart-table-1" / "ddpg" / "seed1"
    assert (kept / "policy.json").read_bytes() == (agent / "policy.json").read_bytes()
    assert (kept / "agent" / "arrays.npz").exists()
    index = (target / "INDEX.md").read_text()
    assert "agents/" not in index                      # an agent is not a run


def test_a_bench_run_is_kept_with_its_machine_and_the_docs_print_the_newest(tmp_path, monkeypatch,
                                                                           capsys):
    """`make bench` keeps each benchmark's output with its machine and load (bench/run_all.py
    --record); `make publish` adds it to the ledger, a later run beside the first; the docs
    block `bench name=...` prints the newest one."""
    import sys

    from bench import run_all
    from reproduction.studies import docs

    (tmp_path / "tinybench.py").write_text("def main():\n    print('ratio 1.25')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    target = tmp_path / "ledger"
    for n, ratio in ((1, "1.25"), (2, "1.50")):
        (tmp_path / "tinybench.py").write_text(f"def main():\n    print('ratio {ratio}')\n")
        sys.modules.pop("tinybench", None)
        out = tmp_path / f"results{n}"
        run_all.run_one("tinybench", out / "bench")
        record = json.loads((out / "bench" / run_all.RECORD).read_text())["tinybench"]
        assert record["machine"]["cores"] and len(record["load_before"]) == 3
        assert record["output"] == f"ratio {ratio}\n"
        assert repro(["publish", "--out", str(out), "--ledger", str(target),
                      "--uncommitted-ok"]) == 0
    block = docs.generate("bench name=tinybench", target)
    assert "ratio 1.50" in block and "ratio 1.25" not in block and "load average" in block
    assert (target / "bench" / "also" / "1" / run_all.RECORD).exists()


def test_fall_thresholds_name_the_momenta_each_strategy_saves():
    """docs' fall-thresholds block: below the first impact a strategy loses every impact is
    saved, above the last it saves none is; a strategy that loses the weakest impact says so."""
    from reproduction.studies.fall_probability import threshold_lines

    def row(strategy, momentum, lost):
        return {"strategy": strategy, "impact_momentum": momentum, "not_saved": lost,
                "ball_mass": momentum / 5, "release_angle_deg": 0.0}
    rows = ([row("locked", m, m > 17.5) for m in (15.0, 17.0, 18.0, 19.0)]
            + [row("ctrl", 15.0, 0), row("ctrl", 17.0, 0), row("ctrl", 18.0, 1), row("ctrl", 19.0, 0)]
            + [row("weak", 15.0, 1), row("weak", 15.0, 0), row("weak", 17.0, 1)]
            + [row("none", 15.0, 1)])
    lines = threshold_lines(rows)
    assert lines[0] == "- **locked**: saves every impact below 18.0 N·s and none above 17.0 N·s (2 of 4 saved)"
    assert lines[1].startswith("- **ctrl**: saves every impact below 18.0 N·s and none above 19.0 N·s")
    assert lines[2].startswith("- **weak**: loses even the weakest impact (15.0 N·s) at least once")
    assert lines[3] == "- **none**: saves none of its 1 impacts (15.0–15.0 N·s)"
    assert lines[4] == "- the largest impact any strategy saves: 19.0 N·s (ctrl, 3.8 kg from 0°)"


def test_a_second_fall_sweep_merges_by_the_run_evaluated_not_its_path(tmp_path):
    """The fall sweep's rows enter by (strategy, run, impact): the same run evaluated from
    another machine's path is already there, another strategy's impacts are added, the same
    impact with another outcome sends the sweep beside. Rows from the ledger's own sweep."""
    import pandas as pd

    from reproduction.studies import fall_probability as fp
    from reproduction.studies.publish import MERGED

    dest, src = tmp_path / "ledger" / "fall-probability.csv", tmp_path / "new.csv"
    dest.parent.mkdir()
    shutil.copy2(runs.LEDGER / "fall-probability.csv", dest)
    before = dest.read_bytes()
    sweep = pd.read_csv(dest)
    first = sweep[sweep.strategy == "ddpg"].head(6)
    assert set(first.checkpoint.map(fp.run_identity)) == {"biped/ddpg/seed1"}
    again = first.assign(checkpoint="/elsewhere/agents/biped/ddpg/seed1")
    sac = first.assign(strategy="sac", checkpoint="/x/runs/biped/sac/seed999")   # a run it lacks
    pd.concat([again, sac]).to_csv(src, index=False)
    added = ledger.merge_rows(src, dest, *MERGED["fall-probability.csv"])
    merged = pd.read_csv(dest)
    assert added.outcome == "added" and len(merged) == len(sweep) + len(sac)
    assert dest.read_bytes().startswith(before)          # the rows there keep their bytes
    ending = b"\r\n" if before.split(b"\n", 1)[0].endswith(b"\r") else b"\n"
    assert dest.read_bytes()[len(before):].count(ending) == len(sac)   # and their line ending
    assert list(merged.columns) == list(sweep.columns)
    assert "/x/runs/biped/sac/seed999" in set(merged.checkpoint)      # kept as written
    assert ledger.merge_rows(src, dest, *MERGED["fall-probability.csv"]).outcome == "already"
    other = again.assign(fallen=1 - again.fallen)
    other.to_csv(src, index=False)
    assert ledger.merge_rows(src, dest, *MERGED["fall-probability.csv"]).outcome == "beside"
    assert len(pd.read_csv(dest)) == len(merged)                       # the ledger's table unchanged


def test_a_transfer_cell_timed_again_is_the_same_cell(tmp_path):
    """A transfer matrix's rows merge by cell and impact: the same episode again with another
    wall time is already there, a new perturbation's cell is added, another outcome goes beside."""
    import pandas as pd

    from reproduction.studies.publish import MERGED

    row = {"strategy": "ddpg", "trained_on": "pybullet", "checkpoint": "ledger/agents/biped/ddpg/seed1",
           "evaluated_on": "mujoco", "perturbation": "nominal", "ball_mass": 2.0,
           "release_angle_deg": 30.0, "fallen": 1, "steps": 120, "cell_wall_s": 40.5}
    dest, src = tmp_path / "ledger" / "transfer.csv", tmp_path / "transfer.csv"
    dest.parent.mkdir()
    pd.DataFrame([row]).to_csv(dest, index=False)
    key = MERGED["transfer.csv"]
    timed = dict(row, checkpoint="/elsewhere/results/agents/biped/ddpg/seed1", cell_wall_s=77.0)
    pd.DataFrame([timed]).to_csv(src, index=False)
    assert ledger.merge_rows(src, dest, *key).outcome == "already"
    pd.DataFrame([timed, dict(timed, perturbation="delay")]).to_csv(src, index=False)
    assert ledger.merge_rows(src, dest, *key).outcome == "added" and len(pd.read_csv(dest)) == 2
    pd.DataFrame([dict(timed, fallen=0)]).to_csv(src, index=False)
    assert ledger.merge_rows(src, dest, *key).outcome == "beside" and len(pd.read_csv(dest)) == 2


def test_a_verdict_map_grows_a_configuration_at_a_time(tmp_path):
    """The verdict map's rows merge by (configuration, claim): the same map again, empty margins
    included, is already there; a new configuration's rows are added."""
    import pandas as pd

    from reproduction.studies.publish import MERGED

    rows = [{"configuration": "default", "claim": "f9-a", "verdict": "reproduced", "margin": 0.5},
            {"configuration": "default", "claim": "f13-b", "verdict": "not testable",
             "margin": float("nan")}]
    dest, src = tmp_path / "ledger" / "verdict-map.csv", tmp_path / "verdict-map.csv"
    dest.parent.mkdir()
    pd.DataFrame(rows).to_csv(dest, index=False)
    pd.DataFrame(rows + [dict(rows[0], configuration="scene=light")]).to_csv(src, index=False)
    key = MERGED["verdict-map.csv"]
    assert ledger.merge_rows(src, dest, *key).outcome == "added" and len(pd.read_csv(dest)) == 3
    assert ledger.merge_rows(src, dest, *key).outcome == "already"


def test_two_files_of_one_folder_go_beside_their_first_copies(tmp_path):
    """Study outputs at the top of the ledger each keep their own copies beside them: a second
    file's other data goes under the same ``also/<k>/`` folder as the first's, never over it."""
    target = tmp_path / "ledger"
    for name in ("recheck.csv", "demo.json"):
        (tmp_path / name).write_text("first\n")
        assert ledger.add_file(tmp_path / name, target / name).outcome == "added"
        (tmp_path / name).write_text("second\n")
        assert ledger.add_file(tmp_path / name, target / name).outcome == "beside"
    assert (target / "also" / "1" / "recheck.csv").read_text() == "second\n"
    assert (target / "also" / "1" / "demo.json").read_text() == "second\n"
    assert (target / "demo.json").read_text() == "first\n"
