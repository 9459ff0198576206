"""What a real robot brings that the simulation lacks, on the client's side of the wire: noise on
the ZMP the foot sensors give, and a control delay. (Link masses and foot friction are the
scene's: ``setParameter@Robot`` ``mass_scale`` and ``foot_friction``.)

Both wrap a ``BipedEnv`` (any env whose observation starts with the ZMP (p_x, p_y) in metres)
and change nothing else: the reward is still the env's, from the true ZMP, since the question is
how a strategy fares when its inputs are worse, not how its score is counted.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np


class ZmpNoise(gym.Wrapper):
    """Adds independent Gaussian noise of ``sigma_m`` metres to the observed p_x and p_y at every
    reset and step (a force/torque sensor's error, a few mm on the ZMP); seeded by ``reset``."""

    def __init__(self, env: gym.Env, sigma_m: float) -> None:
        super().__init__(env)
        self.sigma_m = float(sigma_m)
        self._rng = np.random.default_rng()

    def _noisy(self, obs):
        obs = np.array(obs, dtype=np.float32, copy=True)
        obs[:2] += self._rng.normal(0.0, self.sigma_m, size=2).astype(np.float32)
        return obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        obs, info = self.env.reset(seed=seed, options=options)
        return self._noisy(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._noisy(obs), reward, terminated, truncated, info


class ControlDelay(gym.Wrapper):
    """Each action reaches the robot ``steps`` control steps late (a bus and a motor driver's
    latency); until then the previous ones act, and before the first, a zero command."""

    def __init__(self, env: gym.Env, steps: int = 1) -> None:
        super().__init__(env)
        if steps < 1:
            raise ValueError(f"a delay is at least one step, got {steps}")
        self.steps = int(steps)
        self._queue: list[np.ndarray] = []

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        zero = np.zeros(self.action_space.shape, dtype=self.action_space.dtype)
        self._queue = [zero] * self.steps
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        self._queue.append(np.asarray(action, dtype=self.action_space.dtype))
        return self.env.step(self._queue.pop(0))
