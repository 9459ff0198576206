"""Classical reference controller for the cart-table: a discrete LQR on the linearized model.

It shows the ceiling an RL agent can be compared with. It takes the parameter dict returned by
``sim.callScriptFunction('getParameters@Table', ...)``, so the client never imports sim_server.

Linearization about θ = θ̇ = x = ẋ = 0 (table inertia I_p, table mass m_t at height l_t, cart M at
z_c, u = f − c ẋ the net force along the top). The two rows are

    (M z_c² + I_p) θ̈ + M z_c ẍ = M g (z_c θ + x) + m_t g l_t θ       # Eq. (6), table terms added
    M z_c θ̈ + M ẍ = u + M g θ                                        # corrected Eq. (5), 2nd line

so that θ̈ = (M g x + m_t g l_t θ − z_c u) / I_p and ẍ = u/M + g θ − z_c θ̈. With I_p → 0 the
paper's massless table makes this singular (see the research notes).

Eq. (7)–(8) view: Kajita's target ZMP p_d = x − (z_c / g) ẍ is what the cart acceleration
commands; Eq. (8) says θ̈ grows with p_d. The LQR chooses f (hence ẍ, hence p_d) from the full
state instead of from a hand-set p_d.
"""
from __future__ import annotations

import math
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

    def from_observation(self, obs: Sequence[float]) -> float:
        """Force for the env's observation (cos θ, sin θ, θ̇, x, ẋ) (paper Section 3.2)."""
        cos_t, sin_t, theta_dot, x, x_dot = (float(v) for v in obs)
        return self.force(math.atan2(sin_t, cos_t), theta_dot, x, x_dot)
