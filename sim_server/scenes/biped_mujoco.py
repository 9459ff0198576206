"""The biped struck by a pendulum ball in MuJoCo: the scene of ``biped_pybullet`` (aliases,
control, sensor convention, hit signals, script functions; its module doc is the description)
on another engine, for the sim-to-sim comparison of docs/engines.md.

The MJCF is written from ``biped_model``'s links (``biped_links``, ``pendulum_links``), so the
bodies, masses, inertias, joint placements and limits are the very numbers the URDF gives
pybullet. What MuJoCo needs said differently, and why:

* Contact: MuJoCo's are soft (a spring-damper in constraint space), pybullet's rigid. The time
  constant of both ``CONTACT_SOLREF`` (floor) and ``BALL_SOLREF`` is 2 ms: at MuJoCo's default
  20 ms the soles sink and rock on their edges and the robot fell from balls it stands in
  pybullet. A 2 ms contact needs 0.5 ms steps (``substeps`` = 20, where pybullet takes 1 ms):
  at 1 ms the toe edge chattered after the hit (normal force std ≈ 300 N over 0.3 s, against
  ≈ 7 N at 0.5 ms and a smooth ≈ 470 N in pybullet). The floor is critically damped;
  the ball's damping ratio is 5 because pybullet's contact has no restitution (the ball and the
  back move on together), while at ratio 1 the ball rebounded off the back and gave the robot
  ~30 % more momentum. Who touches whom is pybullet's: loadURDF turns self-collision off, so
  robot geoms have ``contype`` 1 and ``conaffinity`` 0 (never each other) and the floor
  ``conaffinity`` 1; the ball collides through explicit pairs with every robot geom that has a
  collision shape, which also carry pybullet's friction for that pair (``BALL_FRICTION``).
  Friction elsewhere: the same Coulomb coefficient ``FRICTION``, no torsional or rolling friction
  (pybullet's defaults), on an elliptic cone (Coulomb's own, where pybullet's solver uses two
  directions) with ``impratio`` 10, which makes MuJoCo's soft friction hold without creep.
* Leg servos: pybullet's position motors are constraints solved with the contacts; here joint
  equalities, which MuJoCo solves the same way, stiff (``HOLD_SOLREF``). They have no torque
  limit, pybullet's 3000 N·m (``LEG_MAX_TORQUE``): measured peaks are in docs/engines.md. A stiff
  ``<position>`` actuator instead made the robot hop off the floor after the impact
  (``mujoco_base``, joint modes).
* Waist: pybullet's velocity motor is a constraint reaching its target within the torque limit
  each step; here a ``<velocity>`` actuator (gain ``WAIST_KV``) under the same torque limit,
  integrated implicitly (``implicitfast``): the velocity follows a command step within a few
  ms (measured: 0.33, 0.63, 0.94, 1.04 rad/s after the 4 passes of a 1 rad/s command; pybullet
  0.31, 0.62, 0.93, 1.04).
* "No ball" (ball mass 0): the pendulum is held at its release angle by a joint equality
  (pybullet: a strong velocity motor).

Force sensors: MuJoCo's ``<force>``/``<torque>`` at a site on the sole give the ankle block's
action on the sole about the site, in the site frame; the scene's convention is the sole's action
on the ankle block, hence ``sensor_sign`` = -1 (checked by tests/test_biped.py's weight and ZMP
tests, parametrized over engines).
"""
from __future__ import annotations

import math

import numpy as np

from ..engines.base import SignalStore
from ..engines.mujoco_base import PASSIVE, POSITION, VELOCITY, MujocoEngine, mujoco
from . import biped_model as bm
from .biped_common import CAMERA_VIEW, FRICTION, LEG_MAX_TORQUE, BipedScripts
from .biped_instances import BipedInstances

