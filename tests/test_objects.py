"""Objects created and removed through the remote API (docs/protocol.md, Created objects).

The vendor's two scene-free examples (``simpleTest.py``, ``simpleTest-nonBlocking.py`` of
CoppeliaRobotics/zmqRemoteApi) make this sequence of calls: 50 dummies created and placed, a
free run until t = 3 s, a stop, a stepped run until t = 3 s, the dummies removed. It is written
here as our own test, through the official client, blocking and asyncio. Real server processes
(tests/conftest.py), stopped on success and failure.
"""
from __future__ import annotations

import asyncio
import math
import time

import pytest

from client.transport import RemoteApiClient, RemoteApiError

G = 9.81  # the pybullet engine's gravity (sim_server.engines.pybullet_base.GRAVITY)


def _host_port(server) -> tuple[str, int]:
    host, port = server.address.rsplit("//", 1)[1].rsplit(":", 1)
    return host, int(port)


@pytest.fixture
def ref_sim(reference_server):
    """Our transport on the reference cart-table, the scene freshly loaded (no created objects)."""
    with RemoteApiClient(reference_server.address, timeout_s=10.0) as client:
        sim = client.require("sim")
        sim.stopSimulation()
        sim.loadScene("cart_table")
        yield sim
        sim.stopSimulation()


@pytest.fixture
def mj_sim(mujoco_server):
    """The same on the MuJoCo cart-table (skipped without the optional ``mujoco`` package)."""
    with RemoteApiClient(mujoco_server.address, timeout_s=10.0) as client:
        sim = client.require("sim")
        sim.stopSimulation()
        sim.loadScene("cart_table")
        yield sim
        sim.stopSimulation()


@pytest.fixture
def pb_sim(pybullet_server):
    with RemoteApiClient(pybullet_server.address, timeout_s=10.0) as client:
        sim = client.require("sim")
        sim.stopSimulation()
        sim.loadScene("cart_table")
        yield sim
        sim.stopSimulation()


# --- the vendor examples' sequence ---------------------------------------------------------------
@pytest.mark.parametrize("official", ["reference", "mujoco"], indirect=True)
def test_vendor_sequence_blocking(official):
    _client, sim = official
    sim.loadScene("cart_table")
    handles = [sim.createDummy(0.01, 12 * [0]) for _ in range(50)]
    assert len(set(handles)) == 50 and all(sim.getObjectType(h) == sim.object_dummy_type for h in handles)
    for i, h in enumerate(handles):
        assert sim.setObjectPosition(h, -1, [0.01 * i, 0.01 * i, 0.01 * i]) is None  # old argument order
    assert sim.getObjectPosition(handles[7]) == pytest.approx([0.07, 0.07, 0.07], abs=1e-15)

    sim.startSimulation()  # free run: nobody steps
    deadline = time.monotonic() + 60
    while (t := sim.getSimulationTime()) < 3:
        sim.addLog(sim.verbosity_scriptinfos, f"Simulation time: {t:.2f} [s] (free run)")
        assert time.monotonic() < deadline
    sim.stopSimulation()
    while sim.getSimulationState() != sim.simulation_stopped:
        time.sleep(0.1)
    # created while stopped: they belong to the scene and outlive the run
    assert sim.getObjectPosition(handles[49]) == pytest.approx([0.49] * 3, abs=1e-15)

    sim.setStepping(True)
    sim.startSimulation()
    steps = 0
    while sim.getSimulationTime() < 3:
        sim.step()
        steps += 1
    sim.stopSimulation()
    assert steps == 301  # t is accumulated: 2.99999999999998 after 300 (docs/protocol.md, Time step)

    assert [sim.removeObject(h) for h in handles] == [1] * 50
    assert not any(sim.isHandle(h) for h in handles)
    with pytest.raises(Exception, match=r"^in sim.getObjectPosition: object does not exist\.$"):
        sim.getObjectPosition(handles[0])


