"""The classical, non-learning controllers: the reference lines a learner is measured against.

Every controller is a policy in the one convention of ``client.rollout``: ``policy(obs, info)``
returns the env's action (an array of shape (1,)).

## Cart-table: a discrete LQR on the linearized model (``CartTableLQR``).

It shows the ceiling an RL agent can be compared with. It takes the parameter dict returned by
``sim.callScriptFunction('getParameters@Table', ...)``, so the client never imports sim_server.

Linearization about θ = θ̇ = x = ẋ = 0 (table inertia I_p, table mass m_t at height l_t, cart M at
z_c, u = f − c ẋ the net force along the top). The two rows are

    (M z_c² + I_p) θ̈ + M z_c ẍ = M g (z_c θ + x) + m_t g l_t θ       # Eq. (6), table terms added
    M z_c θ̈ + M ẍ = u + M g θ                                        # corrected Eq. (5), 2nd line

so that θ̈ = (M g x + m_t g l_t θ − z_c u) / I_p and ẍ = u/M + g θ − z_c θ̈. With I_p → 0 the
paper's massless table makes this singular (docs/decisions.md, Eq. (5)).

Eq. (7)–(8) view: Kajita's target ZMP p_d = x − (z_c / g) ẍ is what the cart acceleration
commands; Eq. (8) says θ̈ grows with p_d. The LQR chooses f (hence ẍ, hence p_d) from the full
state instead of from a hand-set p_d.

## Biped: model ZMP control of the upper body (``ModelZmpController``, ``ZmpFeedback``), and the
locked waist (``LockedWaist``).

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

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.linalg import expm, solve_discrete_are



def linearized_model(params: dict) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A, B) of state (θ, θ̇, x, ẋ) [rad, rad/s, m, m/s] and input f [N]."""
    M, g, z_c = params["cart_mass"], params["gravity"], params["z_c"]
    I_p, c = params["table_inertia_pivot"], params["rolling_resistance"]
    mgl = params["table_mass"] * g * params["table_com_height"]
    # θ̈ = (M g x + m_t g l_t θ − z_c (f − c ẋ)) / I_p
    th_row = np.array([mgl / I_p, 0.0, M * g / I_p, z_c * c / I_p])
    th_f = -z_c / I_p
    # ẍ = (f − c ẋ)/M + g θ − z_c θ̈
    x_row = np.array([g, 0.0, 0.0, -c / M]) - z_c * th_row
    x_f = 1.0 / M - z_c * th_f
    A = np.array([[0.0, 1.0, 0.0, 0.0], th_row, [0.0, 0.0, 0.0, 1.0], x_row])
    B = np.array([[0.0], [th_f], [0.0], [x_f]])
    return A, B


def zoh_discretize(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization (the engines hold f over each pass of dt s)."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    phi = expm(block * dt)
    return phi[:n, :n], phi[:n, n:]


class CartTableLQR:
    """Discrete LQR u = −K s with the force saturated at ±force_limit (N).

    Weights: Q penalizes θ hardest (the task) and x enough to keep the cart near the middle;
    R is scaled by f_max² so that full force costs about as much as a 0.1 rad tilt."""

    def __init__(
        self,
        params: dict,
        dt: float = 0.01,
        q: Sequence[float] = (100.0, 1.0, 10.0, 1.0),
        r: float | None = None,
    ) -> None:
        self.params = dict(params)
        self.dt = float(dt)
        self.force_limit = float(params["force_limit"])
        A, B = linearized_model(params)
        Ad, Bd = zoh_discretize(A, B, self.dt)
        Q = np.diag(q)
        R = np.array([[1.0 / self.force_limit**2 if r is None else r]])
        P = solve_discrete_are(Ad, Bd, Q, R)
        self.gain = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)[0]  # K, shape (4,)
        self._k = [float(k) for k in self.gain]

    def force(self, theta: float, theta_dot: float, x: float, x_dot: float) -> float:
        """Cart force (N), saturated at ±force_limit."""
        k = self._k
        f = -(k[0] * theta + k[1] * theta_dot + k[2] * x + k[3] * x_dot)
        return max(-self.force_limit, min(self.force_limit, f))

    def __call__(self, obs: Sequence[float], info: dict | None = None) -> np.ndarray:
        """Force (N) for the env's observation (cos θ, sin θ, θ̇, x, ẋ) (paper Section 3.2)."""
        cos_t, sin_t, theta_dot, x, x_dot = (float(v) for v in obs)
        return np.array([self.force(math.atan2(sin_t, cos_t), theta_dot, x, x_dot)])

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
class VelocityAsAcceleration:
    """A waist-velocity controller driven through the acceleration reading of the action
    (``BipedEnv(waist_action='acceleration')``): it asks for the acceleration that brings the
    waist's measured rate (``obs[3]``) to the controller's velocity target within one step,
    clipped to the bound. The same strategy, so the classical baseline means the same thing
    under both readings."""

    controller: object
    dt: float = 0.01                  # s, one env step
    max_acceleration: float = 30.0    # rad/s², the env's action bound

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        target = float(np.asarray(self.controller(obs, info)).reshape(-1)[0])
        a = (target - float(obs[3])) / self.dt
        return np.array([np.clip(a, -self.max_acceleration, self.max_acceleration)], dtype=np.float32)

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
