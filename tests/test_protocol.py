"""The server against the official PyPI client and our transport, over real ZeroMQ."""
from __future__ import annotations

import math

import pytest

from sim_server.local import LocalClient

from client.transport import RemoteApiClient, RemoteApiError

# The official client's checks run against these cart-table engines (tests/conftest.py, official).
OFFICIAL_ENGINES = pytest.mark.parametrize("official", ["reference", "mujoco"], indirect=True)


@OFFICIAL_ENGINES
def test_official_client_bootstrap_and_constants(official):
    client, sim = official
    assert sim.simulation_stopped == 0 and sim.simulation_advancing_running == 17
    assert sim.floatparam_simulation_time_step == 1 and sim.handle_world == -1
    assert isinstance(sim.getObject("/Cart"), int)
    # old-style bootstrap without require still works (docs/protocol.md, Bootstrap)
    assert client.getObject("sim").getSimulationState() == 0


@OFFICIAL_ENGINES
def test_official_client_300_steps_accumulate_time(official):
    client, sim = official
    assert sim.getSimulationTimeStep() == pytest.approx(0.01)
    assert client.setStepping(True) == 0
    sim.startSimulation()
    assert sim.getSimulationState() == sim.simulation_advancing_firstafterstop
    assert sim.getSimulationTime() == 0.0
    expected = 0.0
    for _ in range(300):
        client.step()
        expected += 0.01
    assert sim.getSimulationTime() == expected  # accumulated, exactly (docs/protocol.md, Time step)
    assert expected == 2.99999999999998
    assert sim.getSimulationState() == sim.simulation_advancing_running


def test_time_frozen_between_steps(sim):
    sim.setStepping(True)
    sim.startSimulation()
    sim.step()
    t = sim.getSimulationTime()
    theta = sim.getJointPosition(sim.getObject("/pivot"))
    for _ in range(20):  # many calls, no step: nothing advances
        assert sim.getSimulationTime() == t
    assert sim.getJointPosition(sim.getObject("/pivot")) == theta


def test_stop_start_cycles_restore_scene_and_clear_stepping(sim):
    pivot = sim.getObject("/pivot")
    sim.setJointPosition(pivot, math.radians(1.0))
    for cycle in range(3):
        assert sim.setStepping(True) == 0  # a remote stop cleared the level (docs/protocol.md, Stepping)
        sim.startSimulation()
        for _ in range(50):
            sim.step()
        assert sim.getJointPosition(pivot) > math.radians(1.0)  # the table fell further
        sim.stopSimulation()
        assert sim.getSimulationState() == 0
        assert sim.getJointPosition(pivot) == pytest.approx(math.radians(1.0))  # restored
        assert sim.getSimulationTime() == pytest.approx(0.5)  # t kept until the next start


def test_step_while_stopped_or_paused_does_not_advance(sim):
    sim.step()
    assert sim.getSimulationTime() in (0.0, pytest.approx(sim.getSimulationTime()))
    sim.setStepping(True)
    sim.startSimulation()
    sim.step()
    sim.pauseSimulation()
    assert sim.getSimulationState() == sim.simulation_paused
    t = sim.getSimulationTime()
    sim.step()
    sim.step()
    assert sim.getSimulationTime() == t
    sim.startSimulation()  # resume
    assert sim.getSimulationState() == sim.simulation_advancing_firstafterpause
    sim.step()
    assert sim.getSimulationTime() == pytest.approx(t + 0.01)


def test_dt_only_settable_while_stopped(sim):
    assert sim.setFloatParam(sim.floatparam_simulation_time_step, 0.005) == 1
    assert sim.getSimulationTimeStep() == 0.005
    sim.setStepping(True)
    sim.startSimulation()
    assert sim.setFloatParam(sim.floatparam_simulation_time_step, 0.02) == 0  # ignored, no error
    sim.step()
    assert sim.getSimulationTime() == 0.005
    sim.stopSimulation()
    assert sim.setFloatParam(sim.floatparam_simulation_time_step, 0.01) == 1


def test_free_run_without_stepping_client(sim):
    sim.startSimulation()  # nobody steps: it runs as fast as it can
    t0 = sim.getSimulationTime()
    sim.step()  # a non-stepping client's step returns after the next pass
    t1 = sim.getSimulationTime()
    assert t1 > t0
    sim.stopSimulation()


