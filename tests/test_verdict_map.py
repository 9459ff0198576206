"""The verdict map (reproduction.studies.verdict_map, paper_figures/unknowns.yaml): configurations from
the file, runs shared where a setting does not touch them, bad axes and values refused before any
run, and `--scale smoke` end to end with the real pipeline, server and diff (as `make verdict-map
SCALE=smoke` does in CI)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from reproduction.core import runs

from reproduction.report import diff
from reproduction.studies import verdict_map as vm

REPO = Path(__file__).resolve().parents[1]


def test_configurations_are_the_default_each_value_alone_and_the_combinations():
    _, axes, doc = vm.load_axes()
    names = [c.name for c in vm.configurations()]
    assert names[0] == "default"
    singles = {f"{a}={v}" for a, values in axes.items() for v, s in values.items() if not s.is_default}
    assert singles <= set(names)
    assert not any(s.is_default and f"{a}={v}" in names for a, values in axes.items()
                   for v, s in values.items())
    combos = {"+".join(f"{a}={v}" for a, v in c["settings"].items()) for c in doc["combinations"]}
    assert combos <= set(names)
    kinds = {c.name: c.kind for c in vm.configurations()}
    assert kinds["default"] == "default" and kinds["scene=light"] == "unknown"
    assert kinds["ddpg_critic_l2=0.01"] == "deviation"
    assert vm.readings(vm.configurations(names=["zmp_unit=cm"])[0])["zmp_unit"] == "cm"
    smoke = vm.configurations(smoke=True)
    assert len(smoke) >= 3 and {c.family for c in smoke} >= {None, "cart_table", "biped"}


@pytest.mark.parametrize("name,text", [
    ("scene=heavy", "axis scene has no value 'heavy' (values: balanceable, between, light)"),
    ("colour=red", "unknown axis 'colour'"),
    ("scene=light+zmp_unit=cm", "mixes task families"),
])
def test_a_configuration_the_file_cannot_take_is_named(name, text):
    with pytest.raises(vm.MapError, match=text.replace("(", r"\(").replace(")", r"\)")):
        vm.configurations(names=[name])


def test_runs_are_shared_where_a_setting_does_not_touch_them(tmp_path):
    families, _, _ = vm.load_axes()
    default = {(p.spec.task, p.spec.algo): p for p in
               vm.plan(vm.configurations(names=["default"])[0], families, tmp_path, "paper", [1])}
    assert {p.root for p in default.values()} == {tmp_path}      # the figures' own runs
    mpc = vm.plan(vm.configurations(names=["mpc_planning=20x200"])[0], families, tmp_path, "paper", [1])
    moved = {p.spec.algo for p in mpc if p.root != tmp_path}
    assert moved == {"mbmpc"}
    for p in mpc:
        if p.spec.algo == "mbmpc":
            assert yaml.safe_load((Path(p.spec.hyperparams) / "cart_table" / "mbmpc.yaml")
                                  .read_text())["params"]["horizon"]["value"] == 20
        else:
            assert p.spec == default[(p.spec.task, p.spec.algo)].spec
    # gamma 0.9 is already MC-based AC's and PPO's value: only the others rerun
    g = vm.plan(vm.configurations(names=["gamma=0.9"])[0], families, tmp_path, "paper", [1])
    assert {p.spec.algo for p in g if p.root != tmp_path} == {"pg", "ac_td", "ddpg"}
    # an env setting moves every run of its family, with the option on the command line
    light = vm.plan(vm.configurations(names=["scene=light"])[0], families, tmp_path, "paper", [1])
    assert all(p.root == tmp_path / "verdict-map" / "scene=light" for p in light)
    assert all(p.spec.env_options == ('scene_params={"table_mass": 0.1, "top_length": 1.0}',)
               for p in light)
    x3 = vm.plan(vm.configurations(names=["episodes=x3"])[0], families, tmp_path, "paper", [1])
    assert {p.spec.algo: p.spec.episodes for p in x3} == {
        a: 3 * default[("cart-table-1", a)].spec.episodes for a in {p.spec.algo for p in x3}}


def test_the_physics_axis_moves_every_family_onto_the_profiles_runs(tmp_path):
    """physics=vrep (issue 27) is an axis of the servers: every run of both families takes the
    profile and lives where `make figure-N PHYSICS=vrep` puts its runs, so the two share them;
    combined with a family's setting it stays within that family."""
    families, _, _ = vm.load_axes()
    config = vm.configurations(names=["physics=vrep"])[0]
    assert config.family is None and config.kind == "unknown"
    planned = vm.plan(config, families, tmp_path, "paper", [1])
    assert {p.spec.family for p in planned} == {"cart_table", "biped"}
    assert {p.spec.physics for p in planned} == {"vrep"}
    assert {p.root for p in planned} == {runs.scale_root("paper", tmp_path, physics="vrep")}
    assert {p.spec for p in planned} == set(
        runs.specs("cart-table", "paper", seeds=[1], physics="vrep")
        + runs.specs("biped", "paper", seeds=[1], physics="vrep"))
    both = vm.plan(vm.configurations(names=["physics=vrep+scene=light"])[0], families, tmp_path,
                   "paper", [1])
    assert {p.spec.family for p in both} == {"cart_table"}
    assert {p.root for p in both} == {tmp_path / "verdict-map" / "scene=light" / "physics-vrep"}


