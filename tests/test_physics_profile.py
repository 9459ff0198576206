"""``sim-server --physics-profile`` (issue 27; docs/engines.md, Physics profiles) over real server
processes and ZeroMQ: the step the official client reads back, the project profile's physics
unchanged bit for bit, V-REP's settings reaching the multi-instance scenes, the standing biped's
2 % weight test under them, the refusals (engines, trainer). Nothing here trains.

The project profile's trajectories (tests/physics_profile_baseline.json, float.hex) were recorded
with the functions below from the commit before the profiles existed: a fixed action sequence on
the cart-table (1 and 3 instances) and on the struck biped (1 and 2 instances).
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from client.transport import RemoteApiClient, SimServerProcess

BASELINE = Path(__file__).with_name("physics_profile_baseline.json")
G = 9.81


def _call(sim, name, *args):
    return sim.callScriptFunction(name, sim.scripttype_childscript, *args)


def _server(scene: str, profile: str | None, instances: int = 1) -> SimServerProcess:
    extra = ["--instances", str(instances)] if instances > 1 else None
    return SimServerProcess(scene=scene, engine="pybullet", extra_args=extra,
                            physics_profile=profile)


def cart_table_trajectory(profile: str | None, instances: int = 1) -> list[list[float]]:
    """40 passes from θ0 = 0.02 rad under forces 5 sin(0.3 k) N: the state after each (every
    instance's, packed, with several)."""
    with _server("cart_table", profile, instances) as srv:
        client = RemoteApiClient(srv.address, timeout_s=10.0)
        try:
            sim = client.require("sim")
            sim.stopSimulation()
            sim.setJointPosition(sim.getObject("/pivot"), 0.02)
            sim.setStepping(True)
            sim.startSimulation()
            rows = []
            for k in range(40):
                f = 5.0 * math.sin(0.3 * k)
                if instances > 1:
                    out = _call(sim, "envStepBatch@Table", np.full(instances, f).tobytes())
                    rows.append(np.frombuffer(out, "<f8").tolist())
                else:
                    rows.append(list(_call(sim, "envStep@Table", f)))
            sim.stopSimulation()
            return rows
        finally:
            client.close()


def biped_trajectory(profile: str | None, instances: int = 1) -> list[list[float]]:
    """The default ball's hit, then 25 passes of waist velocity 2 sin(0.4 k) rad/s: the
    observation row (biped_instances.OBS_FIELDS) after each (every instance's with several)."""
    with _server("biped", profile, instances) as srv:
        client = RemoteApiClient(srv.address, timeout_s=20.0)
        try:
            sim = client.require("sim")
            sim.stopSimulation()
            sim.setStepping(True)
            sim.startSimulation()
            if instances > 1:
                _call(sim, "envResetBatch@Robot")
            else:
                _call(sim, "stepUntilHit@Robot", 200)
            rows = []
            for k in range(25):
                a = 2.0 * math.sin(0.4 * k)
                if instances > 1:
                    out = _call(sim, "envStepBatch@Robot", np.full(instances, a).tobytes())
                    rows.append(np.frombuffer(out[0], "<f8").tolist())
                else:
                    o = _call(sim, "envStep@Robot", a)
                    rows.append([o["t"], o["hit"], *o["fL"], *o["tL"], *o["fR"], *o["tR"],
                                 *o["pL"], *o["pR"], *o["waist"], *o["pelvisQuat"],
                                 *o["pelvisAngVel"]])
            sim.stopSimulation()
            return rows
        finally:
            client.close()


def _hexed(rows: list[list[float]]) -> list[list[str]]:
    return [[float(v).hex() for v in r] for r in rows]


@pytest.fixture(scope="module")
def baseline() -> dict:
    return json.loads(BASELINE.read_text())


@pytest.mark.parametrize("scene, project_step", [("biped", 0.001), ("cart_table", 0.0005)])
def test_official_client_reads_the_physics_step(scene, project_step):
    """The unmodified PyPI client reads V-REP's 5 ms (2 dynamics steps per 10 ms pass) from a
    vrep server, the scene's own substep from a default one, and the profile's name."""
    from coppeliasim_zmqremoteapi_client import RemoteAPIClient

    for profile, step in (("vrep", 0.005), (None, project_step)):
        with _server(scene, profile) as srv:
            host, port = srv.address.rsplit("//", 1)[1].rsplit(":", 1)
            sim = RemoteAPIClient(host, int(port)).require("sim")
            assert sim.getFloatParam(sim.floatparam_physicstimestep) == pytest.approx(step, abs=1e-15)
            assert sim.getFloatParam(sim.floatparam_dynamic_step_size) == pytest.approx(step, abs=1e-15)
            assert sim.getFloatParam(sim.floatparam_simulation_time_step) == 0.01
            assert sim.getStringParam(sim.stringparam_physics_profile) == (profile or "project")
            assert srv.ready_fields["physics_profile"] == (profile or "project")


def test_project_profile_physics_unchanged_bit_for_bit(baseline):
    """The default profile, and the project profile asked for by name, run the physics as it
    was before the profiles: the recorded trajectories of both scenes, 1 and several
    instances, equal bit for bit."""
    assert _hexed(cart_table_trajectory(None)) == baseline["cart_table"]
    assert _hexed(cart_table_trajectory(None, instances=3)) == baseline["cart_table_x3"]
    assert _hexed(biped_trajectory(None)) == baseline["biped"]
    assert _hexed(biped_trajectory("project")) == baseline["biped"]
    assert _hexed(biped_trajectory(None, instances=2)) == baseline["biped_x2"]


def test_vrep_profile_reaches_the_multi_instance_scenes():
    """Under vrep an instance of a multi-instance server runs exactly what a one-instance vrep
    server runs (so the profile reached it), and that differs from the project's. (Only the
    cart-table's instance 0 starts at the trajectory's θ0, /pivot; instances 1 and 2 start
    at 0, alike.)"""
    one = np.array(cart_table_trajectory("vrep"))
    three = np.array(cart_table_trajectory("vrep", instances=3))
    assert np.array_equal(three[:, :4], one)
    assert np.array_equal(three[:, 4:8], three[:, 8:])
    assert not np.array_equal(one, np.array(cart_table_trajectory(None)))
    biped_one = np.array(biped_trajectory("vrep"))
    biped_two = np.array(biped_trajectory("vrep", instances=2))
    width = biped_one.shape[1]
    assert np.array_equal(biped_two[:, :width], biped_one)
    assert np.array_equal(biped_two[:, width:], biped_one)


def test_standing_biped_passes_the_weight_test_under_vrep():
    """tests/test_biped.py's 2 % weight test (no ball, 1.5 s of stance) at V-REP's 5 ms step,
    100 solver iterations and 0.71 friction; the soles stay where they stood."""
    with _server("biped", "vrep") as srv:
        client = RemoteApiClient(srv.address, timeout_s=10.0)
        try:
            sim = client.require("sim")
            prm = _call(sim, "getParameters@Robot")
            assert prm["foot_friction"] == pytest.approx(0.71 * 0.71)
            sim.stopSimulation()
            _call(sim, "setParameter@Robot", "ball_mass", 0.0)
            sim.setStepping(True)
            sim.startSimulation()
            right, left = sim.getObject("/rightFootSensor"), sim.getObject("/leftFootSensor")
            start = sim.getObjectPosition(right, -1)
            for _ in range(150):
                sim.step()
            _, f_r, _ = sim.readForceSensor(right)
            _, f_l, _ = sim.readForceSensor(left)
            assert f_r[2] + f_l[2] == pytest.approx(prm["mass_above_sensors"] * G, rel=0.02)
            moved = [a - b for a, b in zip(sim.getObjectPosition(right, -1), start)]
            assert math.hypot(moved[0], moved[1]) < 1e-3
            sim.stopSimulation()
        finally:
            client.close()


@pytest.mark.parametrize("engine", ["mujoco", "reference"])
def test_vrep_profile_refused_on_other_engines(engine):
    """One line on stderr, exit 2, before any scene is built (so without the mujoco extra too)."""
    done = subprocess.run([sys.executable, "-m", "sim_server", "--engine", engine,
                           "--physics-profile", "vrep", "--bind", "tcp://127.0.0.1:0"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--physics-profile vrep needs --engine pybullet" in lines[0]
    assert engine in lines[0] and done.stdout == ""


def test_trainer_refuses_a_server_of_another_profile(tmp_path, capsys):
    """``drl-train --sim`` checks the server's profile (and its read-back step) against
    --physics-profile: a vrep server for a default command is refused with one line naming
    both, exit 2, and nothing written; a resumed run with another profile than its run.json
    is refused the same way."""
    from client import train

    out = tmp_path / "run"
    with _server("cart_table", "vrep") as srv:
        code = train.main(["--algo", "ddpg", "--task", "cart-table-1", "--sim", srv.address,
                           "--episodes", "1", "--max-episode-steps", "2", "--out", str(out),
                           "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "'vrep'" in err[0] and "'project'" in err[0] and "0.005 s" in err[0]
    assert not (out / "run.json").exists() and not (out / "episodes.csv").exists()

    # a run made under vrep (its run.json as the trainer writes it), resumed without the flag
    manifest = {"algorithm": "ddpg", "task": "cart-table-1", "seed": 0, "max_episode_steps": 2,
                "env_options": {}, "engine": "pybullet", "physics_profile": "vrep",
                "physics_step": 0.005, "status": "interrupted"}
    (out / "run.json").write_text(json.dumps(manifest))
    before = (out / "run.json").read_text()
    code = train.main(["--algo", "ddpg", "--task", "cart-table-1", "--episodes", "1",
                       "--max-episode-steps", "2", "--out", str(out), "--no-progress",
                       "--resume"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "physics profile 'vrep'" in err[0] and "'project'" in err[0]
    assert (out / "run.json").read_text() == before


def test_envs_take_a_physics_profile_and_refuse_a_server_of_another():
    """Every env (single and vector, both scenes) starts its embedded server with the profile
    it is given, and refuses one at an address that runs another (the connection closed, a
    ValueError naming both profiles); given no profile it takes whatever the server runs."""
    from client.envs.biped import BipedEnv
    from client.envs.cart_table import CartTableEnv
    from client.envs.vector import BipedVectorEnv, CartTableVectorEnv

    env = CartTableEnv(physics_profile="vrep")
    try:
        assert env.connection.physics() == ("vrep", 0.005)
    finally:
        env.close()
    vec = BipedVectorEnv(2, physics_profile="vrep")
    try:
        assert vec.connection.physics() == ("vrep", 0.005)
    finally:
        vec.close()
    with _server("cart_table", "vrep", instances=2) as srv:
        for make in (lambda: CartTableEnv(sim=srv.address, physics_profile="project"),
                     lambda: CartTableVectorEnv(2, sim=srv.address, physics_profile="project")):
            with pytest.raises(ValueError, match="runs physics profile 'vrep'.*not 'project'"):
                make()
        anyone = CartTableEnv(sim=srv.address)   # no profile asked: the server's own
        try:
            assert anyone.connection.physics()[0] == "vrep"
        finally:
            anyone.close()
    with _server("biped", "project") as srv:
        with pytest.raises(ValueError, match="runs physics profile 'project'.*not 'vrep'"):
            BipedEnv(sim=srv.address, physics_profile="vrep")


def test_figure_pipeline_under_vrep_keeps_its_runs_apart(tmp_path, capsys):
    """`make figure-9 PHYSICS=vrep` (issue 27): the runs train on servers of that profile, live
    under results/physics-vrep/, record the profile and the 5 ms step they read back, and a
    run of one profile is never reused for the other."""
    from reproduction.__main__ import main as repro
    from reproduction.core import runs
    from reproduction.execute.pipeline import params_changed

    args = ["figure-9", "--scale", "smoke", "--algos", "ddpg", "--seeds", "1", "--jobs", "2",
            "--out", str(tmp_path), "--no-progress"]
    assert repro(args + ["--physics-profile", "vrep"]) == 0
    root = tmp_path / "physics-vrep" / "smoke"
    assert "physics profile: vrep" in (root / "figure-9-diff.md").read_text()
    for task in ("cart-table-1", "cart-table-2"):
        meta = json.loads((runs.run_dir(root, task, "ddpg", 1) / "run.json").read_text())
        assert meta["status"] == "complete" and meta["physics_profile"] == "vrep"
        assert meta["physics_step"] == pytest.approx(0.005)
        spec = runs.specs("cart-table", "smoke", ["ddpg"], [1])[0]
        assert not params_changed(meta, runs.RunSpec(**{**spec.__dict__, "task": meta["task"],
                                                        "physics": "vrep"}))
        assert params_changed(meta, spec)           # the project profile's spec: not reused
    assert not (tmp_path / "smoke" / "runs").exists()   # nothing in the default profile's tree


def test_profile_gap_data_publish_and_docs_tables(tmp_path):
    """bench.profile_gap writes what it measured as data (real physics, in-process), publish
    takes it into a ledger, and the docs tables are drawn from it: the cart-table's gap grows
    with the coarser step, and the calibration's training ball still topples the locked waist
    and not the controller under both profiles."""
    from bench import profile_gap
    from reproduction.__main__ import main as repro
    from reproduction.studies import profile_gap as report
    from reproduction.studies.docs import generate

    results, ledger = tmp_path / "results", tmp_path / "ledger"
    assert profile_gap.main(["--out", str(results)]) == 0
    gap = {r["profile"] + "/" + r["forcing"]: float(r["max_abs_dtheta_rad"])
           for r in report.read_csv(results / report.CART_TABLE_CSV)}
    assert gap["vrep/none"] > 5 * gap["project/none"] and gap["vrep/steps"] > 5 * gap["project/steps"]
    rows = report.read_csv(results / report.EPISODES_CSV)
    assert len(rows) == 8 and {r["set"] for r in rows} == {"calibration"}
    training = {(r["profile"], r["strategy"]): int(r["fallen"]) for r in rows
                if float(r["ball_mass"]) == 3.25}
    assert training == {("project", "locked"): 1, ("project", "model_zmp"): 0,
                        ("vrep", "locked"): 1, ("vrep", "model_zmp"): 0}
    assert repro(["publish", "--out", str(results), "--ledger", str(ledger),
                  "--uncommitted-ok"]) == 0
    assert {p.name for p in ledger.glob("profile-gap*")} == {
        report.CART_TABLE_CSV, report.EPISODES_CSV, report.SOURCE_JSON}
    assert "`python -m bench.profile_gap`" in generate("profile-gap part=source", ledger)
    table = generate("profile-gap part=calibration", ledger).splitlines()
    assert len(table) == 2 + 8 and "| vrep | 3.25 kg from 30° (17.6 N·s) | waist locked | falls" in table[6]
    assert generate("profile-gap part=disagreements", ledger).startswith("(this measurement has no")
