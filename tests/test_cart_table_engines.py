"""Engine-level tests of the cart-table scene: pybullet vs reference, Eq. (6), lifecycle, LQR.

Agreement tolerance (pybullet vs reference, 1 s from 1°): 1e-3 rad and 1e-3 m. The reference is
RK4 and converged to ~3e-11 (checked against a 4× finer step), so the gap is pybullet's
semi-implicit Euler, first order in its 0.5 ms substep: measured ~2e-4 rad unforced and ~7e-4 rad
with ±5 N steps (the tilt then reaches ~40°, far outside the env's ±15°). MuJoCo (the optional
``mujoco`` extra; skipped without it) integrates with RK4 at the reference's own 2.5 ms step and
meets the same tolerance by far: measured ~5e-13 rad; it is held to ``TOL_MUJOCO`` as well.
"""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pybullet as p
import pytest
from scipy.linalg import expm

from client.controllers import CartTableLQR, linearized_model
from sim_server.catalogue import create_engine, engine_names, scene_names
from sim_server.engines.base import (
    JOINT_PRISMATIC, JOINT_REVOLUTE, OBJECT_JOINT, OBJECT_SHAPE, OBJECT_VISION_SENSOR, EngineError,
)
from sim_server.engines.pybullet_base import PybulletEngine
from sim_server.scenes.cart_table_params import CartTableParams
from sim_server.scenes.cart_table_pybullet import PybulletCartTable
from sim_server.scenes.cart_table_reference import ReferenceCartTable

from reproduction.studies.scene_facts import FORCE_STEPS, balance, trajectory

DT = 0.01  # s, the paper's step
PIVOT, TABLE, SLIDER, CART = 0, 1, 2, 3
TOL_THETA, TOL_X = 1e-3, 1e-3  # rad, m (see module docstring)
TOL_MUJOCO = 1e-9  # rad and m: the same scheme and step as the reference, so rounding only


def _mujoco_cart_table(**kwargs):
    pytest.importorskip("mujoco")
    from sim_server.scenes.cart_table_mujoco import MujocoCartTable

    return MujocoCartTable(**kwargs)


# Engines compared with the reference: (name, constructor taking params=, tolerance on θ and x).
COMPARED = [("pybullet", PybulletCartTable, TOL_THETA), ("mujoco", _mujoco_cart_table, TOL_MUJOCO)]


@pytest.fixture(params=["reference", "pybullet", "mujoco"])
def engine(request):
    if request.param == "mujoco":
        pytest.importorskip("mujoco")
    e = create_engine(request.param, "cart_table")
    yield e
    e.close()




@pytest.mark.parametrize("name, make, tol", COMPARED, ids=[c[0] for c in COMPARED])
@pytest.mark.parametrize("profile", ["zero", "steps"])
def test_engines_agree_over_one_second(profile, name, make, tol):
    forces = [0.0] * 100 if profile == "zero" else FORCE_STEPS
    ref = trajectory(ReferenceCartTable(), math.radians(1.0), forces)
    other = trajectory(make(), math.radians(1.0), forces)
    err_theta = np.abs(other[:, 0] - ref[:, 0]).max()
    err_x = np.abs(other[:, 2] - ref[:, 2]).max()
    print(f"{name} {profile}: max |Δθ| = {err_theta:.2e} rad, max |Δx| = {err_x:.2e} m")
    assert err_theta < tol and err_x < tol
    assert abs(ref[-1, 0]) > math.radians(5)  # the comparison covers a real fall, not rest


@pytest.mark.parametrize("name, make, tol", COMPARED, ids=[c[0] for c in COMPARED])
def test_engines_agree_with_strong_rolling_resistance(name, make, tol):
    # Guards the viscous model in every engine (c = 2 N·s/m makes it matter).
    prm = CartTableParams(rolling_resistance=2.0)
    forces = [10.0] * 10 + [0.0] * 40
    ref = trajectory(ReferenceCartTable(params=prm), 0.02, forces)
    other = trajectory(make(params=prm), 0.02, forces)
    free = trajectory(ReferenceCartTable(), 0.02, forces)
    assert np.abs(other[:, 2] - ref[:, 2]).max() < tol
    assert np.abs(free[:, 2] - ref[:, 2]).max() > 10 * TOL_X