def test_vendor_sequence_asyncio(reference_server):
    from coppeliasim_zmqremoteapi_client.asyncio import RemoteAPIClient

    host, port = _host_port(reference_server)

    async def main() -> tuple[list[int], int, list]:
        async with RemoteAPIClient(host, port) as client:
            sim = await client.require("sim")
            await sim.stopSimulation()
            await sim.loadScene("cart_table")
            # 50 requests in flight at once, over as many sockets of one client uuid
            handles = await asyncio.gather(*[sim.createDummy(0.01, 12 * [0]) for _ in range(50)])
            await asyncio.gather(*[sim.setObjectPosition(h, -1, [0.01 * i] * 3)
                                   for i, h in enumerate(handles)])
            positions = await asyncio.gather(*[sim.getObjectPosition(h) for h in handles])
            await sim.startSimulation()
            while (t := await sim.getSimulationTime()) < 3:
                await sim.addLog(sim.verbosity_scriptinfos, f"Simulation time: {t:.2f} [s]")
            await sim.stopSimulation()
            while sim.simulation_stopped != await sim.getSimulationState():
                await asyncio.sleep(0.1)
            await sim.setStepping(True)
            await sim.startSimulation()
            steps = 0
            while await sim.getSimulationTime() < 3:
                await sim.step()
                steps += 1
            await sim.stopSimulation()
            removed = await asyncio.gather(*[sim.removeObject(h) for h in handles])
            assert removed == [1] * 50
            alive = await asyncio.gather(*[sim.isHandle(h) for h in handles])
            assert not any(alive)
            return list(handles), steps, positions

    handles, steps, positions = asyncio.run(asyncio.wait_for(main(), timeout=120))
    assert len(set(handles)) == 50 and steps == 301
    assert positions[10] == pytest.approx([0.1] * 3, abs=1e-15)


# --- physics (pybullet) -------------------------------------------------------------------------------
def test_dropped_sphere_falls_at_g_and_lands_on_a_static_floor(pb_sim):
    sim = pb_sim
    floor = sim.createPrimitiveShape(sim.primitiveshape_cuboid, [2.0, 2.0, 0.2])
    assert sim.getObjectAlias(floor) == "Cuboid"
    # CoppeliaSim's defaults: static, not respondable, 500 kg/m³
    assert sim.getObjectInt32Param(floor, sim.shapeintparam_static) == 1
    assert sim.getObjectInt32Param(floor, sim.shapeintparam_respondable) == 0
    assert sim.getShapeMass(floor) == pytest.approx(2.0 * 2.0 * 0.2 * 500)
    assert sim.setObjectInt32Param(floor, sim.shapeintparam_respondable, 1) == 1
    sim.setObjectPosition(floor, [0.0, 0.0, -0.1])  # top face at z = 0

    ball = sim.createPrimitiveShape(sim.primitiveshape_spheroid, [0.1, 0.1, 0.1])
    assert sim.getShapeMass(ball) == pytest.approx(math.pi / 6 * 0.1**3 * 500)
    sim.setObjectInt32Param(ball, sim.shapeintparam_static, 0)
    sim.setObjectInt32Param(ball, sim.shapeintparam_respondable, 1)
    sim.setShapeMass(ball, 2.0)
    assert sim.getShapeMass(ball) == 2.0
    sim.setObjectPosition(ball, [0.0, 0.0, 1.0])
    ghost = sim.createPrimitiveShape(sim.primitiveshape_cylinder, [0.1, 0.1, 0.2])  # not respondable
    sim.setObjectInt32Param(ghost, sim.shapeintparam_static, 0)
    sim.setObjectPosition(ghost, [1.0, 0.0, 1.0])
    fixed = sim.createPrimitiveShape(sim.primitiveshape_cuboid, [0.1, 0.1, 0.1])  # static
    sim.setObjectPosition(fixed, [-1.0, 0.0, 1.0])

    sim.setStepping(True)
    sim.startSimulation()
    for _ in range(30):
        sim.step()
    t = sim.getSimulationTime()
    z = sim.getObjectPosition(ball)[2]
    vz = sim.getObjectVelocity(ball)[0][2]
    assert vz == pytest.approx(-G * t, rel=1e-9)  # free fall, no damping
    assert z == pytest.approx(1.0 - 0.5 * G * t * t, abs=2e-3)  # semi-implicit Euler, 0.5 ms steps
    during = sim.createDummy(0.05)  # created while running: gone at stop
    for _ in range(120):
        sim.step()
    assert sim.getObjectPosition(ball)[2] == pytest.approx(0.05, abs=2e-3)  # resting on the floor
    assert abs(sim.getObjectVelocity(ball)[0][2]) < 1e-2
    assert sim.getObjectPosition(ghost)[2] < -0.5  # fell through: not respondable
    assert sim.getObjectPosition(fixed) == pytest.approx([-1.0, 0.0, 1.0])  # static stays

    sim.stopSimulation()
    assert sim.getObjectPosition(ball) == pytest.approx([0.0, 0.0, 1.0])  # the scene at start
    assert sim.getObjectVelocity(ball) == ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert not sim.isHandle(during)
    # a second run from the same scene is the same run
    sim.setStepping(True)
    sim.startSimulation()
    for _ in range(30):
        sim.step()
    assert sim.getObjectPosition(ball)[2] == z
    sim.stopSimulation()


