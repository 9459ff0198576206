"""Classical, non-learning reference for the biped: model ZMP control of the upper body.

The struck robot tips forward about its toes: the ZMP runs to the toe edge and stays there
(Fig. 12b), so once the heel is up the ZMP no longer says how far the robot leans. The controller
therefore reads the lean of the rigid legs as an IMU in the pelvis would (``sim.getObjectQuaternion``
/ ``sim.getObjectVelocity`` of ``Pelvis``; ``BipedEnv`` passes them as ``info['lean']``,
``info['lean_rate']``), besides the waist state of the observation.

Cart–table reading (Section 3.1). Eq. (8), θ̈ = g/(x_d² + z_c²) · p_d + g z_c/(x_d² + z_c²) · θ,
says the table's tilt θ (here: the legs' lean φ about the toe) is steered by the target ZMP p_d,
and Eq. (7) realises p_d by the cart's acceleration (here: the upper body pitching about the
waist). Choosing p_d to oppose the lean and its rate, p_d = −(a φ + b φ̇), means accelerating the
upper body forward while the robot leans and tips forward: the waist's reaction torque pitches
the legs back and puts the heel down, pulling the ZMP back inside the support polygon. At the
velocity level of our action that is

    ω_waist = K_φ · φ + K_φ̇ · φ̇ − K_θ · θ_waist        (clipped to the action bound)

where the last term brings the upper body back upright once the lean has gone. The gains were
chosen by a coarse grid search on the impacts of the calibration (3–10 kg, 0–30° release):
with them the robot survives impacts up to ≈ 30–33 N·s, against ≈ 17 N·s with the waist locked,
but it does so by bang-bang chattering at ±3 rad/s that slides the feet 17–79 cm (measured in
``reproduction/fall_probability.py``): it is not a balance recovery with the feet planted. Units: φ rad, φ̇ rad/s, θ rad, ω rad/s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ModelZmpController:
    k_lean: float = 12.0  # (rad/s) per rad of forward lean
    k_lean_rate: float = 8.0  # (rad/s) per rad/s of lean rate
    k_waist: float = 3.0  # 1/s: return of the upper body to upright
    max_velocity: float = 3.0  # rad/s, the env's action bound

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        """Waist velocity target (rad/s) from the env's observation and its ``info``."""
        theta = float(obs[2])
        w = self.k_lean * info["lean"] + self.k_lean_rate * info["lean_rate"] - self.k_waist * theta
        return np.array([np.clip(w, -self.max_velocity, self.max_velocity)], dtype=np.float32)

    __call__ = act


class LockedWaist:
    """Baseline: the waist held still (velocity target 0) throughout."""

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        return np.zeros(1, dtype=np.float32)

    __call__ = act