HOLD_SOLREF = (0.002, 1.0)  # s, damping ratio of the leg holds: as stiff as 1 ms steps allow
# N·m·s/rad: the upper body (≈ 1.5 kg·m² about the waist) follows within ≈ 3 ms, and the servo's
# reference, which moves ≤ 0.3 rad/s a pass, never asks for the 500 N·m limit. A stiffer gain
# (1e4) saturated the limit, where MuJoCo's implicit step still uses the unclamped gain: the
# waist then rang and even moved against its command (module doc, Waist).
WAIST_KV = 500.0
CONTACT_SOLREF = (0.002, 1.0)  # s, damping ratio of the sole–floor contact (module doc)
BALL_SOLREF = (0.002, 5.0)  # s, damping ratio of the ball's contacts (module doc)
# pybullet multiplies two bodies' friction coefficients; the pendulum keeps its default 0.5, so
# the ball meets the robot with FRICTION × 0.5. MuJoCo takes the larger one, hence explicit pairs.
BALL_FRICTION = 0.5


def _f(x: float) -> str:
    return f"{x:.6g}"  # the URDF's precision, so both engines get the same numbers


def _v(t) -> str:
    return " ".join(_f(a) for a in t)


def _body(link: bm.Link, pos, children: str, joint: str = "") -> str:
    """One MJCF body: inertia from biped_model, a geom per box and sphere."""
    m, c, inertia = bm.link_inertial(link.boxes, link.spheres)
    collide = 'contype="1" conaffinity="0"' if link.collide else 'contype="0" conaffinity="0"'
    if link.name == "ball":
        collide = 'contype="0" conaffinity="0"'  # its contacts are the explicit pairs of biped_mjcf
    geoms = "".join(
        f'<geom name="{link.name}_{k}" type="box" size="{_v([s / 2 for s in b.size])}" '
        f'pos="{_v(b.xyz)}" {collide}/>' for k, b in enumerate(link.boxes))
    geoms += "".join(
        f'<geom name="{link.name}_s{k}" type="sphere" size="{_f(s.radius)}" pos="{_v(s.xyz)}" '
        f'{collide}/>' for k, s in enumerate(link.spheres))
    return (f'<body name="{link.name}" pos="{_v(pos)}">{joint}'
            f'<inertial pos="{_v(c)}" mass="{_f(m)}" diaginertia="{_v(inertia)}"/>'
            f'{geoms}{children}</body>')


def _tree(links: list[bm.Link], name: str, sites: dict[str, str]) -> str:
    """MJCF of ``name``'s subtree, each link's joint (if not fixed) at its body's origin."""
    link = next(k for k in links if k.name == name)
    kids = "".join(_tree(links, k.name, sites) for k in links if k.parent == name)
    kids += sites.get(name, "")
    joint = ""
    if link.joint_type == "revolute":
        joint = (f'<joint name="{link.joint}" type="hinge" axis="0 1 0" limited="true" '
                 f'range="{_f(link.limits[0])} {_f(link.limits[1])}"/>')
    elif link.joint_type == "continuous":
        joint = f'<joint name="{link.joint}" type="hinge" axis="0 1 0"/>'
    return _body(link, link.origin, kids, joint)


def biped_mjcf(d: bm.BipedDimensions, pd: bm.PendulumDimensions, timestep: float) -> str:
    """MJCF of the ground, the biped standing (pelvis at hip height) and the pendulum."""
    links = bm.biped_links(d)
    sites = {f"{s}_sole": f'<site name="{s}_sensor" pos="0 0 0"/>' for s in ("left", "right")}
    robot = _tree(links, "pelvis", sites).replace(
        '<body name="pelvis" pos="0 0 0">',
        f'<body name="pelvis" pos="0 0 {_f(d.hip_height)}"><freejoint name="root"/>', 1)
    pend_links = bm.pendulum_links(pd)
    pendulum = _tree(pend_links, "pivot", {}).replace(
        '<body name="pivot" pos="0 0 0">', f'<body name="pivot" pos="{_v(pd.pivot(d))}">', 1)
    legs = [f"{s}_{j}" for s in ("left", "right") for j in bm.LEG_JOINTS]
    holds = "".join(f'<joint name="{j}_hold" joint1="{j}" polycoef="0 0 0 0 0" '
                    f'solref="{_v(HOLD_SOLREF)}"/>' for j in legs)
    motors = (f'<velocity name="waist_motor" joint="{bm.WAIST_JOINT}" kv="{_f(WAIST_KV)}" '
               f'forcelimited="true" forcerange="-1 1"/>')
    sensors = "".join(f'<force name="{s}_force" site="{s}_sensor"/>'
                      f'<torque name="{s}_torque" site="{s}_sensor"/>' for s in ("left", "right"))
    solref = _v(CONTACT_SOLREF)
    # The ball meets every robot geom that collides, with pybullet's friction for that pair and
    # a stiffer contact (module doc).
    robot_geoms = [f"{k.name}_{i}" for k in links if k.collide for i in range(len(k.boxes))]
    robot_geoms += [f"{k.name}_s{i}" for k in links if k.collide for i in range(len(k.spheres))]
    mu = _f(FRICTION * BALL_FRICTION)
    pairs = "".join(f'<pair geom1="ball_s0" geom2="{g}" condim="3" friction="{mu} {mu} 0 0 0" '
                    f'solref="{_v(BALL_SOLREF)}"/>' for g in robot_geoms)
    return f"""<mujoco model="biped">
  <compiler angle="radian"/>
  <option timestep="{timestep!r}" gravity="0 0 {-bm.G!r}" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <default><geom friction="{_f(FRICTION)} 0 0" condim="3" solref="{solref}"/></default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" contype="0" conaffinity="1"/>
    {robot}
    {pendulum}
  </worldbody>
  <contact>{pairs}</contact>
  <equality>{holds}<joint name="pendulum_hold" joint1="pendulum" polycoef="0 0 0 0 0" active="false"/></equality>
  <actuator>{motors}</actuator>
  <sensor>{sensors}</sensor>
</mujoco>"""