def test_force_on_a_created_shape_and_moving_it_while_running(pb_sim):
    sim = pb_sim
    box = sim.createPrimitiveShape(sim.primitiveshape_cuboid, [0.1, 0.1, 0.1])
    sim.setObjectInt32Param(box, sim.shapeintparam_static, 0)
    sim.setShapeMass(box, 1.0)
    sim.setStepping(True)
    sim.startSimulation()
    sim.addForceAndTorque(box, [0.0, 0.0, G], None)  # cancels gravity for one pass
    sim.step()
    assert sim.getObjectVelocity(box)[0][2] == pytest.approx(0.0, abs=1e-9)
    sim.step()
    assert sim.getObjectVelocity(box)[0][2] == pytest.approx(-G * 0.01, rel=1e-9)
    sim.setObjectPose(box, [0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 1.0])  # teleported, at rest
    assert sim.getObjectVelocity(box)[0] == [0.0, 0.0, 0.0]
    sim.step()
    assert sim.getObjectPosition(box)[2] < 5.0
    sim.stopSimulation()
    assert sim.getObjectPosition(box) == [0.0, 0.0, 0.0]


# --- lifetime ----------------------------------------------------------------------------------------
def test_lifetime_created_while_running_gone_removed_while_running_back(ref_sim):
    sim = ref_sim
    kept = sim.createDummy(0.01)
    sim.setObjectAlias(kept, "marker")
    sim.setObjectPosition(kept, [0.1, 0.2, 0.3])
    sim.setStepping(True)
    sim.startSimulation()
    during = sim.createDummy(0.01)
    assert sim.getObject("/Dummy") == during
    sim.setObjectPosition(kept, [9.0, 9.0, 9.0])
    sim.setObjectAlias(kept, "moved")
    sim.step()
    sim.removeObjects([kept])
    with pytest.raises(RemoteApiError, match="object does not exist"):
        sim.getObjectPosition(kept)
    sim.stopSimulation()
    # the scene as it was at start: the run's own object gone, the removed one back, unchanged
    with pytest.raises(RemoteApiError, match=r"^in sim.getObjectType: object does not exist\.$"):
        sim.getObjectType(during)
    assert sim.getObject("/marker") == kept
    assert sim.getObjectPosition(kept) == pytest.approx([0.1, 0.2, 0.3])
    assert during not in sim.getObjectsInTree(sim.handle_scene)
    # removal while stopped is for good; loadScene clears everything created
    sim.removeObject(kept)
    with pytest.raises(RemoteApiError, match=r"^in sim.removeObject: object does not exist\.$"):
        sim.removeObject(kept)
    assert sim.removeObjects([kept, during]) is None  # unknown handles are skipped, as in CoppeliaSim
    again = sim.createDummy(0.01)
    assert again > during  # handles are not reused
    sim.loadScene("cart_table")
    assert not sim.isHandle(again)


