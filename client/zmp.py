"""Zero moment point from the two feet's six-axis force/torque sensors, Eqs. (1)–(4) of Liu et al.

Sensor convention (that of the ``biped`` scene's ``sim.readForceSensor``, and the one Eqs. (1)–(2)
are written in): the wrench the ground exerts on the robot through the sole, measured at the sensor
origin, d metres above the ground, in the sensor frame (x forward, y left, z up while the foot is
flat). Standing, f_z > 0 is the weight the foot carries. A ground force f at the sole point
(p_x, p_y, −d) (sensor frame) has the moment τ = (p_x, p_y, −d) × f about the sensor, so
τ_x = p_y f_z + d f_y and τ_y = −p_x f_z − d f_x; solving gives Eqs. (1)–(2).

Eqs. (1)–(2) give each foot's ZMP relative to its sensor, in the sensor's axes. To combine the feet
(Eqs. (3)–(4)) they must share one frame, so each is moved to world coordinates by adding the
sensor's world position (``sim.getObjectPosition(sensor, -1)``; the feet stay flat and aligned
with the world axes, so no rotation is needed). All lengths in metres, forces in newtons.
"""
from __future__ import annotations

from typing import Sequence

MIN_LOAD_N = 1.0  # N: below this a foot carries nothing and its Eq. (1)–(2) point is undefined


def foot_zmp(force: Sequence[float], torque: Sequence[float], d: float) -> tuple[float, float]:
    """One foot's ZMP (m) relative to its sensor origin, in the sensor's x–y axes."""
    fx, fy, fz = force
    tx, ty, _ = torque
    px = (-ty - fx * d) / fz  # Eq. (1)
    py = (tx - fy * d) / fz  # Eq. (2)
    return px, py


def zmp(
    force_r: Sequence[float], torque_r: Sequence[float], pos_r: Sequence[float],
    force_l: Sequence[float], torque_l: Sequence[float], pos_l: Sequence[float],
    d: float,
) -> tuple[float, float, float]:
    """Both feet's ZMP (world x, y in m) by Eqs. (3)–(4), and the total vertical force (N).

    ``pos_*``: sensor world positions (m). A foot with f_z < ``MIN_LOAD_N`` (lifted) drops out,
    which is what Eqs. (3)–(4) do in the limit f_z → 0. With neither foot loaded (the robot in
    the air) the ZMP does not exist: returns NaN coordinates.
    """
    sx = sy = sz = 0.0
    for f, t, pos in ((force_r, torque_r, pos_r), (force_l, torque_l, pos_l)):
        fz = f[2]
        if fz < MIN_LOAD_N:
            continue
        px, py = foot_zmp(f, t, d)
        sx += (pos[0] + px) * fz  # Eq. (3), numerator
        sy += (pos[1] + py) * fz  # Eq. (4), numerator
        sz += fz
    if sz <= 0.0:
        return float("nan"), float("nan"), 0.0
    return sx / sz, sy / sz, sz


def zmp_from_observation(obs: dict, d: float) -> tuple[float, float, float]:
    """Eqs. (3)–(4) from the scene's ``envStep@Robot`` / ``getObservation@Robot`` dict."""
    return zmp(obs["fR"], obs["tR"], obs["pR"], obs["fL"], obs["tL"], obs["pL"], d)


def read_zmp(sim, right_sensor: int, left_sensor: int, d: float) -> tuple[float, float, float]:
    """Eqs. (1)–(4) read through the remote API only: ``sim.readForceSensor`` for the wrenches and
    ``sim.getObjectPosition`` for the sensors' world positions."""
    _, f_r, t_r = sim.readForceSensor(right_sensor)
    _, f_l, t_l = sim.readForceSensor(left_sensor)
    p_r = sim.getObjectPosition(right_sensor, -1)
    p_l = sim.getObjectPosition(left_sensor, -1)
    return zmp(f_r, t_r, p_r, f_l, t_l, p_l, d)
