"""Objects created through the remote API: ``sim.createDummy`` and ``sim.createPrimitiveShape``
(docs/protocol.md, Created objects).

Every :class:`~sim_server.engines.base.Engine` holds one :class:`CreatedObjects` registry,
``engine.created``. The registry keeps what CoppeliaSim keeps of such an object (handle, alias,
parent, pose relative to the parent, dummy size, primitive sizes, mass, static and respondable
flags) and decides their lifetime; an engine with physics lends it bodies through four hooks
(:meth:`Engine.spawn_body` and friends). Dummies have no physics, so every engine can hold them.

Lifetime (CoppeliaSim's, with the scene restored at stop as everywhere else in this server):

* While stopped the objects are data only, and they belong to the scene: they survive stops.
* ``start()`` snapshots the registry, then asks the engine for one body per shape. A scene that
  never had a created shape therefore starts exactly as before, bit for bit: its engine snapshot
  (e.g. pybullet's ``saveState``) is taken before any created body exists.
* ``stop()`` removes every body, then puts the snapshot back: objects created during the run are
  gone (their handles answer "object does not exist"), objects removed during the run are back,
  and poses, aliases, parents and masses are those of the start.
* Handles are never reused while a scene is loaded; ``sim.loadScene`` builds a new engine, so it
  clears them all.

Poses. A dummy or a static shape is carried by its parent: its pose relative to the parent is the
truth, its world pose follows the parent. A dynamic (non-static) shape is moved by the physics
while running: its world pose comes from its body, and the parent only names a frame.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Sequence

from ..spatial import Pose, compose, invert
from .base import OBJECT_DUMMY, OBJECT_SHAPE, EngineError, SceneObject

if TYPE_CHECKING:
    from .base import Engine

# Limits (docs/protocol.md, Created objects).
MAX_CREATED_OBJECTS = 1000  # alive at once, per loaded scene
MAX_ALIAS_LENGTH = 128
SIZE_MIN, SIZE_MAX = 1e-5, 1e5  # m; CoppeliaSim clamps primitive sizes to this range
MASS_MIN, MASS_MAX = 1e-7, 1e6  # kg; CoppeliaSim raises smaller masses to 1e-7; 1e6 is ours
DENSITY = 500.0  # kg/m³: CoppeliaSim's default mass for a new primitive is its volume times this

# sim.primitiveshape_* that can be created, with CoppeliaSim's default alias.
PRIMITIVE_CUBOID, PRIMITIVE_SPHEROID, PRIMITIVE_CYLINDER = 3, 4, 5
PRIMITIVE_ALIASES = {PRIMITIVE_CUBOID: "Cuboid", PRIMITIVE_SPHEROID: "Sphere", PRIMITIVE_CYLINDER: "Cylinder"}

IDENTITY: Pose = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])

SCENE_OBJECT = "object belongs to the scene: {what}."


def valid_alias(alias: str) -> str:
    """CoppeliaSim's rule: a-z, A-Z, 0-9 and ``_`` only, anything else becomes ``_``; empty is
    ``_``. Ours: at most MAX_ALIAS_LENGTH characters."""
    if len(alias) > MAX_ALIAS_LENGTH:
        raise EngineError(f"alias is too long ({len(alias)} characters, at most {MAX_ALIAS_LENGTH}).")
    out = "".join(c if (c.isascii() and c.isalnum()) or c == "_" else "_" for c in alias)
    return out or "_"


def _finite(values: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in values)


def default_mass(primitive: int, sizes: Sequence[float]) -> float:
    """CoppeliaSim's mass of a new primitive: volume × 500 kg/m³ (sizes are the bounding box)."""
    x, y, z = sizes
    if primitive == PRIMITIVE_CUBOID:
        volume = x * y * z
    elif primitive == PRIMITIVE_SPHEROID:
        volume = math.pi / 6.0 * x * y * z
    else:
        volume = math.pi / 4.0 * x * y * z
    return min(MASS_MAX, max(MASS_MIN, volume * DENSITY))