class MujocoBiped(BipedScripts, MujocoEngine):
    """ASIMO-like biped + pendulum in MuJoCo; aliases and handles as ``PybulletBiped``'s."""

    scene_name = "biped"
    substeps = 20  # 0.5 ms steps (module doc, Contact)
    sensor_sign = -1.0  # module doc, Force sensors

    def __init__(self, signals: SignalStore | None = None,
                 robot: bm.BipedDimensions = bm.BipedDimensions(),
                 pendulum: bm.PendulumDimensions = bm.PendulumDimensions()) -> None:
        self._init_biped(robot, pendulum)
        super().__init__(signals)
        self._reset_signals()

    def mjcf(self) -> str:
        return biped_mjcf(self.robot_dims, self.pendulum_dims, timestep=0.01 / self.substeps)

    def build(self) -> None:
        m = self.model
        self.pelvis = self.add_shape("Pelvis", "pelvis")
        self.waist = self.add_joint("waist", bm.WAIST_JOINT, parent=self.pelvis, mode=VELOCITY,
                                    actuator="waist_motor",
                                    max_force=self.parameters["waist_max_torque"])
        self.torso = self.add_shape("Torso", "torso", parent=self.waist)
        self.sensors: dict[str, int] = {}
        for side in ("left", "right"):
            parent = self.pelvis
            for name, child, body in (("hip", "Thigh", "thigh"), ("knee", "Shank", "shank"),
                                      ("ankle", "AnkleBlock", "ankle_block")):
                jh = self.add_joint(f"{side}{name.capitalize()}", f"{side}_{name}", parent=parent,
                                    mode=POSITION, hold=f"{side}_{name}_hold",
                                    max_force=LEG_MAX_TORQUE)
                parent = self.add_shape(f"{side}{child}", f"{side}_{body}", parent=jh)
            sh = self.add_force_sensor(f"{side}FootSensor", f"{side}_sole", f"{side}_force",
                                       f"{side}_torque", parent=parent)
            self.sensors[side] = sh
            self.add_shape(f"{side}Sole", f"{side}_sole", parent=sh)
        self.pivot = self.add_shape("PendulumPivot", "pivot")
        self.pendulum_joint = self.add_joint("pendulumJoint", "pendulum", parent=self.pivot,
                                             mode=PASSIVE)
        rod = self.add_shape("PendulumRod", "rod", parent=self.pendulum_joint)
        self.ball = self.add_shape("Ball", "ball", parent=rod)
        self.camera = self.add_vision_sensor("Camera", **CAMERA_VIEW)
        obj = mujoco.mjtObj
        self._robot_root = self._id(obj.mjOBJ_BODY, "pelvis")
        self._torso_body = self._id(obj.mjOBJ_BODY, "torso")
        self._ball_geom = self._id(obj.mjOBJ_GEOM, "ball_s0")
        self._floor = self._id(obj.mjOBJ_GEOM, "floor")
        self._soles = {self._id(obj.mjOBJ_GEOM, f"{s}_sole_0") for s in ("left", "right")}
        self._hold = self._id(obj.mjOBJ_EQUALITY, "pendulum_hold")
        self._ball_body = self._id(obj.mjOBJ_BODY, "ball")
        self._robot_bodies = [b for b in range(m.nbody) if int(m.body_rootid[b]) == self._robot_root]
        # The model's masses and inertias, which mass_scale multiplies.
        self._mass0 = m.body_mass[self._robot_bodies].copy()
        self._inertia0 = m.body_inertia[self._robot_bodies].copy()
        self._apply_ball()

    # --- BipedScripts hooks ---------------------------------------------------------------------
    def _apply_ball(self) -> None:
        m, d = self.model, self.data
        mass = float(self.parameters["ball_mass"])
        q0 = bm.release_joint_angle(float(self.parameters["release_angle_deg"]))
        if mass > 0.0:
            r = self.pendulum_dims.ball_radius
            m.body_mass[self._ball_body] = mass
            m.body_inertia[self._ball_body] = [0.4 * mass * r * r] * 3
            self._set_const()
        e = self._entries[self.pendulum_joint]
        d.qpos[e.qpos], d.qvel[e.dof] = q0, 0.0
        # No ball: hold the pendulum where it is released, so nothing ever strikes.
        m.eq_data[self._hold, 0] = q0
        d.eq_active[self._hold] = mass <= 0.0
        mujoco.mj_forward(m, d)

    def _set_const(self) -> None:
        """After a mass change: the constants derived from masses (the solver's inverse
        weights, which scale the contacts' softness) follow. mj_setConst works in qpos0, so
        the state is kept around it."""
        m, d = self.model, self.data
        kind = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(m, kind))
        mujoco.mj_getState(m, d, state, kind)
        mujoco.mj_setConst(m, d)
        mujoco.mj_setState(m, d, state, kind)
        mujoco.mj_forward(m, d)

    def _apply_robot(self) -> None:
        m, scale = self.model, float(self.parameters["mass_scale"])
        m.body_mass[self._robot_bodies] = scale * self._mass0
        m.body_inertia[self._robot_bodies] = scale * self._inertia0
        # MuJoCo takes the larger of two geoms' coefficients: soles and floor both get it (the
        # floor meets only the soles while the robot stands).
        for g in (*self._soles, self._floor):
            m.geom_friction[g, 0] = float(self.parameters["foot_friction"])
        self._set_const()

    def _drive_waist(self, velocity: float) -> None:
        self.data.ctrl[self._entries[self.waist].actuator] = velocity

    def start(self) -> None:
        super().start()
        self._begin_run()

    def stop(self) -> None:
        super().stop()
        self._end_run()

    def step(self, dt: float) -> None:
        self._servo_waist(dt)
        super().step(dt)
        self._after_pass(dt)

    def _ball_touches_torso(self) -> bool:
        m, d = self.model, self.data
        for c in d.contact[:d.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            if self._ball_geom in (g1, g2):
                other = g2 if g1 == self._ball_geom else g1
                if int(m.geom_bodyid[other]) == self._torso_body:
                    return True
        return False

    def contact_cop(self) -> list[float]:
        """[x, y, Σf_n] of the soles' contact points with the floor (world, m and N)."""
        m, d = self.model, self.data
        wrench = np.zeros(6)
        fn = x = y = 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            pair = {int(c.geom1), int(c.geom2)}
            if self._floor not in pair or not pair & self._soles:
                continue
            mujoco.mj_contactForce(m, d, i, wrench)
            f = float(wrench[0])  # normal component, contact frame
            fn, x, y = fn + f, x + c.pos[0] * f, y + c.pos[1] * f
        if fn <= 0.0:
            return [math.nan, math.nan, 0.0]
        return [float(x / fn), float(y / fn), fn]

    def center_of_mass(self) -> list[float]:
        """World CoM of the robot (m): the pelvis's subtree, which is the whole robot."""
        return [float(v) for v in self.data.subtree_com[self._robot_root]]


class MujocoBipedInstances(BipedInstances):
    """``--instances N``: N ``MujocoBiped`` (biped_instances, module doc)."""

    engine_name = "mujoco"
    part_class = MujocoBiped