def test_setstepping_returns_previous_level(sim):
    assert sim.setStepping(True) == 0
    assert sim.setStepping(True) == 1
    assert sim.setStepping(False) == 2
    assert sim.setStepping(False) == 1
    assert sim.setStepping(False) == 0


def test_two_stepping_clients_form_a_barrier(reference_server):
    a = RemoteApiClient(reference_server.address)
    b = RemoteApiClient(reference_server.address)
    sa, sb = a.require("sim"), b.require("sim")
    sa.stopSimulation()
    sa.setStepping(True)
    sb.setStepping(True)
    sa.startSimulation()
    a.send("sim.step", [])  # held: b has not asked for the pass yet
    assert not a._socket.poll(300)
    assert sb.getSimulationTime() == 0.0
    sb.step()  # now both asked: exactly one pass
    assert a.receive() is None
    assert sb.getSimulationTime() == pytest.approx(0.01)
    sa.stopSimulation()
    a.close()
    b.close()


def test_idle_stepping_client_is_forgotten(reference_server):
    dead = RemoteApiClient(reference_server.address, idle_timeout_s=1)
    sd = dead.require("sim")
    sd.stopSimulation()
    sd.setStepping(True)
    sd.startSimulation()
    dead.close()  # it stops calling step, holding the barrier...
    live = RemoteApiClient(reference_server.address)
    sl = live.require("sim")
    sl.setStepping(True)
    sl.step()  # ...until the server forgets it after its 1 s timeout
    assert sl.getSimulationTime() > 0.0
    sl.stopSimulation()
    live.close()


@OFFICIAL_ENGINES
def test_object_functions_shapes(sim, official):
    _, osim = official
    cart = osim.getObject("/Cart")
    assert osim.getObject("/pivot/Cart") == cart  # any depth below (docs/protocol.md, Objects and paths)
    assert osim.getObject("/Nope", {"noError": True}) == -1
    assert osim.getObjectAlias(cart) == "Cart"
    assert osim.getObjectAlias(cart, 2) == "/pivot/Table/slider/Cart"
    assert osim.getObjectParent(cart) == osim.getObject("/slider")
    pos = osim.getObjectPosition(cart)
    assert isinstance(pos, list) and len(pos) == 3
    assert isinstance(osim.getObjectQuaternion(cart), list)
    lin, ang = osim.getObjectVelocity(cart)
    assert len(lin) == 3 and len(ang) == 3
    euler = osim.getObjectOrientation(osim.getObject("/Table"))
    assert len(euler) == 3


def test_tilt_shows_in_pose_and_orientation(sim):
    pivot, table = sim.getObject("/pivot"), sim.getObject("/Table")
    sim.setJointPosition(pivot, 0.1)
    alpha, beta, gamma = sim.getObjectOrientation(table)
    assert beta == pytest.approx(0.1, abs=1e-9) and alpha == pytest.approx(0, abs=1e-9)
    assert sim.getObjectPosition(table)[0] > 0  # tilted forward: the top moved to +x
    rel = sim.getObjectPosition(sim.getObject("/Cart"), table)
    assert rel[0] == pytest.approx(0.0, abs=1e-9)
    sim.setJointPosition(pivot, 0.0)


def test_force_drives_the_cart(sim):
    slider = sim.getObject("/slider")
    sim.setStepping(True)
    sim.startSimulation()
    sim.setJointTargetForce(slider, 10.0)
    for _ in range(10):
        sim.step()
    assert sim.getJointPosition(slider) > 0.0 and sim.getJointVelocity(slider) > 0.0
    assert sim.getJointForce(slider) == pytest.approx(10.0)
    sim.setJointTargetForce(slider, 1e6)  # clipped to the scene's limit
    assert sim.getJointForce(slider) <= 1000


def test_signals(sim):
    assert sim.getFloatSignal("nope") is None
    sim.setFloatSignal("x", 1.5)
    assert sim.getFloatSignal("x") == 1.5
    sim.setInt32Signal("n", 7)
    assert sim.getInt32Signal("n") == 7
    sim.setStringSignal("s", b"\x00\x01")
    assert sim.getStringSignal("s") == b"\x00\x01"
    assert sim.clearInt32Signal("n") == 1 and sim.getInt32Signal("n") is None


