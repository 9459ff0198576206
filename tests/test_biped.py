"""The biped scene over the real server (ZeroMQ): sensors, ZMP (Eqs. 1–4), hit, falls, BipedEnv.

Tolerances:
* standing still, the sensors' vertical forces add up to the weight above them within 2 % (the
  issue's bound; measured ~0.01 %), and the ZMP of Eqs. (1)–(4) equals the contact centre of
  pressure within 1 mm (measured ~0.05 mm: only the light sole below the sensor differs);
* during the impact, while both feet carry load and the pelvis leans less than 5°, within 1 cm.
  Eqs. (1)–(2) assume a flat foot; with the heel lifted by φ the sensor frame tilts and the
  estimate drifts by ≈ d·sin φ (d = 0.04 m) plus the sole's inertia: measured ≤ 6 mm.
"""
from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from client.controllers import LockedWaist, ModelZmpController
from client.envs.biped import BipedEnv
from client.rollout import run_episode
from client.transport import RemoteApiClient, SimServerProcess
from reproduction.studies.scene_facts import impact_gap, stance
from reproduction.studies.scene_facts import restart as _restart

G = 9.81
HEAVIEST_KG = 4.7  # heaviest ball of the fall-probability sweep


@pytest.fixture(scope="module", params=["pybullet", "mujoco"])
def server(request):
    """The biped on each engine (MuJoCo: the optional ``mujoco`` extra; skipped without it):
    every test here runs unchanged against both."""
    if request.param == "mujoco":
        pytest.importorskip("mujoco")
    with SimServerProcess(scene="biped", engine=request.param, dt=0.01) as srv:
        yield srv


@pytest.fixture(scope="module")
def sim(server):
    client = RemoteApiClient(server.address, timeout_s=10.0)
    sim = client.require("sim")
    yield sim
    client.close()


def _call(sim, name, *args):
    return sim.callScriptFunction(name, sim.scripttype_childscript, *args)


def test_aliases_and_parameters(sim):
    for alias in ("/waist", "/Torso", "/leftFootSensor", "/rightFootSensor", "/Ball", "/pendulumJoint"):
        assert sim.getObject(alias) >= 0
    assert sim.getObjectType(sim.getObject("/leftFootSensor")) == sim.object_forcesensor_type
    prm = _call(sim, "getParameters@Robot")
    assert 48.0 <= prm["total_mass"] <= 54.0
    assert prm["release_angle_deg"] == 30.0
    sim.setStepping(True)
    sim.startSimulation()
    with pytest.raises(Exception, match="stopped"):
        _call(sim, "setParameter@Robot", "ball_mass", 1.0)
    sim.stopSimulation()


def test_official_client_drives_the_biped(server):
    """The unmodified PyPI client: aliases, object types, force sensors, signals and the scene's
    script functions, as a CoppeliaSim user would call them."""
    from coppeliasim_zmqremoteapi_client import RemoteAPIClient

    host, port = server.address.rsplit("//", 1)[1].rsplit(":", 1)
    sim = RemoteAPIClient(host, int(port)).require("sim")
    sim.stopSimulation()
    assert sim.getInt32Param(sim.intparam_dynamic_engine) == getattr(
        sim, {"pybullet": "physics_bullet", "mujoco": "physics_mujoco"}[server.engine])
    waist, left = sim.getObject("/waist"), sim.getObject("/leftFootSensor")
    assert sim.getObjectType(waist) == sim.object_joint_type
    assert sim.getObjectAlias(left, 2) == "/Pelvis/leftHip/leftThigh/leftKnee/leftShank/leftAnkle/leftAnkleBlock/leftFootSensor"
    sim.setStepping(True)
    sim.startSimulation()
    sim.step()
    result, force, torque = sim.readForceSensor(left)
    assert result == 1 and force[2] > 100.0 and len(torque) == 3
    obs = sim.callScriptFunction("envStep@Robot", sim.scripttype_childscript, 1.0)
    assert set(obs) >= {"t", "hit", "fL", "tL", "fR", "tR", "pL", "pR", "waist", "pelvisQuat"}
    assert obs["t"] == pytest.approx(0.02) and obs["waist"][1] > 0.0  # the waist moves forward
    obs = sim.callScriptFunction("stepUntilHit@Robot", sim.scripttype_childscript, 200)
    assert obs["hit"] == 1 and sim.getInt32Signal("ballHit") == 1
    assert 0.4 < sim.getFloatSignal("ballHitTime") < 1.0
    sim.stopSimulation()