@pytest.mark.parametrize("name, make, tol", COMPARED, ids=[c[0] for c in COMPARED])
def test_poses_and_velocities_agree(name, make, tol):
    ref, pb = ReferenceCartTable(), make()
    for e in (ref, pb):
        e.set_joint_position(PIVOT, 0.1)
        e.set_joint_position(SLIDER, 0.3)
        e.start()
        for _ in range(10):
            e.step(DT)
    # Same geometry: the engine's poses equal the reference formulas at its own joint state (to
    # pybullet's float-precision link poses), and the engines agree within the trajectory
    # tolerance.
    mirror = ReferenceCartTable()
    mirror.state = pb.cart_table_state()
    for h in range(4):
        (p1, q1), (p2, q2), (p3, q3) = ref.get_object_pose(h), pb.get_object_pose(h), mirror.get_object_pose(h)
        assert np.allclose(p2, p3, atol=1e-6) and np.allclose(q2, q3, atol=1e-6), h
        assert np.allclose(p1, p2, atol=TOL_X) and np.allclose(q1, q2, atol=TOL_THETA), h
    for h in (TABLE, CART):
        (v2, w2), (v3, w3) = pb.get_object_velocity(h), mirror.get_object_velocity(h)
        assert np.allclose(v2, v3, atol=1e-6) and np.allclose(w2, w3, atol=1e-6), h
    # Geometry: the cart sits at R_y(θ)[x, 0, z_c] with the pivot at the origin.
    theta, _, x, _ = ref.cart_table_state()
    z_c = ref.params.z_c
    expected = [x * math.cos(theta) + z_c * math.sin(theta), 0.0, -x * math.sin(theta) + z_c * math.cos(theta)]
    assert np.allclose(ref.get_object_pose(CART)[0], expected, atol=1e-12)


def test_objects_and_script_functions(engine):
    objs = engine.objects()
    assert [(o.alias, o.object_type, o.parent, o.joint_type) for o in objs] == [
        ("pivot", OBJECT_JOINT, -1, JOINT_REVOLUTE),
        ("Table", OBJECT_SHAPE, PIVOT, None),
        ("slider", OBJECT_JOINT, TABLE, JOINT_PRISMATIC),
        ("Cart", OBJECT_SHAPE, SLIDER, None),
        ("Camera", OBJECT_VISION_SENSOR, -1, None),
    ]
    fns = engine.script_functions()
    (params,) = fns["getParameters@Table"].call()
    assert params["force_limit"] == 50.0 and params["z_c"] == 0.8 and len(params) == 9
    env_step = fns["envStep@Table"]
    assert env_step.advances
    engine.set_joint_position(PIVOT, 0.01)
    engine.start()
    env_step.call(1e6)  # clipped to f_max
    engine.step(DT)
    (state,) = env_step.after()
    assert engine.get_joint_force(SLIDER) == 50.0 and state[3] > 0.0
    assert fns["getState@Table"].call() == [state]
    with pytest.raises(EngineError):
        env_step.call(float("nan"))
    with pytest.raises(EngineError):
        engine.set_joint_target_force(PIVOT, 1.0)  # passive
    engine.stop()