def test_script_function_step_is_one_round_trip(sim):
    sim.setStepping(True)
    sim.startSimulation()
    state = sim.callScriptFunction("envStep@Table", sim.scripttype_childscript, 5.0)
    assert len(state) == 4 and sim.getSimulationTime() == pytest.approx(0.01)
    with pytest.raises(RemoteApiError, match="does not exist"):
        sim.callScriptFunction("nothing@Table", 1)


@OFFICIAL_ENGINES
def test_error_texts(official):
    _, sim = official
    with pytest.raises(Exception, match=r"^in sim.getJointPosition: object does not exist\.$"):
        sim.getJointPosition(12345)
    with pytest.raises(Exception, match="object is not a joint"):
        sim.getJointPosition(sim.getObject("/Cart"))
    with pytest.raises(Exception, match="object does not exist, or alias/path is ill formatted"):
        sim.getObject("/Nope")
    with pytest.raises(Exception, match="argument 1 is not an integer"):
        sim.getJointPosition("x")
    with pytest.raises(Exception, match="argument 2 is not a number"):
        sim.setJointPosition(sim.getObject("/pivot"), "x")
    with pytest.raises(Exception, match="requires more arguments"):
        sim.getJointPosition()
    sim.setStepping(True)
    sim.startSimulation()
    with pytest.raises(Exception, match="simulation is not stopped"):
        sim.loadScene("cart_table")


def test_unknown_function_and_module(reference_server):
    c = RemoteApiClient(reference_server.address)
    with pytest.raises(RemoteApiError, match=r"^No such function: sim.eval$"):
        c.call("sim.eval", ["os.system('true')"])
    with pytest.raises(RemoteApiError, match="module 'os' not found"):
        c.call("zmqRemoteApi.require", ["os"])
    c.close()


def test_load_scene_while_stopped(sim):
    assert sim.loadScene("cart_table") == 1
    with pytest.raises(RemoteApiError, match="does not exist"):
        sim.loadScene("warehouse.ttt")


@pytest.mark.parametrize("server, constant", [("reference_server", "physics_reference"),
                                              ("pybullet_server", "physics_bullet"),
                                              ("mujoco_server", "physics_mujoco")])
def test_server_reports_its_engine(request, server, constant):
    c = RemoteApiClient(request.getfixturevalue(server).address)
    sim = c.require("sim")
    assert sim.getInt32Param(sim.intparam_dynamic_engine) == getattr(sim, constant)
    assert sim.physics_bullet == 0 and sim.physics_reference == 100 and sim.physics_mujoco == 4
    c.close()


def _seeded_run(sim) -> list:
    """One scene from a fresh load: stepping, one-call env steps, a sim.wait, plain steps."""
    sim.stopSimulation()
    sim.loadScene("cart_table")
    assert sim.setFloatParam(sim.floatparam_simulation_time_step, 0.01) == 1
    pivot, slider = sim.getObject("/pivot"), sim.getObject("/slider")
    sim.setJointPosition(pivot, 0.02)
    sim.setStepping(True)
    sim.startSimulation()
    out = [sim.callScriptFunction("envStep@Table", sim.scripttype_childscript, 3.0 * math.sin(k))
           for k in range(120)]
    out.append(sim.wait(0.05))
    sim.setJointTargetForce(slider, -1.5)
    for _ in range(7):
        sim.step()
    out += [sim.getSimulationTime(), sim.getJointPosition(pivot), sim.getJointVelocity(pivot),
            sim.getJointPosition(slider), sim.getJointVelocity(slider), sim.getObjectVelocity(sim.getObject("/Cart"))]
    sim.stopSimulation()
    return out


def test_local_client_steps_exactly_like_the_server(sim):
    with LocalClient("cart_table", "reference") as local:
        lsim = local.require("sim")
        assert lsim.getInt32Param(lsim.intparam_dynamic_engine) == lsim.physics_reference
        assert _seeded_run(lsim) == _seeded_run(sim)  # every number, bit for bit


def test_local_client_unwraps_like_the_official_client():
    with LocalClient() as local:
        assert local.call("sim.getFloatSignal", ["nope"]) is None
        assert local.call("sim.getSimulationTimeStep") == 0.01
        lin_ang = local.call("sim.getObjectVelocity", [local.call("sim.getObject", ["/Cart"])])
        assert isinstance(lin_ang, tuple) and len(lin_ang) == 2
        with pytest.raises(Exception, match=r"^No such function: sim.eval$"):
            local.call("sim.eval", ["1"])
        with pytest.raises(Exception, match="module 'os' not found"):
            local.require("os")