def test_standing_weight_and_zmp(sim):
    """No ball: forces add up to the weight above the sensors, ZMP = CoP ≈ CoM projection."""
    st = stance(sim)
    assert sum(st["fz"]) == pytest.approx(st["weight"], rel=0.02)
    (px, py), (cx, cy) = st["zmp"], st["cop"]
    assert math.hypot(px - cx, py - cy) < 1e-3
    # Inside the support polygon (two soles), near the CoM's ground projection.
    (p_r, p_l), prm = st["sensors"], st["params"]
    half_l, half_w = prm["foot_length"] / 2, prm["foot_width"] / 2
    assert abs(px - p_r[0]) < half_l and p_r[1] - half_w < py < p_l[1] + half_w
    assert math.hypot(px - st["com"][0], py - st["com"][1]) < 5e-3


def test_zmp_matches_contact_cop_during_impact(sim):
    worst, compared, hit_seen = impact_gap(sim, ball_mass=3.0)
    assert hit_seen and compared > 20
    assert worst < 1e-2, f"ZMP vs contact CoP: {worst * 1000:.1f} mm"


def test_hit_signal(sim):
    _restart(sim, ball_mass=3.0)
    assert sim.getInt32Signal("ballHit") == 0
    while sim.getInt32Signal("ballHit") != 1:
        sim.step()
        assert sim.getSimulationTime() < 2.0
    t_hit = sim.getFloatSignal("ballHitTime")
    speed = sim.getFloatSignal("ballHitSpeed")
    prm = _call(sim, "getParameters@Robot")
    assert 0.4 < t_hit < 1.0
    assert speed == pytest.approx(prm["impact_speed_ideal"], rel=0.03)
    sim.stopSimulation()


@pytest.fixture(scope="module")
def env(server):
    e = BipedEnv(sim=server.address)
    yield e
    e.close()


def _episode(env, policy, **options) -> tuple[bool, int]:
    episode = run_episode(env, policy, options=options)
    return episode.terminated, episode.steps


def test_locked_waist_stands_without_ball_and_falls_under_heaviest(env):
    fallen, steps = _episode(env, LockedWaist(), ball_mass=0.0)
    assert not fallen and steps == 300
    fallen, _ = _episode(env, LockedWaist(), ball_mass=HEAVIEST_KG, release_angle_deg=30.0)
    assert fallen


def _slide_episode(env, policy, **options) -> tuple[bool, float]:
    """(fell, largest foot slide in m) of one episode."""
    slides = [0.0]
    episode = run_episode(env, policy, options=options,
                          on_step=lambda *step: slides.append(step[-1]["foot_slide"]))
    return episode.terminated, max(slides)


def test_classical_controller_saves_with_feet_planted_where_the_locked_waist_falls(env):
    """The calibration's claim (biped_model): a ball the locked robot falls from (3.5 kg from 30°,
    ≈ 19 N·s) is one the model-ZMP waist controller rides out for the whole 3 s with the feet
    planted (slide below the sweep's 2 cm; measured < 1 cm), so a waist strategy exists."""
    from reproduction.studies.fall_probability import SLIDE_THRESHOLD_M

    assert _episode(env, LockedWaist(), ball_mass=3.5, release_angle_deg=30.0)[0]
    fell, slide = _slide_episode(env, ModelZmpController(), ball_mass=3.5, release_angle_deg=30.0)
    assert not fell
    assert slide < SLIDE_THRESHOLD_M


def test_waist_servo_obeys_its_acceleration_limit(env):
    """A bang-bang command (±3 rad/s every step) changes the waist's velocity by at most
    a_max·dt per 10 ms step (plus the position-correction term's small share), so no policy can
    vibrate the robot across the floor."""
    a_max = env.params["waist_max_acceleration"]
    obs, info = env.reset(options={"ball_mass": 0.0})
    rates = [float(obs[3])]
    for k in range(40):
        obs, *_ = env.step([3.0 if k % 2 == 0 else -3.0])
        rates.append(float(obs[3]))
    jumps = np.abs(np.diff(rates))
    assert jumps.max() <= 1.5 * a_max * env.dt      # never the 6 rad/s a free servo would do
    assert jumps.max() >= 0.5 * a_max * env.dt      # and the command does get through
    assert max(abs(r) for r in rates) < 0.5         # the velocity never builds up


