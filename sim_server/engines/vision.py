"""Vision sensors: CoppeliaSim's cameras that hand images to a client (docs/protocol.md, Vision
sensors).

A scene declares its sensors (each of ours has one, ``/Camera``, framing the robot from the side
as the paper's Figures 8 and 12 do); the protocol layer offers ``sim.handleVisionSensor`` (take a
picture), ``sim.getVisionSensorImg`` (read it) and ``sim.getVisionSensorResolution``, and the
resolution through ``sim.get/setObjectInt32Param`` with ``sim.visionintparam_resolution_x/_y``.

Why rendering happens only in ``sim.handleVisionSensor`` (CoppeliaSim's "explicit handling"): a
picture costs tens of milliseconds on the CPU, a pass a fraction of one, so a sensor that rendered
every pass would make training, which never looks, many times slower. Nothing here runs during a
pass; a scene with a camera steps exactly as fast as one without (``bench/bench_vision.py``).

Frames and images follow CoppeliaSim:

* The sensor looks along its own +z axis, +y is up in the image and +x points to the image's
  left (a right-handed frame seen from behind the sensor).
* ``perspective_angle`` (rad) is the view angle across the larger side of the image.
* An image is RGB, one byte per channel, rows from the **bottom** of the picture up (the first
  row of ``getVisionSensorImg``'s bytes is the bottom one), pixels left to right.

This module knows no physics engine: an engine that can draw implements
``Engine.render_vision_sensor`` (the pybullet engines, with pybullet's CPU TinyRenderer); the
reference cart-table engine cannot and says so.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .base import OBJECT_VISION_SENSOR, EngineError, SceneObject

# Limits of a side, in pixels. CoppeliaSim's own limit is larger; ours keeps one picture
# (≈ 50 ms at 320×240 with the TinyRenderer) within about a second at the largest, because the
# server renders on its one thread and every other client waits meanwhile.
RESOLUTION_MIN, RESOLUTION_MAX = 1, 1024
DEFAULT_RESOLUTION = (256, 256)  # CoppeliaSim's default for a new vision sensor
DEFAULT_PERSPECTIVE_ANGLE = math.radians(60.0)  # CoppeliaSim's default
DEFAULT_NEAR, DEFAULT_FAR = 0.01, 20.0  # m, clipping planes
BACKGROUND = (0.80, 0.86, 0.92)  # RGB in [0, 1]: a light sky where nothing is drawn


def _normalize(v: Sequence[float]) -> list[float]:
    n = math.sqrt(sum(c * c for c in v))
    if n == 0.0:
        raise ValueError("zero vector")
    return [c / n for c in v]


def _cross(a: Sequence[float], b: Sequence[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def quaternion_from_axes(x: Sequence[float], y: Sequence[float], z: Sequence[float]) -> list[float]:
    """Unit quaternion [qx, qy, qz, qw] of the rotation whose matrix has columns x, y, z."""
    m00, m01, m02 = x[0], y[0], z[0]
    m10, m11, m12 = x[1], y[1], z[1]
    m20, m21, m22 = x[2], y[2], z[2]
    trace = m00 + m11 + m22
    # Shepperd's method: divide by the largest of the four candidates, never by a small number.
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = [(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s]
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = [0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s]
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = [(m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = [(m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s]
    return _normalize(q)


def look_at(eye: Sequence[float], target: Sequence[float],
            up: Sequence[float] = (0.0, 0.0, 1.0)) -> list[float]:
    """Quaternion of a sensor at ``eye`` looking at ``target`` (its +z), ``up`` up in the image
    (its +y, made orthogonal to the view), +x to the image's left, as CoppeliaSim's sensors."""
    z = _normalize([t - e for t, e in zip(target, eye)])
    x = _normalize(_cross(up, z))
    y = _cross(z, x)
    return quaternion_from_axes(x, y, z)


def _rotate(q: Sequence[float], v: Sequence[float]) -> list[float]:
    x, y, z, w = q
    # v + 2 w (u × v) + 2 u × (u × v), u = (x, y, z): a unit quaternion's rotation
    u = (x, y, z)
    t = [2.0 * c for c in _cross(u, v)]
    ut = _cross(u, t)
    return [v[i] + w * t[i] + ut[i] for i in range(3)]


@dataclass
class VisionSensor:
    """One vision sensor of a scene: where it is, what it sees, and its last picture.

    ``image`` is None until the first ``sim.handleVisionSensor``; then an array of shape
    (resolution y, resolution x, 3), uint8 RGB, row 0 the **bottom** of the picture."""

    obj: SceneObject
    position: list[float]
    quaternion: list[float]
    resolution: list[int] = field(default_factory=lambda: list(DEFAULT_RESOLUTION))
    perspective_angle: float = DEFAULT_PERSPECTIVE_ANGLE
    near: float = DEFAULT_NEAR
    far: float = DEFAULT_FAR
    image: np.ndarray | None = None
    renders: int = 0  # pictures taken so far: stepping must never add to it

    @property
    def handle(self) -> int:
        return self.obj.handle

    def set_resolution(self, axis: int, value: int) -> None:
        """Side ``axis`` (0 = x, 1 = y) in pixels. The last picture no longer matches the
        sensor, so it is dropped (the next ``getVisionSensorImg`` needs a new one)."""
        if not RESOLUTION_MIN <= value <= RESOLUTION_MAX:
            raise EngineError(f"invalid resolution: {value} (each side {RESOLUTION_MIN} to "
                              f"{RESOLUTION_MAX} pixels here).")
        if self.resolution[axis] != value:
            self.resolution[axis] = int(value)
            self.image = None

    def set_pose(self, position: Sequence[float], quaternion: Sequence[float]) -> None:
        self.position = [float(v) for v in position]
        self.quaternion = _normalize([float(v) for v in quaternion])

    def view(self) -> tuple[list[float], list[float], list[float]]:
        """(eye, a point it looks at, the image's up vector), world frame."""
        forward = _rotate(self.quaternion, (0.0, 0.0, 1.0))
        up = _rotate(self.quaternion, (0.0, 1.0, 0.0))
        return list(self.position), [p + f for p, f in zip(self.position, forward)], up

    def vertical_fov_deg(self) -> float:
        """The view angle across the image's height, in degrees (what OpenGL-style projections
        take), from CoppeliaSim's angle across the larger side."""
        rx, ry = self.resolution
        if ry >= rx:
            return math.degrees(self.perspective_angle)
        return math.degrees(2.0 * math.atan(math.tan(0.5 * self.perspective_angle) * ry / rx))


def make_sensor(handle: int, alias: str, eye: Sequence[float], target: Sequence[float],
                resolution: tuple[int, int] = DEFAULT_RESOLUTION,
                perspective_angle_deg: float = 60.0) -> VisionSensor:
    """A sensor under the world at ``eye`` looking at ``target`` (z up in the image)."""
    return VisionSensor(SceneObject(handle, alias, OBJECT_VISION_SENSOR, -1),
                        [float(v) for v in eye], look_at(eye, target), list(resolution),
                        math.radians(perspective_angle_deg))


def crop(image: np.ndarray, pos: Sequence[int], size: Sequence[int]) -> np.ndarray:
    """The part of a bottom-up image that ``getVisionSensorImg``'s ``pos`` (x, y of its
    bottom-left pixel) and ``size`` (0 = up to the edge) ask for; out of the image is an error."""
    h, w = image.shape[:2]
    x0, y0 = int(pos[0]), int(pos[1])
    sx = int(size[0]) or w - x0
    sy = int(size[1]) or h - y0
    if x0 < 0 or y0 < 0 or sx <= 0 or sy <= 0 or x0 + sx > w or y0 + sy > h:
        raise EngineError("invalid arguments: the region lies outside the image.")
    return image[y0:y0 + sy, x0:x0 + sx]


def encode(image: np.ndarray, options: int) -> bytes:
    """The bytes ``getVisionSensorImg`` returns: RGB, or bit 0 of ``options`` one grey byte per
    pixel (the channels' mean, as CoppeliaSim), or bit 1 RGBA (alpha 255: nothing here is
    transparent)."""
    if options & 1:
        grey = image.astype(np.uint16).sum(axis=2) // 3
        return grey.astype(np.uint8).tobytes()
    if options & 2:
        alpha = np.full(image.shape[:2] + (1,), 255, dtype=np.uint8)
        return np.concatenate([image, alpha], axis=2).tobytes()
    return np.ascontiguousarray(image).tobytes()