@dataclass
class Created:
    """One created object. ``local``: its pose relative to its parent (the world for -1)."""

    obj: SceneObject
    local: Pose = field(default_factory=lambda: copy.deepcopy(IDENTITY))
    size: float = 0.0  # dummies: visual only
    primitive: int = 0  # shapes: PRIMITIVE_*
    sizes: tuple[float, float, float] = (0.0, 0.0, 0.0)  # shapes: bounding box x, y, z (m)
    options: int = 0  # sim.createPrimitiveShape's options; none changes the physics
    mass: float = 0.0
    static: bool = True  # CoppeliaSim creates shapes static and not respondable
    respondable: bool = False

    @property
    def handle(self) -> int:
        return self.obj.handle

    @property
    def is_shape(self) -> bool:
        return self.obj.object_type == OBJECT_SHAPE

    @property
    def dynamic(self) -> bool:
        return self.is_shape and not self.static


class CreatedObjects:
    """The created objects of one loaded scene (module docstring)."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self.items: dict[int, Created] = {}  # creation order
        self.version = 0  # bumped on every change of the object list, an alias or a parent
        self.running = False
        self.bodies: dict[int, int] = {}  # handle -> engine body, while running
        self._next_handle: int | None = None
        self._snapshot: dict[int, Created] | None = None
        self._carried: list[Created] | None = None  # static shapes with a parent (cached)

    # --- queries -----------------------------------------------------------------------------
    def __contains__(self, handle: object) -> bool:
        return handle in self.items

    def __len__(self) -> int:
        return len(self.items)

    def objects(self) -> list[SceneObject]:
        return [c.obj for c in self.items.values()]

    def get(self, handle: int) -> Created:
        c = self.items.get(handle)
        if c is None:
            if self._is_scene_object(handle):
                raise EngineError(SCENE_OBJECT.format(what="it was not created through the API"))
            raise EngineError("object does not exist.")
        return c

    def _is_scene_object(self, handle: int) -> bool:
        return any(o.handle == handle for o in self.engine.objects())

    def _exists(self, handle: int) -> bool:
        return handle in self.items or self._is_scene_object(handle)

    def _changed(self) -> None:
        self.version += 1
        self._carried = None

    # --- creation and removal ------------------------------------------------------------------
    def _new_handle(self) -> int:
        if len(self.items) >= MAX_CREATED_OBJECTS:
            raise EngineError(f"too many created objects: at most {MAX_CREATED_OBJECTS} per scene "
                              "(remove some with sim.removeObjects first).")
        if self._next_handle is None:
            self._next_handle = max((o.handle for o in self.engine.objects()), default=-1) + 1
        handle = self._next_handle
        self._next_handle += 1
        return handle

    def create_dummy(self, size: float) -> int:
        if not math.isfinite(size) or size <= 0.0:
            raise EngineError("invalid data: the dummy size must be a positive finite number.")
        c = Created(SceneObject(self._new_handle(), "Dummy", OBJECT_DUMMY), size=size)
        self.items[c.handle] = c
        self._changed()
        return c.handle

    def create_shape(self, primitive: int, sizes: Sequence[float], options: int) -> int:
        if not self.engine.supports_created_shapes:
            raise EngineError(
                f"the {self.engine.engine_name} engine cannot create physical objects (shapes): "
                f"{self.engine.no_shapes_reason}. Dummies can be created; for shapes run the "
                "server with --engine pybullet.")
        if primitive not in PRIMITIVE_ALIASES:
            raise EngineError("invalid primitive type: only sim.primitiveshape_cuboid, "
                              "sim.primitiveshape_spheroid and sim.primitiveshape_cylinder can be created.")
        if not _finite(sizes):
            raise EngineError("invalid data.")
        if any(s <= 0.0 for s in sizes):
            raise EngineError("invalid data: sizes must be positive.")
        sx, sy, sz = (min(SIZE_MAX, max(SIZE_MIN, float(s))) for s in sizes)
        if primitive == PRIMITIVE_SPHEROID and not sx == sy == sz:
            raise EngineError("a spheroid needs three equal sizes here (a sphere): the physics engine "
                              "has no ellipsoid primitive.")
        if primitive == PRIMITIVE_CYLINDER and sx != sy:
            raise EngineError("a cylinder needs equal x and y sizes here: the physics engine has no "
                              "elliptic cylinder primitive.")
        c = Created(SceneObject(self._new_handle(), PRIMITIVE_ALIASES[primitive], OBJECT_SHAPE),
                    primitive=primitive, sizes=(sx, sy, sz), options=int(options),
                    mass=default_mass(primitive, (sx, sy, sz)))
        self.items[c.handle] = c
        self._changed()
        if self.running:
            self._spawn(c)
        return c.handle

    def remove(self, handles: Sequence[int], missing_ok: bool) -> None:
        """Remove ``handles`` (all or none). Children of a removed object are kept, in place,
        under its parent. Unknown handles are skipped with ``missing_ok`` (sim.removeObjects, as in
        CoppeliaSim), else an error (sim.removeObject)."""
        doomed: list[int] = []
        for h in handles:
            if h in self.items:
                if h not in doomed:
                    doomed.append(h)
            elif self._is_scene_object(h):
                alias = next(o.alias for o in self.engine.objects() if o.handle == h)
                raise EngineError(SCENE_OBJECT.format(
                    what=f"{alias!r} cannot be removed (the scene's functions use it)"))
            elif not missing_ok:
                raise EngineError("object does not exist.")
        for h in doomed:
            c = self.items[h]
            for child in [k for k in self.items.values() if k.obj.parent == h]:
                self._reparent(child, c.obj.parent, keep_in_place=True)
            if h in self.bodies:
                self.engine.despawn_body(self.bodies.pop(h))
            self.engine.forget_created(h)
            del self.items[h]
        if doomed:
            self._changed()

    def remove_all(self) -> None:
        self.remove(list(self.items), missing_ok=True)

    # --- hierarchy and alias -----------------------------------------------------------------------
    def set_alias(self, handle: int, alias: str) -> None:
        if handle not in self.items and self._is_scene_object(handle):
            raise EngineError(SCENE_OBJECT.format(what="its alias cannot be changed"))
        c = self.get(handle)
        c.obj.alias = valid_alias(alias)
        self._changed()

    def set_parent(self, handle: int, parent: int, keep_in_place: bool) -> None:
        if handle not in self.items and self._is_scene_object(handle):
            raise EngineError(SCENE_OBJECT.format(what="its parent cannot be changed"))
        c = self.get(handle)
        if parent != -1 and not self._exists(parent):
            raise EngineError("object does not exist.")
        ancestor = parent
        while ancestor != -1:  # only created objects can have a created ancestor
            if ancestor == handle:
                raise EngineError("object is ancestor of desired parent.")
            ancestor = self.items[ancestor].obj.parent if ancestor in self.items else -1
        self._reparent(c, parent, keep_in_place)
        self._changed()

    def _reparent(self, c: Created, parent: int, keep_in_place: bool) -> None:
        world = self.world_pose(c.handle)
        if keep_in_place:
            c.obj.parent = parent
            self._place(c, world)
        else:
            local = compose(invert(self._frame(c.obj.parent)), world)
            c.obj.parent = parent
            self._place(c, compose(self._frame(parent), local))

    # --- poses -------------------------------------------------------------------------------
    def _frame(self, handle: int) -> Pose:
        """World pose of any object's frame (-1: the world)."""
        if handle == -1:
            return copy.deepcopy(IDENTITY)
        if handle in self.items:
            return self.world_pose(handle)
        pos, quat = self.engine.get_object_pose(handle)
        return list(pos), list(quat)

    def world_pose(self, handle: int) -> Pose:
        """World pose; iterative, so that a long chain of parents cannot overflow the stack."""
        chain: list[Pose] = []
        h = handle
        base: Pose = copy.deepcopy(IDENTITY)
        while h != -1:
            c = self.items.get(h)
            if c is None:  # a scene object: the engine knows its pose
                pos, quat = self.engine.get_object_pose(h)
                base = (list(pos), list(quat))
                break
            if c.dynamic and h in self.bodies:
                base = self.engine.body_pose(self.bodies[h])
                break
            chain.append(c.local)
            h = c.obj.parent
        for local in reversed(chain):
            base = compose(base, local)
        return base

    def set_world_pose(self, handle: int, pose: Pose) -> None:
        self._place(self.get(handle), pose)

    def _place(self, c: Created, world: Pose) -> None:
        c.local = compose(invert(self._frame(c.obj.parent)), world)
        if c.handle in self.bodies:
            # CoppeliaSim resets a moved dynamic object: it restarts at rest from the new pose.
            self.engine.set_body_pose(self.bodies[c.handle], world)

    def velocity(self, handle: int) -> tuple[list[float], list[float]]:
        c = self.get(handle)
        if not c.is_shape:
            raise EngineError("object is not a shape.")
        if c.handle in self.bodies:
            return self.engine.body_velocity(self.bodies[c.handle])
        return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]

    # --- dynamics properties ------------------------------------------------------------------
    def shape(self, handle: int) -> Created:
        c = self.get(handle)
        if not c.is_shape:
            raise EngineError("object is not a shape.")
        return c

    def set_mass(self, handle: int, mass: float) -> None:
        c = self.shape(handle)
        if not math.isfinite(mass) or mass <= 0.0 or mass > MASS_MAX:
            raise EngineError(f"invalid data: the mass must be a number in (0, {MASS_MAX:g}] kg.")
        self._respawning(c, lambda: setattr(c, "mass", max(MASS_MIN, float(mass))))

    def set_flag(self, handle: int, name: str, value: bool) -> None:
        c = self.shape(handle)
        self._respawning(c, lambda: setattr(c, name, bool(value)))

    def _respawning(self, c: Created, change: Callable[[], None]) -> None:
        """Apply ``change``; while running, replace the body (CoppeliaSim resets the object:
        it restarts at rest from where it is)."""
        if c.handle not in self.bodies:
            change()
            return
        world = self.world_pose(c.handle)
        self.engine.despawn_body(self.bodies.pop(c.handle))
        change()
        c.local = compose(invert(self._frame(c.obj.parent)), world)
        self._spawn(c, world)

    # --- lifecycle ---------------------------------------------------------------------------------
    def _spawn(self, c: Created, world: Pose | None = None) -> None:
        if world is None:
            world = self.world_pose(c.handle)
        self.bodies[c.handle] = self.engine.spawn_body(c, world)

    def start(self) -> None:
        """Snapshot the objects, then give every shape a body (parents first: creation order
        need not be, so poses are all computed before any body exists)."""
        self._snapshot = copy.deepcopy(self.items)
        shapes = [(c, self.world_pose(c.handle)) for c in self.items.values() if c.is_shape]
        self.running = True
        for c, world in shapes:
            self._spawn(c, world)

    def stop(self) -> None:
        """Remove every body and put the snapshot of :meth:`start` back."""
        for body in self.bodies.values():
            self.engine.despawn_body(body)
        self.bodies.clear()
        self.running = False
        if self._snapshot is not None:
            self.items, self._snapshot = self._snapshot, None
            self._changed()

    def carry(self) -> None:
        """Before a pass: static shapes follow their parents (a dynamic parent, or a scene object,
        may have moved)."""
        if self._carried is None:
            self._carried = [c for c in self.items.values() if c.is_shape and c.static and c.obj.parent != -1]
        for c in self._carried:
            body = self.bodies.get(c.handle)
            if body is not None:
                self.engine.set_body_pose(body, self.world_pose(c.handle))