def test_locked_waist_light_ball_feet_stay_planted(env):
    """``info["foot_slide"]``: 0 at the hit, and the locked robot standing after a light ball keeps
    its feet within the fall-probability sweep's 2 cm (measured ≈ 0.5 cm)."""
    from reproduction.studies.fall_probability import SLIDE_THRESHOLD_M

    obs, info = env.reset(options={"ball_mass": 3.0, "release_angle_deg": 30.0})
    assert info["foot_slide"] == 0.0
    worst, policy = 0.0, LockedWaist()
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        worst = max(worst, info["foot_slide"])
        if terminated or truncated:
            break
    assert not terminated
    assert 0.0 < worst < SLIDE_THRESHOLD_M == 0.02


def test_env_reset_after_hit_and_reproducible(env):
    obs, info = env.reset(seed=3, options={"ball_mass": 3.0})
    assert info["hit"] == 1 and info["impact_momentum"] > 0
    obs2, _ = env.reset(seed=3, options={"ball_mass": 3.0})
    np.testing.assert_array_equal(obs, obs2)
    # Eq. (24) in metres (the env's default) of the ZMP the observation reports in metres.
    assert env.zmp_unit == "m"
    obs, r, *_ = env.step([0.0])
    px, py = float(obs[0]), float(obs[1])
    assert r == pytest.approx(10.0 - px ** 2 - py ** 2, abs=1e-6)  # obs is float32
    # Metres: just after a hit from behind the ZMP lies ahead of the centre, within the soles up
    # to the estimate's 1 cm impact tolerance (module doc; the heel lifts).
    half_l, half_w = env.params["foot_length"] / 2, env.params["foot_width"] / 2
    assert 0.0 < px <= half_l + 1e-2 and abs(py) <= half_w + 1e-2


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_first_reset_of_a_fresh_server_equals_later_ones(engine):
    """Regression: the first seeded reset after the server started used to differ (5th digit)
    from every later one; an episode in between (the heaviest ball, a fall) must not matter."""
    if engine == "mujoco":
        pytest.importorskip("mujoco")
    e = BipedEnv(zmp_unit="m", engine=engine)
    try:
        first, _ = e.reset(seed=3, options={"ball_mass": 3.0})
        again, _ = e.reset(seed=3, options={"ball_mass": 3.0})
        fallen, _ = _episode(e, LockedWaist(), ball_mass=HEAVIEST_KG, release_angle_deg=30.0)
        after_fall, _ = e.reset(seed=3, options={"ball_mass": 3.0})
    finally:
        e.close()
    assert fallen
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, after_fall)


def test_check_env(server):
    from gymnasium.utils.env_checker import check_env

    e = BipedEnv(sim=server.address, ball_mass_range=(3.0, 6.0))
    try:
        check_env(e, skip_render_check=True)
    finally:
        e.close()


def test_fall_probability_pools_several_trained_checkpoints(server, tmp_path):
    """The smoke sweep (``make fall-probability SCALE=smoke``'s report, CSV and picture) with
    ``--ddpg DIR DIR``: every impact for each checkpoint, pooled under one strategy and listed
    per checkpoint (as ``make fall-probability`` does with the five seeds of Figure 13)."""
    import csv

    from client import train
    from reproduction.report.stats import wilson_interval
    from reproduction.studies import fall_probability as fp

    dirs = []
    for seed in (1, 2):  # tiny real runs: one short episode each, enough for a checkpoint
        d = tmp_path / f"ddpg{seed}"
        assert train.main(["--algo", "ddpg", "--task", "biped", "--seed", str(seed), "--episodes", "1",
                           "--max-episode-steps", "5", "--sim", server.address, "--out", str(d),
                           "--no-progress"]) == 0
        dirs.append(str(d))
    out = tmp_path / "fp" / "smoke"   # the smoke tree of the results root --out
    assert fp.main(["--scale", "smoke", "--sim", server.address, "--out", str(tmp_path / "fp"),
                    "--ddpg", *dirs]) == 0
    with open(out / "fall-probability.csv", newline="") as f:
        every = list(csv.DictReader(f))
    rows = [r for r in every if r["strategy"] == "ddpg"]
    assert sorted({r["checkpoint"] for r in rows}) == sorted(dirs)
    assert len(rows) == 2 * len(fp.SMOKE_IMPACTS)
    report = (out / "fall-probability.md").read_text()
    assert f"| ddpg | {len(rows)} |" in report and "pools 2 trained checkpoints" in report
    # the sweep of the strategies that need no training, as the smoke target writes it
    assert "| locked | 4 |" in report and "Wilson" in report
    assert "not-saved probability" in report and "Not saved (fall or foot slide ≥ 2.0 cm)" in report
    classical = [r for r in every if r["strategy"] != "ddpg"]
    assert len(classical) == 12 and {"max_foot_slide_m", "not_saved"} <= set(classical[0])  # 3 × 4
    for r in every:  # not saved = fall or slide ≥ 2 cm
        assert int(r["not_saved"]) == int(int(r["fallen"]) or float(r["max_foot_slide_m"]) >= 0.02)
    assert (out / "fall-probability.png").stat().st_size > 0
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and 0.25 < hi < 0.35