@pytest.mark.parametrize("engine_sim", ["ref_sim", "mj_sim"])
def test_scene_objects_are_protected(request, engine_sim):
    """The engines without created shapes: scene objects protected, shapes refused with why."""
    sim = request.getfixturevalue(engine_sim)
    cart, table = sim.getObject("/Cart"), sim.getObject("/Table")
    dummy = sim.createDummy(0.01)
    with pytest.raises(RemoteApiError, match="object belongs to the scene: 'Cart' cannot be removed"):
        sim.removeObjects([dummy, cart])
    assert sim.isHandle(dummy)  # nothing was removed
    with pytest.raises(RemoteApiError, match="belongs to the scene: its parent cannot be changed"):
        sim.setObjectParent(cart, -1, True)
    with pytest.raises(RemoteApiError, match="belongs to the scene: its alias cannot be changed"):
        sim.setObjectAlias(table, "Top")
    with pytest.raises(RemoteApiError, match="belongs to the scene: its mass cannot be changed"):
        sim.setShapeMass(cart, 1.0)
    with pytest.raises(RemoteApiError, match="cannot be moved in this scene"):
        sim.setObjectPosition(cart, [0.0, 0.0, 0.0])
    params = sim.callScriptFunction("getParameters@Table", sim.scripttype_childscript)
    assert sim.getShapeMass(cart) == params["cart_mass"] and sim.getShapeMass(table) == params["table_mass"]
    with pytest.raises(RemoteApiError, match="cannot create physical objects"):
        sim.createPrimitiveShape(sim.primitiveshape_spheroid, [0.1, 0.1, 0.1])
    sim.removeObject(sim.handle_all)  # every created object; the scene's stay
    assert not sim.isHandle(dummy) and sim.isHandle(cart)
    sim.setStepping(True)
    sim.startSimulation()
    assert len(sim.callScriptFunction("envStep@Table", sim.scripttype_childscript, 1.0)) == 4


def test_parents_aliases_and_relative_poses(ref_sim):
    sim = ref_sim
    pivot, table = sim.getObject("/pivot"), sim.getObject("/Table")
    marker = sim.createDummy(0.01)
    sim.setObjectAlias(marker, "my marker!")
    assert sim.getObjectAlias(marker) == "my_marker_"  # CoppeliaSim's alias rule
    sim.setObjectPosition(marker, [0.1, 0.0, 0.5])
    assert sim.setObjectParent(marker, table, True) == 1
    assert sim.getObjectPosition(marker) == pytest.approx([0.1, 0.0, 0.5])  # kept in place
    assert sim.getObjectAlias(marker, 2) == "/pivot/Table/my_marker_"
    assert sim.getObject("/Table/my_marker_") == marker
    rel = sim.getObjectPosition(marker, sim.handle_parent)
    sim.setJointPosition(pivot, 0.2)  # the table tilts: its child follows
    assert sim.getObjectPosition(marker, table) == pytest.approx(rel, abs=1e-12)
    assert sim.getObjectOrientation(marker)[1] == pytest.approx(0.2, abs=1e-12)
    sim.setJointPosition(pivot, 0.0)

    child = sim.createDummy(0.01)
    sim.setObjectParent(child, marker, False)  # not in place: its local pose is kept
    assert sim.getObjectPosition(child, marker) == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    with pytest.raises(RemoteApiError, match="object is ancestor of desired parent"):
        sim.setObjectParent(marker, child, True)
    sim.setObjectOrientation(child, [0.1, -0.2, 0.3], sim.handle_parent)
    assert sim.getObjectOrientation(child, sim.handle_parent) == pytest.approx([0.1, -0.2, 0.3], abs=1e-12)
    q = [0.0, 0.0, math.sin(0.25), math.cos(0.25)]
    sim.setObjectQuaternion(child, q)
    assert sim.getObjectQuaternion(child) == pytest.approx(q, abs=1e-12)
    sim.setObjectQuaternion(child | sim.handleflag_wxyzquat, [q[3], q[0], q[1], q[2]])
    assert sim.getObjectQuaternion(child) == pytest.approx(q, abs=1e-12)
    sim.setObjectPose(child, [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 2.0])  # normalized, as in CoppeliaSim
    assert sim.getObjectPose(child) == pytest.approx([1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0], abs=1e-12)
    world = sim.getObjectPosition(child)
    sim.removeObject(marker)  # its child stays, in place, under the marker's parent
    assert sim.getObjectParent(child) == table
    assert sim.getObjectPosition(child) == pytest.approx(world, abs=1e-12)