def test_linearized_eq6_near_upright():
    """Both engines follow the linearized model (Eq. 6 with table inertia) for 0.1 s from 0.01°."""
    prm = ReferenceCartTable().params.as_dict()
    A, _ = linearized_model(prm)
    s0 = np.array([math.radians(0.01), 0.0, 0.0, 0.0])
    lin = np.array([expm(A * DT * (k + 1)) @ s0 for k in range(10)])
    # Reference: the nonlinear terms are O(θ²) ~ 1e-8 relative. pybullet adds its first-order
    # Euler error: measured 2e-4 (θ) and 5e-3 (x, which starts at rest and only follows θ).
    pybullet_rtol = np.array([1e-3, 1e-3, 1e-2, 1e-3])
    for e, rtol in ((ReferenceCartTable(), 1e-6), (PybulletCartTable(), pybullet_rtol)):
        out = trajectory(e, s0[0], [0.0] * 10)
        err = (np.abs(out - lin) / np.abs(lin).max(axis=0)).max(axis=0)
        print(f"{type(e).__name__}: max relative deviation from Eq. (6) (θ, θ̇, x, ẋ) = {err}")
        assert np.all(err < rtol)


def test_start_stop_restores_and_setters_set_next_start(engine):
    engine.set_joint_position(PIVOT, 0.02)
    engine.set_joint_position(SLIDER, -0.1)
    engine.set_joint_target_force(SLIDER, 3.0)
    engine.start()
    for _ in range(20):
        engine.step(DT)
    engine.set_joint_target_force(SLIDER, -7.0)
    engine.step(DT)
    assert abs(engine.get_joint_position(PIVOT) - 0.02) > 1e-3
    engine.stop()
    assert engine.cart_table_state() == pytest.approx([0.02, 0.0, -0.1, 0.0], abs=1e-12)
    assert engine.get_joint_target_force(SLIDER) == 3.0
    # Set while stopped: the next run starts there, and two runs are identical.
    engine.set_joint_position(PIVOT, -0.01)
    first = trajectory(engine, -0.01, [0.0] * 5)
    second = trajectory(engine, -0.01, [0.0] * 5)
    assert np.array_equal(first, second)
    assert engine.get_joint_position(PIVOT) == pytest.approx(-0.01, abs=1e-12)


def episode(controller, theta0: float, seconds: float = 10.0) -> tuple[float | None, float, float]:
    """Reference-engine episode: (fall time or None, max |θ| rad, max |f| N)."""
    return balance(ReferenceCartTable(), controller.force if controller else None, theta0, seconds)


@pytest.mark.parametrize("degrees", [1.0, 0.5, -0.5])
def test_lqr_holds_ten_seconds(degrees):
    e = ReferenceCartTable()
    lqr = CartTableLQR(e.script_functions()["getParameters@Table"].call()[0], dt=DT)
    fell, max_theta, max_force = episode(lqr, math.radians(degrees))
    print(f"LQR from {degrees}°: held={fell is None}, max |θ| = {math.degrees(max_theta):.2f}°, max |f| = {max_force:.1f} N")
    assert fell is None and max_force <= e.params.force_limit
    # called on the env's observation (cos θ, sin θ, θ̇, x, ẋ) it is the same law
    s = (0.03, -0.2, 0.1, 0.4)
    assert lqr((math.cos(s[0]), math.sin(s[0]), *s[1:]))[0] == pytest.approx(lqr.force(*s))


@pytest.mark.parametrize("degrees,low,high", [(1.0, 0.9, 1.3), (0.5, 1.1, 1.5)])
def test_zero_force_falls(degrees, low, high):
    fell, _, _ = episode(None, math.radians(degrees))
    print(f"zero force from {degrees}°: |θ| > 15° after {fell} s")
    assert fell is not None and low < fell < high