def test_fall_probability_batched_rows_equal_one_at_a_time(tmp_path):
    """The default (16 impacts at a time on one server's instances) writes the rows that one
    episode at a time writes, number for number (the smoke sweep; a few full-sweep impacts and
    both controllers: tests/test_vector.py)."""
    from reproduction.studies import fall_probability as fp

    for flag, out in (([], tmp_path / "batched"), (["--no-batch"], tmp_path / "one")):
        assert fp.main(["--scale", "smoke", "--out", str(out), "--no-default-agents", *flag]) == 0
    assert ((tmp_path / "batched" / "smoke" / "fall-probability.csv").read_text()
            == (tmp_path / "one" / "smoke" / "fall-probability.csv").read_text())


def test_acceleration_reading_integrates_the_action_into_the_waist_velocity(server):
    from client.controllers import ModelZmpController, VelocityAsAcceleration

    # the training ball by name: the module's server keeps what earlier tests set
    e = BipedEnv(sim=server.address, waist_action="acceleration", ball_mass=3.25,
                 release_angle_deg=30.0)
    try:
        assert e.action_space.high[0] == 30.0           # the scene's waist_max_acceleration
        e.reset(seed=1)
        targets = [e.step([30.0])[4]["action"] for _ in range(15)]
        np.testing.assert_allclose(targets[:9], 0.3 * np.arange(1, 10), atol=1e-9)
        assert targets[-1] == 3.0                       # clipped at waist_max_velocity
        obs, *_ = e.step([0.0])                         # zero acceleration holds the rate
        assert obs[3] > 2.0
        with pytest.raises(ValueError, match="waist_action must be one of velocity, acceleration"):
            BipedEnv(sim=server.address, waist_action="torque")
        # the classical strategy through this reading survives the training ball, as it does
        # through the velocity reading
        policy = VelocityAsAcceleration(ModelZmpController(), e.dt, 30.0)
        from client.rollout import run_episode
        assert run_episode(e, policy, seed=1).steps == e.max_episode_steps
    finally:
        e.close()


