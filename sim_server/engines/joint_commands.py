"""What a joint command means, the same for every engine whose scenes register their objects
as entries (pybullet, MuJoCo): the control modes, and the setters and getters of the API that
only read and write an entry's commanded values. How a commanded value reaches the physics is
the engine's own ``_apply_motor``.

An entry (each engine's ``_Entry``) carries ``obj``, ``mode``, ``force_limit``, ``max_force``,
``target_force``, ``target_velocity`` and ``target_position``; the engine keeps them in
``self._entries`` (by handle) and ``self._by_alias``.
"""
from __future__ import annotations

from typing import Any

from .base import OBJECT_JOINT, OBJECT_SHAPE, EngineError, SceneObject

PASSIVE, FORCE, VELOCITY, POSITION = "passive", "force", "velocity", "position"
JOINT_MODES = (PASSIVE, FORCE, VELOCITY, POSITION)


class JointCommands:
    """Mixin for an Engine with ``_entries``, ``_by_alias`` and ``_apply_motor(entry)``: the
    lookups of an entry by handle (any object, a joint, a shape) and the joint commands."""

    _entries: list
    _by_alias: dict[str, int]

    def handle_of(self, alias: str) -> int:
        return self._by_alias[alias]

    def objects(self) -> list[SceneObject]:
        return [e.obj for e in self._entries]

    def _entry(self, handle: int) -> Any:
        if not isinstance(handle, int) or not 0 <= handle < len(self._entries):
            raise EngineError("object does not exist.")
        return self._entries[handle]

    def _joint(self, handle: int) -> Any:
        e = self._entry(handle)
        if e.obj.object_type != OBJECT_JOINT:
            raise EngineError("object is not a joint.")
        return e

    def _shape(self, handle: int) -> Any:
        e = self._entry(handle)
        if e.obj.object_type != OBJECT_SHAPE:
            raise EngineError("object is not a shape.")
        return e

    def set_joint_target_force(self, handle: int, force: float) -> None:
        """FORCE mode: force/torque applied from the next pass on (clipped); motors: max force."""
        e = self._joint(handle)
        force = float(force)
        if e.mode == FORCE:
            if e.force_limit is not None:
                force = max(-e.force_limit, min(e.force_limit, force))
            e.target_force = force
        elif e.mode in (VELOCITY, POSITION):
            e.max_force = abs(force)
            self._apply_motor(e)
        else:
            raise EngineError("joint is passive: it has no force control.")

    def get_joint_target_force(self, handle: int) -> float:
        e = self._joint(handle)
        return e.target_force if e.mode == FORCE else e.max_force

    def set_joint_target_velocity(self, handle: int, target: float) -> None:
        e = self._joint(handle)
        if e.mode != VELOCITY:
            raise EngineError("joint is not in velocity control mode.")
        e.target_velocity = float(target)
        self._apply_motor(e)

    def set_joint_target_position(self, handle: int, target: float) -> None:
        e = self._joint(handle)
        if e.mode != POSITION:
            raise EngineError("joint is not in position control mode.")
        e.target_position = float(target)
        self._apply_motor(e)