@pytest.mark.parametrize("name, make, tol", COMPARED, ids=[c[0] for c in COMPARED])
def test_external_wrenches_agree(name, make, tol):
    """add_force_and_torque (world force at the COM, torque) acts the same in every engine."""
    outs = []
    for e in (ReferenceCartTable(), make(), ReferenceCartTable()):
        e.set_joint_position(PIVOT, 0.01)
        e.set_joint_position(SLIDER, 0.2)
        e.start()
        states = []
        for k in range(50):
            if k < 5 and len(outs) < 2:  # the third run is the unpushed control
                e.add_force_and_torque(CART, [3.0, 0.0, -2.0], None)
                e.add_force_and_torque(TABLE, [1.0, 0.0, 1.0], [0.0, 0.5, 0.0])
            e.step(DT)
            states.append(e.cart_table_state())
        outs.append(np.array(states))
    ref, other, unpushed = outs
    assert np.abs(other[:, [0, 2]] - ref[:, [0, 2]]).max() < tol
    assert np.abs(unpushed[:, 0] - ref[:, 0]).max() > 0.1


def test_fresh_pybullet_engine_first_run_equals_later_runs():
    """The first run after construction is bit-identical to later ones (saveState/restoreState)."""
    e = PybulletCartTable()
    try:
        runs = [trajectory(e, math.radians(1.0), FORCE_STEPS[:30]) for _ in range(3)]
    finally:
        e.close()
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[1], runs[2])


class _BoxOnPlane(PybulletEngine):
    """Minimal contact scene for the base class: a box resting on a plane."""

    def build(self) -> None:
        cid = self.client
        p.createMultiBody(0.0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid), physicsClientId=cid)
        box = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.1, 0.1, 0.1], physicsClientId=cid)
        body = p.createMultiBody(1.0, box, basePosition=[0.0, 0.0, 0.1], physicsClientId=cid)
        self.add_shape("Box", body)


def test_fresh_pybullet_contact_scene_first_run_equals_later_runs():
    """Contacts: restoreState only rewrites the manifolds the snapshot holds, so the first run's
    final contacts (and their warm-start impulses) used to leak into every later run: the first
    reset of a fresh biped server differed from the rest. The box stays put (pushed below the
    friction limit), so its contact points persist from one run to the next."""
    e = _BoxOnPlane()

    def one_run() -> list:
        e.start()
        for k in range(40):
            e.add_force_and_torque(0, [2.0 if k < 20 else -2.0, 0.0, -5.0], None)
            e.step(DT)
        out = e.get_object_pose(0) + e.get_object_velocity(0)
        e.stop()
        return out

    try:
        runs = [one_run() for _ in range(3)]
    finally:
        e.close()
    assert runs[0] == runs[1] == runs[2]


def test_catalogue_lists_pairs_and_names_them_on_error():
    assert engine_names() == ["mujoco", "pybullet", "reference"]
    assert scene_names() == ["biped", "cart_table"]
    assert scene_names("reference") == ["cart_table"]
    assert scene_names("mujoco") == ["biped", "cart_table"]
    with pytest.raises(ValueError, match=r"cannot load scene 'biped'; available: mujoco/biped, "
                                         r"mujoco/cart_table, pybullet/biped, pybullet/cart_table, "
                                         r"reference/cart_table$"):
        create_engine("reference", "biped")
    with pytest.raises(ValueError, match=r"scene 'cart_table' on engine 'mujoco' has one instance "
                                         r"only"):
        create_engine("mujoco", "cart_table", instances=2)


def test_mujoco_missing_is_one_clear_error():
    """Without the optional package, --engine mujoco fails at start with one sentence (how to
    install it), not a traceback. A real server process, with ``mujoco`` hidden from import."""
    code = ("import sys; sys.modules['mujoco'] = None\n"
            "from sim_server.cli import main\n"
            "sys.exit(main(['--engine', 'mujoco', '--bind', 'tcp://127.0.0.1:0']))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "the mujoco engine needs the 'mujoco' package" in out.stderr
    assert "Traceback" not in out.stderr


def test_reference_engine_needs_no_pybullet():
    """The catalogue imports a scene module only when its engine is built."""
    code = ("import sys; import sim_server.server; from sim_server.simulation import Simulation; "
            "Simulation('reference', 'cart_table').close(); assert 'pybullet' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
