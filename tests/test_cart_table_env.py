"""CartTableEnv over a real server: Gymnasium conformance, tasks, seeding, termination."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from client.envs.cart_table import CartTableEnv


@pytest.fixture(scope="module")
def env(reference_server):
    e = CartTableEnv(task=2, sim=reference_server.address, max_episode_steps=200)
    yield e
    e.close()


def test_check_env(env):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unbounded velocity bounds and unnormalised force: by design
        check_env(env, skip_render_check=True)


def test_task_initial_angles(reference_server):
    e1 = CartTableEnv(task=1, sim=reference_server.address)
    obs, info = e1.reset(seed=0)
    assert info["theta0"] == pytest.approx(math.radians(1.0))
    assert math.atan2(obs[1], obs[0]) == pytest.approx(math.radians(1.0), abs=1e-6)
    assert np.all(obs[2:] == 0.0)  # cart at the middle of the top, at rest (Algorithm 1)
    e1.close()
    e2 = CartTableEnv(task=2, sim=reference_server.address)
    angles = [e2.reset(seed=s)[1]["theta0"] for s in range(30)]
    assert all(abs(a) <= math.radians(0.5) for a in angles)
    assert len(set(angles)) == 30
    e2.close()


def test_seeded_reset_reproduces(env):
    def rollout(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for k in range(30):
            out.append(env.step(np.array([5.0 * math.sin(k / 3)]))[0])
        return np.array(out)

    assert np.array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7), rollout(8))


def test_terminates_past_15_degrees_with_reward_eq23(env):
    env.reset(seed=1, options={"theta0": math.radians(5.0)})
    theta, rewards = None, []
    for _ in range(1000):
        obs, r, terminated, truncated, info = env.step(np.zeros(1))
        theta = info["theta"]
        rewards.append(r)
        assert r == pytest.approx(1.0 / (theta ** 2 + 1.0))  # Eq. (23), θ in rad
        if terminated:
            break
    assert terminated and not truncated
    assert abs(theta) > math.radians(15.0)
    assert abs(theta) < math.radians(15.0) + 0.05  # ended at the first step past 15°


def test_truncates_at_max_steps(reference_server):
    from client.controllers import CartTableLQR

    e = CartTableEnv(task=1, sim=reference_server.address, max_episode_steps=50)
    obs, _ = e.reset(seed=0)
    ctrl = CartTableLQR(e.params, dt=e.dt)
    for k in range(50):
        obs, r, term, trunc, _ = e.step(ctrl(obs, {}))
        assert not term
    assert trunc
    e.close()


@pytest.mark.parametrize("engine,instances", [("reference", 1), ("reference", 3), ("pybullet", 1),
                                              ("pybullet", 3), ("mujoco", 1)])
def test_scene_parameters_set_over_the_wire_rebuild_the_scene(engine, instances):
    """setParameter@Table (docs/protocol.md, Scene parameters): the scene is rebuilt with the
    value (derived inertia following), handles stay, the physics changes the same way in both
    engines, and bad values or a running simulation get an error and change nothing."""
    from client.transport import RemoteApiClient, RemoteApiError, SimServerProcess
    if engine == "mujoco":
        pytest.importorskip("mujoco")
    with SimServerProcess(scene="cart_table", engine=engine, dt=0.01,
                          extra_args=["--instances", str(instances)]) as srv:
        sim = RemoteApiClient(srv.address, timeout_s=5.0)
        try:
            call = lambda name, *a: sim.call("sim.callScriptFunction", [name, 1, *a])  # noqa: E731
            pivot = sim.call("sim.getObject", ["/pivot"])

            def unforced_fall() -> float:
                sim.call("sim.setJointPosition", [pivot, math.radians(1.0)])
                sim.call("sim.setStepping", [True])
                sim.call("sim.startSimulation", [])
                for _ in range(100):
                    sim.call("sim.step", [])
                theta = sim.call("sim.getJointPosition", [pivot])
                sim.call("sim.stopSimulation", [])
                return theta

            heavy = unforced_fall()
            new = call("setParameter@Table", "table_mass", 0.1)
            assert new["table_mass"] == 0.1
            assert new["table_inertia_pivot"] == pytest.approx(0.1 * (0.8 ** 2 + 2.0 ** 2 / 12))
            assert call("getParameters@Table") == new
            assert sim.call("sim.getObject", ["/pivot"]) == pivot
            light = unforced_fall()
            assert light > heavy + 0.05             # a lighter table falls faster (1 s from 1°)
            for bad, text in ((("mass", 1.0), "unknown parameter 'mass'"),
                              (("table_mass", -1.0), "table_mass must be > 0"),
                              (("table_mass", "heavy"), "must be a finite number")):
                with pytest.raises(RemoteApiError, match=text):
                    call("setParameter@Table", *bad)
            sim.call("sim.startSimulation", [])
            with pytest.raises(RemoteApiError, match="simulation is not stopped"):
                call("setParameter@Table", "table_mass", 0.5)
            sim.call("sim.stopSimulation", [])
            assert call("getParameters@Table") == new   # nothing changed by the refusals
            assert unforced_fall() == pytest.approx(light, abs=1e-12)
        finally:
            sim.close()


def test_env_scene_params_start_from_the_defaults_and_an_unknown_name_leaks_nothing():
    from client.transport import SimServerProcess
    with SimServerProcess(scene="cart_table", engine="reference", dt=0.01) as srv:
        first = CartTableEnv(task=1, sim=srv.address, scene_params={"top_length": 1.0})
        assert first.params["top_length"] == 1.0 and first.half_top == 0.5
        first.close()                           # the server lives on, with its change
        second = CartTableEnv(task=1, sim=srv.address, scene_params={"force_limit": 20.0})
        try:   # the earlier change is gone: changes are from the defaults
            assert second.params["top_length"] == 2.0 and second.action_space.high[0] == 20.0
        finally:
            second.close()
    before = set(_sim_server_children())          # other tests' servers may be alive
    with pytest.raises(Exception, match="unknown parameter 'mass'"):
        CartTableEnv(task=1, engine="reference", scene_params={"mass": 1.0})
    assert set(_sim_server_children()) <= before  # the embedded server went with the error


def _sim_server_children() -> list[int]:
    import os
    from pathlib import Path
    kids = []
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit() and int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == os.getpid() \
                    and b"sim_server" in (d / "cmdline").read_bytes():
                kids.append(int(d.name))
        except (OSError, ValueError, IndexError):
            pass
    return kids