def _map(*args: str, root: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "reproduction", "verdict-map", "--out", str(root),
                           "--no-progress", *args], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=timeout)


def test_a_value_the_scene_refuses_fails_before_any_run(tmp_path):
    doc = yaml.safe_load(vm.UNKNOWNS.read_text())
    scene = next(a for a in doc["axes"] if a["id"] == "scene")
    scene["values"]["bad"] = {"env": {"scene_params": {"table_colour": 1.0}}, "why": "a test"}
    unknowns = tmp_path / "unknowns.yaml"
    unknowns.write_text(yaml.safe_dump(doc, sort_keys=False))
    out = _map("--unknowns", str(unknowns), "--configs", "default,scene=bad", "--scale", "smoke",
               root=tmp_path / "r", timeout=120)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "configuration scene=bad" in out.stderr and "unknown parameter 'table_colour'" in out.stderr
    assert not (tmp_path / "r" / "smoke" / "runs").exists()         # nothing ran


def test_smoke_map_end_to_end(smoke_cart_table_pipeline):
    # on the session's finished smoke runs: the default configuration's runs (cart-table, and
    # the biped's seed 1) are reused from there (the default is the figures' own runs), the rest
    # are made
    tmp_path = smoke_cart_table_pipeline["base"]
    out = _map("--scale", "smoke", root=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "estimated" in out.stdout and "distinct runs" in out.stdout
    assert re.search(r"reusing 14 finished run", out.stdout), out.stdout[-2000:]
    root = tmp_path / "smoke"
    md = (root / "verdict-map.md").read_text()
    assert (root / "verdict-map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = pd.read_csv(root / "verdict-map.csv")
    configs = [c.name for c in vm.configurations(smoke=True)]
    assert set(table.configuration) == set(configs) and len(configs) >= 3
    assert set(table.verdict) <= set(diff.VERDICTS)
    for figure in (9, 10, 13):
        claims = {c["id"] for c in diff.load_claims(str(figure))["claims"]
                  if c["rule"]["kind"] not in vm.PROTOCOL_RULES}
        assert claims <= set(table[table.configuration == "default"].claim), figure
        assert all(c in md for c in claims)
    # the centimetre reading makes the unit-dependent claim comparable (decided on the runs)
    cell = table[(table.claim == "f13-mpc-first-episode-negative")].set_index("configuration").verdict
    assert cell["default"] == "not comparable" and cell["zmp_unit=cm"] != "not comparable"
    learn = pd.read_csv(root / "verdict-map-learnability.csv")
    assert set(learn.configuration) == {"default", "scene=light"}
    assert set(learn.task) == {"cart-table-1", "cart-table-2"}
    # the light table was really made light: its LQR (designed for it) does worse on task 1
    lqr = learn.set_index(["configuration", "task"]).lqr
    assert lqr[("scene=light", "cart-table-1")] < lqr[("default", "cart-table-1")] - 10
    light = runs.run_dir(tmp_path / "verdict-map" / "scene=light" / "smoke", "cart-table-1", "pg", 1)
    assert (light / "run.json").exists()
    # the docs' block reads the same tables back, saying how much of the whole map they hold
    said = vm.docs_lines(root)
    assert said[0].startswith(f"- {len(configs)} of the {len(vm.configurations())} configurations")
    assert "#### What flips a verdict" in said and any(c in "\n".join(said) for c in claims)
    summary = vm.docs_lines(root, "summary")[0]   # the README's paragraph, from the same tables
    assert summary.startswith(f"Over the {len(configs)} configurations the ledger holds")
    assert f"of the {table.claim.nunique()} claims keep one verdict" in summary
    assert "Where the LQR beats zero force (" in summary
    # what each configuration's own runs cost, from their run.json (the default's are shared)
    budget = vm.budget_lines(tmp_path, vm.configurations(smoke=True),
                             table.groupby("configuration")["runs"].max(), scale="smoke")
    cost = {r.split(" | ")[0].strip("| `"): r.split(" | ") for r in budget if r.startswith("| `")}
    assert cost["default"][2] == "0" and cost["scene=light"][2] == str(len(runs.group_algos("cart-table")) * 2)
    # read from its runs' records ("–" where none is): smoke runs may train in under 3 s, "0.0" min
    assert cost["scene=light"][3] != "–" and float(cost["scene=light"][3]) >= 0
    assert cost["default"][3] == "–" and budget[-1].startswith("In all ")
    # a second call reuses every run
    again = _map("--scale", "smoke", "--configs", ",".join(configs), root=tmp_path, timeout=300)
    assert again.returncode == 0 and "(0 to make)" in again.stdout, again.stdout[-2000:]