# --- limits and bad input ------------------------------------------------------------------------
def test_cap_on_created_objects(ref_sim):
    sim = ref_sim
    handles = [sim.createDummy(0.01) for _ in range(1000)]
    with pytest.raises(RemoteApiError, match="too many created objects: at most 1000 per scene"):
        sim.createDummy(0.01)
    sim.removeObjects(handles[:10])
    assert sim.isHandle(sim.createDummy(0.01))


@pytest.mark.parametrize("func, args, message", [
    ("sim.createPrimitiveShape", [3, [0.0, 1.0, 1.0]], "sizes must be positive"),
    ("sim.createPrimitiveShape", [3, [-1.0, 1.0, 1.0]], "sizes must be positive"),
    ("sim.createPrimitiveShape", [3, [math.nan, 1.0, 1.0]], r"invalid data\.$"),
    ("sim.createPrimitiveShape", [3, [math.inf, 1.0, 1.0]], r"invalid data\.$"),
    ("sim.createPrimitiveShape", [3, [1.0, 1.0]], "incorrect table size"),
    ("sim.createPrimitiveShape", [8, [1.0, 1.0, 1.0]], "invalid primitive type"),
    ("sim.createPrimitiveShape", [4, [0.1, 0.1, 0.2]], "three equal sizes"),
    ("sim.createPrimitiveShape", ["x", [1.0, 1.0, 1.0]], "argument 1 is not an integer"),
    ("sim.createDummy", [math.nan], "invalid data"),
    ("sim.createDummy", [-0.1], "invalid data"),
    ("sim.createDummy", [0.01, [1.0]], "incorrect table size"),
    ("sim.createDummy", [], "requires more arguments"),
])
def test_bad_creation_arguments(pb_sim, pybullet_server, func, args, message):
    with RemoteApiClient(pybullet_server.address) as c:
        with pytest.raises(RemoteApiError, match=message):
            c.call(func, args)
    assert pb_sim.getObjectsInTree(pb_sim.handle_scene) == [0, 1, 2, 3, 4]  # nothing was created


def test_bad_masses_poses_and_aliases(pb_sim):
    sim = pb_sim
    box = sim.createPrimitiveShape(sim.primitiveshape_cuboid, [0.1, 0.1, 0.1])
    for bad in (math.nan, math.inf, -1.0, 0.0, 1e9):
        with pytest.raises(RemoteApiError, match="invalid data: the mass"):
            sim.setShapeMass(box, bad)
    sim.setShapeMass(box, 1e-12)
    assert sim.getShapeMass(box) == 1e-7  # raised to CoppeliaSim's minimum
    with pytest.raises(RemoteApiError, match=r"^in sim.setObjectPosition: invalid data\.$"):
        sim.setObjectPosition(box, [math.nan, 0.0, 0.0])
    with pytest.raises(RemoteApiError, match=r"^in sim.setObjectQuaternion: invalid data\.$"):
        sim.setObjectQuaternion(box, [0.0, 0.0, 0.0, 0.0])
    with pytest.raises(RemoteApiError, match="incorrect table size"):
        sim.setObjectPose(box, [0.0] * 6)
    with pytest.raises(RemoteApiError, match="alias is too long"):
        sim.setObjectAlias(box, "x" * 129)
    with pytest.raises(RemoteApiError, match="object is not a shape"):
        sim.setShapeMass(sim.createDummy(0.01), 1.0)
    assert sim.getObjectPosition(box) == [0.0, 0.0, 0.0]  # unchanged by the refused calls