def test_engine_gap_smoke(tmp_path):
    """``reproduction.studies.engine_gap --scale smoke``: the 4 smoke impacts on pybullet and MuJoCo, both
    strategies, each engine on its own server. These impacts lie far from the thresholds
    (3.0 kg ≈ 16 N·s stands, 4.7 kg ≈ 25 N·s falls, docs/engines.md), so the engines agree on
    every fall there; the report and CSV are written."""
    pytest.importorskip("mujoco")
    import csv

    from reproduction.studies import engine_gap

    assert engine_gap.main(["--scale", "smoke", "--out", str(tmp_path)]) == 0
    with open(tmp_path / "smoke" / "engine-gap.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 2 * 4 and {r["engine"] for r in rows} == {"pybullet", "mujoco"}
    report = (tmp_path / "smoke" / "engine-gap.md").read_text()
    assert "The engines agree on every fall." in report
    assert "| locked | 4 | 2 | 2 | 4/4 |" in report
    # the record of how it was measured, and the docs' tables drawn again from the data alone
    record = json.loads((tmp_path / "smoke" / "engine-gap.json").read_text())
    assert record["command"].startswith("python -m reproduction engine-gap --scale smoke")
    assert record["machine"]["cores"] >= 1 and record["wall_s"] > 0
    assert engine_gap.docs_lines(tmp_path / "smoke", "summary") == [
        line for line in report.splitlines() if line.startswith("|")]
    assert engine_gap.docs_lines(tmp_path / "smoke", "source")[0].startswith("Measured ")


def test_scene_perturbations_change_the_robot_and_are_reported(sim, server):
    """``mass_scale`` and ``foot_friction`` (the transfer matrix's link masses and friction):
    settable while stopped, reported by getParameters, and they act: standing, the sensors carry
    the scaled weight."""
    prm = _call(sim, "getParameters@Robot")
    assert prm["mass_scale"] == 1.0 and prm["foot_friction"] == 0.5  # FRICTION, biped_common
    try:
        sim.stopSimulation()
        _call(sim, "setParameter@Robot", "mass_scale", 1.1)
        _call(sim, "setParameter@Robot", "foot_friction", 0.25)
        scaled = _call(sim, "getParameters@Robot")
        assert scaled["total_mass"] == pytest.approx(1.1 * prm["total_mass"])
        _restart(sim, ball_mass=0.0)
        for _ in range(100):
            sim.step()
        _, f_r, _ = sim.readForceSensor(sim.getObject("/rightFootSensor"))
        _, f_l, _ = sim.readForceSensor(sim.getObject("/leftFootSensor"))
        assert f_r[2] + f_l[2] == pytest.approx(scaled["mass_above_sensors"] * G, rel=0.02)
        with pytest.raises(Exception, match="invalid value"):
            sim.stopSimulation()
            _call(sim, "setParameter@Robot", "mass_scale", 0.0)
    finally:
        sim.stopSimulation()
        _call(sim, "setParameter@Robot", "mass_scale", 1.0)
        _call(sim, "setParameter@Robot", "foot_friction", prm["foot_friction"])
        _call(sim, "setParameter@Robot", "ball_mass", prm["ball_mass"])


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_nominal_robot_parameters_leave_the_scene_as_built(engine):
    """Setting ``mass_scale`` and ``foot_friction`` to their defaults changes nothing: the same
    impact gives the same trajectory, bit for bit, as on the scene as built. (pybullet once
    dropped the friction given beside damping keywords: the scene as built had soles of 0.5,
    not the 1.0 it named, and the transfer matrix's nominal differed from every other run's.)"""
    from client.envs.biped import BipedEnv
    from client.rollout import run_episode
    from reproduction.core.policies import controller

    def trajectory(set_nominal: bool) -> np.ndarray:
        env = BipedEnv(engine=engine)
        try:
            if set_nominal:
                env.sim.stopSimulation()
                for name in ("mass_scale", "foot_friction"):
                    _call(env.sim, "setParameter@Robot", name, env.params[name])
            seen = []
            run_episode(env, controller("model_zmp", float(env.params["waist_max_velocity"])),
                        options={"ball_mass": 3.6, "release_angle_deg": 30.0},
                        on_step=lambda o, a, r, nxt, te, tr, info: seen.append(nxt))
            return np.array(seen)
        finally:
            env.close()

    built, nominal = trajectory(False), trajectory(True)
    assert built.shape == nominal.shape and np.array_equal(built, nominal)


def test_transfer_matrix_smoke(tmp_path):
    """``make transfer SCALE=smoke``'s path, narrowed to stay quick: the locked waist and a
    freshly trained DDPG agent, on both engines, nominal and one step of delay and a lighter
    robot; the table, the headline and the heatmap are written."""
    pytest.importorskip("mujoco")
    import csv

    from client import train
    from reproduction.studies import transfer

    agent = tmp_path / "ddpg"
    assert train.main(["--algo", "ddpg", "--task", "biped", "--seed", "1", "--episodes", "1",
                       "--max-episode-steps", "5", "--out", str(agent), "--no-progress"]) == 0
    root, out = tmp_path / "t", tmp_path / "t" / "smoke"   # --out is the results root
    assert transfer.main(["--scale", "smoke", "--out", str(root), "--strategies", "locked",
                          "--perturbations", "nominal,delay,mass-10", "--agent", str(agent),
                          "--jobs", "2"]) == 0  # two worker processes, a server each
    with open(out / "transfer.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 3 * 2 * 4  # engines × perturbations × strategies × impacts
    assert {(r["strategy"], r["trained_on"]) for r in rows} == {("locked", "–"), ("ddpg", "pybullet")}
    report = (out / "transfer.md").read_text()
    assert "| locked | – | " in report and "Degrades least" in report and "mujoco / delay" in report
    # the headline lists the standing strategies first: the locked waist always stands
    headline = report.split("## Headline")[1]
    standing = re.findall(r"^\|[^\n]* \| (yes|no) \|$", headline, flags=re.M)
    assert len(standing) == 2 and standing == sorted(standing, reverse=True)
    assert re.search(r"\| locked \| – \| [^\n]* \| yes \|", headline)
    assert "| ddpg | pybullet | pybullet | mujoco | " in report  # the change of simulator
    assert "Incomplete" not in report
    assert (out / "transfer.png").stat().st_size > 0
    # Interrupted in a cell: the finished cells are reused, the torn one is evaluated again.
    with open(out / "transfer.csv", newline="") as f:
        lines = f.read().splitlines(keepends=True)
    (out / "transfer.csv").write_text("".join(lines[:-2]))  # the last cell lost 2 of its 4 rows
    assert transfer.main(["--scale", "smoke", "--out", str(root), "--strategies", "locked",
                          "--perturbations", "nominal,delay,mass-10", "--agent", str(agent),
                          "--report-only"]) == 0
    assert "**Incomplete**: 1 cells" in (out / "transfer.md").read_text()
    assert transfer.main(["--scale", "smoke", "--out", str(root), "--strategies", "locked",
                          "--perturbations", "nominal,delay,mass-10", "--agent", str(agent)]) == 0
    with open(out / "transfer.csv", newline="") as f:
        again = list(csv.DictReader(f))
    assert len(again) == len(rows)
    assert sorted(map(sorted, (r.items() for r in again[:-4]))) == \
        sorted(map(sorted, (r.items() for r in rows[:-4])))  # reused as they were
    assert "Incomplete" not in (out / "transfer.md").read_text()
    # The torn cell, evaluated again in this process, gives what its worker gave.
    outcome = [(r["ball_mass"], r["release_angle_deg"], r["fallen"], r["steps"]) for r in again[-4:]]
    assert sorted(outcome) == sorted((r["ball_mass"], r["release_angle_deg"], r["fallen"],
                                      r["steps"]) for r in rows[-4:])
    # Each invocation that evaluated cells left its record (who, where, which command), and
    # the docs' paragraph reads the matrix from the same files.
    records = json.loads((out / "transfer.json").read_text())
    assert [r["cells"] for r in records] == [12, 1] and f"--agent {agent}" in records[0]["command"]
    assert transfer.docs_lines(out, "summary")[0].startswith("12 cells, 48 episodes, 2 strategies")
    assert len(transfer.docs_lines(out, "source")) == 2


def test_transfer_planner_takes_every_kth_impact(tmp_path):
    """A planner's cells hold every K-th impact (``--planner-stride``), and only such a cell
    is reused: a planner cell of the whole sweep, or an actor's of the thinned one, is not."""
    from reproduction.studies import transfer
    from reproduction.studies.fall_probability import sweep

    impacts = sweep()
    mpc = transfer.Strategy("mbmpc", "pybullet", "runs/mbmpc/seed1", 1)
    ddpg = transfer.Strategy("ddpg", "pybullet", "runs/ddpg/seed1", 1)
    thin = transfer.impacts_for(mpc.name, impacts, 4)
    assert len(thin) == 28 and {m for m, _ in thin} == {m for m, _ in impacts} and \
        {a for _, a in thin} == {a for _, a in impacts}
    assert transfer.impacts_for(ddpg.name, impacts, 4) == impacts

    def cell(s, imp, pert):
        return [{"strategy": s.name, "trained_on": s.trained_on, "checkpoint": s.source,
                 "evaluated_on": "pybullet", "perturbation": pert, "ball_mass": m,
                 "release_angle_deg": a, "fallen": 0, "steps": 300, "cell_wall_s": 1.0}
                for m, a in imp]
    path = tmp_path / "transfer.csv"
    transfer._write_rows(path, cell(mpc, thin, "nominal") + cell(mpc, impacts, "delay")
                         + cell(ddpg, impacts, "nominal") + cell(ddpg, thin, "delay"), append=False)
    _, done = transfer.load_cells(path, impacts, 4)
    assert done == {transfer.cell_key(mpc, "pybullet", "nominal"),
                    transfer.cell_key(ddpg, "pybullet", "nominal")}
