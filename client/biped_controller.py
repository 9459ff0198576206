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
chosen by a grid search (k_φ 10–120, k_φ̇ 0–24, k_θ 0–2) on 21 impacts (2.75–4.25 kg × 0°, 15°,
30° release) with the scene's waist acceleration limit (30 rad/s²) in place: the robot then
stands, feet planted (largest slide < 1 cm), after impacts up to ≈ 19–20 N·s, against
≈ 17–18 N·s with the waist locked. That margin is small because it is physics, not tuning:
with the feet flat, the support polygon's toe edge can stop a forward CoM velocity of at most
(x_toe − x_CoM)·sqrt(g/z_c) ≈ 0.44 m/s (the capture limit of the linear inverted pendulum),
≈ 22 N·s on a 50 kg robot, and a waist can only bring a struck robot closer to that limit, by
taking the impact's spin about the CoM into the upper body instead of the legs. Without the
acceleration limit the same law bang-bangs the waist and slides the feet across the floor.
Units: φ rad, φ̇ rad/s, θ rad, ω rad/s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ModelZmpController:
    k_lean: float = 40.0  # (rad/s) per rad of forward lean
    k_lean_rate: float = 8.0  # (rad/s) per rad/s of lean rate
    k_waist: float = 1.0  # 1/s: return of the upper body to upright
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


@dataclass
class ZmpFeedback:
    """The same strategy from the paper's own state only (Section 3.2: ZMP, waist angle and rate).

    ω_waist = K_p · max(0, p_x − p_0) − K_θ · θ_waist: pitch the upper body forward as soon as the
    ZMP (m, from the support polygon's centre) runs past p_0 towards the toe, and bring it back
    upright otherwise. Gains from a grid search on 18 impacts (3.0–4.25 kg × 0°, 15°, 30°): it
    saves as many as ``ModelZmpController`` there, which shows that the four-number state the
    agents see carries a saving feedback (the ZMP stuck at the toe says "tipping").
    """

    k_zmp: float = 100.0  # (rad/s) per m of ZMP beyond p_0
    zmp_threshold: float = 0.09  # m, p_0: three quarters of the way to the toe edge (0.12 m)
    k_waist: float = 3.0  # 1/s
    max_velocity: float = 3.0  # rad/s

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        px, theta = float(obs[0]), float(obs[2])
        w = self.k_zmp * max(0.0, px - self.zmp_threshold) - self.k_waist * theta
        return np.array([np.clip(w, -self.max_velocity, self.max_velocity)], dtype=np.float32)

    __call__ = act
