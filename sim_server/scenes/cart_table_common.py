"""What every cart-table engine shares: object layout, geometry, script functions.

Objects (handles in this order, parents before children):
``pivot`` (revolute, ground→table, θ rad, > 0 tilts the top towards +x), ``Table`` (shape),
``slider`` (prismatic, table→cart, x m along the top, 0 at its middle), ``Cart`` (shape),
``Camera`` (vision sensor under the world, framing the cart-table from the side: docs/protocol.md,
Vision sensors).

Reported frames (world, z up, pivot at the origin): ``Table`` = the middle of the top, at z_c along
the table's axis; ``Cart`` = the cart's point mass; ``pivot`` = the origin, fixed to the ground;
``slider`` = the middle of the top, fixed to the table. All rotate about +y by θ.
No pybullet import here: the reference engine must run without it.
"""
from __future__ import annotations

import dataclasses
import math
from numbers import Real

from ..engines.base import (
    JOINT_PRISMATIC,
    JOINT_REVOLUTE,
    OBJECT_JOINT,
    OBJECT_SHAPE,
    OBJECT_VISION_SENSOR,
    EngineError,
    SceneObject,
    SceneReload,
    ScriptFunction,
)
from .cart_table_params import CartTableParams

PIVOT, TABLE, SLIDER, CART, CAMERA = 0, 1, 2, 3, 4

OBJECTS = (
    SceneObject(PIVOT, "pivot", OBJECT_JOINT, -1, JOINT_REVOLUTE),
    SceneObject(TABLE, "Table", OBJECT_SHAPE, PIVOT),
    SceneObject(SLIDER, "slider", OBJECT_JOINT, TABLE, JOINT_PRISMATIC),
    SceneObject(CART, "Cart", OBJECT_SHAPE, SLIDER),
    SceneObject(CAMERA, "Camera", OBJECT_VISION_SENSOR, -1),
)
# What a copy of the scene holds in a server with several instances (docs/protocol.md, Instances
# and batches): the physical objects only; the one camera belongs to the single-instance scene.
INSTANCE_OBJECTS = OBJECTS[:4]

# The camera, seen from -y: the pivot at the bottom middle, the 2 m top (±1 m, at 0.8 m) across
# the picture with room for a 15° tilt, +x (the top's forward tilt) to the right.
CAMERA_VIEW = {"eye": (0.0, -4.2, 0.65), "target": (0.0, 0.0, 0.65),
               "resolution": (320, 240), "perspective_angle_deg": 38.0}


def tilt_quaternion(theta: float) -> list[float]:
    """Quaternion [qx, qy, qz, qw] of a rotation by ``theta`` rad about +y."""
    return [0.0, math.sin(0.5 * theta), 0.0, math.cos(0.5 * theta)]


def point_on_table(theta: float, along: float, up: float) -> list[float]:
    """World position of the table-frame point (along x, up z): R_y(θ)·[along, 0, up]."""
    c, s = math.cos(theta), math.sin(theta)
    return [along * c + up * s, 0.0, -along * s + up * c]


# Parameters whose change moves the table's inertia about the pivot: it follows them (the top as
# a uniform rod, cart_table_params) unless set itself afterwards.
_INERTIA_FROM = ("table_mass", "table_com_height", "top_length")


def changed_parameters(params: CartTableParams, name: object, value: object) -> CartTableParams:
    """``params`` with one value changed (``setParameter@Table``), or EngineError naming what
    is allowed. Every value is a positive finite number (rolling resistance may be 0)."""
    fields = [f.name for f in dataclasses.fields(CartTableParams)]
    if name not in fields:
        raise EngineError(f"setParameter@Table: unknown parameter {name!r} "
                          f"(parameters: {', '.join(fields)}).")
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise EngineError(f"setParameter@Table: {name} must be a finite number.")
    value = float(value)
    if value < 0.0 or (value == 0.0 and name != "rolling_resistance"):
        raise EngineError(f"setParameter@Table: {name} must be "
                          + (">= 0." if name == "rolling_resistance" else "> 0."))
    new = dataclasses.replace(params, **{name: value})
    if name in _INERTIA_FROM:
        new = dataclasses.replace(new, table_inertia_pivot=new.table_mass * (
            new.table_com_height ** 2 + new.top_length ** 2 / 12.0))
    return new


def set_parameter_function(engine: object) -> ScriptFunction:
    """``setParameter@Table(name, value)``, stopped only: the scene is rebuilt with the new
    parameters (``SceneReload``) and the reply is the full parameter dict, as
    ``getParameters@Table`` will give it."""
    def call(name: object = None, value: object = None, *extra: object) -> SceneReload:
        if extra:
            raise EngineError("setParameter@Table expects two arguments: a name and a value.")
        new = changed_parameters(engine.params, name, value)
        return SceneReload({"params": new}, [new.as_dict()])
    return ScriptFunction(call=call)


def clip_force(force: object, limit: float) -> float:
    """A finite cart force (N) clipped to ±limit; accepts a number or a one-element list."""
    if isinstance(force, (list, tuple)) and len(force) == 1:
        force = force[0]
    if isinstance(force, bool) or not isinstance(force, Real) or not math.isfinite(force):
        raise EngineError("force must be a finite number.")
    return max(-limit, min(limit, float(force)))


class CartTableScripts:
    """Mixin giving an Engine the cart-table's script functions (``'name@Table'``).

    Needs ``self.params`` (CartTableParams) and the Engine joint getters/setters."""

    params: CartTableParams

    def cart_table_state(self) -> list[float]:
        """[θ (rad), θ̇ (rad/s), x (m), ẋ (m/s)]."""
        return [
            self.get_joint_position(PIVOT),
            self.get_joint_velocity(PIVOT),
            self.get_joint_position(SLIDER),
            self.get_joint_velocity(SLIDER),
        ]

    def _env_step_call(self, *args: object) -> list:
        if len(args) != 1:
            raise EngineError("envStep expects one argument: the cart force (N).")
        self.set_joint_target_force(SLIDER, clip_force(args[0], self.params.force_limit))
        return []

    def script_functions(self) -> dict[str, ScriptFunction]:
        return {
            "getParameters@Table": ScriptFunction(call=lambda *a: [self.params.as_dict()]),
            "setParameter@Table": set_parameter_function(self),
            "getState@Table": ScriptFunction(call=lambda *a: [self.cart_table_state()]),
            # One RL step per round trip: apply the force, the server runs one pass, reply state.
            "envStep@Table": ScriptFunction(
                call=self._env_step_call, advances=True, after=lambda: [self.cart_table_state()]
            ),
        }
