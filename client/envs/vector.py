"""The cart-table as a Gymnasium 1.x ``VectorEnv``: N instances of the scene in one sim server
(``sim-server --instances N``), all stepped in one round trip.

Sub-env i is ``CartTableEnv`` exactly (observation, Eq. (23) reward, termination, truncation,
task's θ0; ``client.envs.cart_table``), on instance i of the server's scene: a step sends the N
forces packed as float64 to ``envStepBatch@Table`` and gets the N states back packed
(docs/protocol.md, Instances and batches). With the same seed and actions, sub-env i gives what
``CartTableEnv`` gives with seed ``seed + i`` (Gymnasium's seeding of sub-envs), bit for bit on
the reference engine.

Autoreset: ``AutoresetMode.NEXT_STEP``, as Gymnasium defines it (and its ``AsyncVectorEnv``
default): the step after a sub-env terminated or truncated resets it instead of stepping it,
returning its first observation with reward 0 and neither flag, its action ignored. That reset
travels in the same ``envStepBatch`` call (the server holds the instance still during the pass),
so every step is one round trip. ``reset(options={"reset_mask": m})`` resets only the sub-envs
in ``m`` (a bool array), without touching the others.

``step_async(actions)`` sends the step and returns at once; ``step_wait()`` receives it: the
learner computes while the server steps. :class:`MultiServerVectorEnv` puts several such envs
(one server each, e.g. one per core or machine) behind one ``VectorEnv``, stepping them all
before waiting for any.

The paper trains with one env (Algorithm 1); these are for evaluation grids and data collection.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..transport import Sim, connect
from .cart_table import (DEFAULT_MAX_EPISODE_STEPS, TASK_INITIAL_ANGLE, THETA_LIMIT_RAD,
                         reward_from_theta)


def observations_from_states(states: np.ndarray) -> np.ndarray:
    """Rows (θ, θ̇, x, ẋ) -> rows (cos θ, sin θ, θ̇, x, ẋ) in float32, as
    ``cart_table.observation_from_state`` gives for each (numpy's float64 sin/cos are libm's
    here; tests/test_vector.py checks the equality)."""
    theta = states[:, 0]
    out = np.empty((states.shape[0], 5), dtype=np.float64)
    out[:, 0] = np.cos(theta)
    out[:, 1] = np.sin(theta)
    out[:, 2:] = states[:, 1:]
    return out.astype(np.float32)


def _seeds(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """Gymnasium's rule: None for all, an int s gives s, s+1, ..., or one per sub-env."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"{len(seeds)} seeds for {n} sub-envs")
    return seeds


class CartTableVectorEnv(VectorEnv):
    """``num_envs`` cart-tables (Section 4.1 tasks) on the instances of one sim server."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int | None = None, task: int = 1, sim: Sim = None,
                 engine: str = "pybullet", max_episode_steps: int | None = None,
                 timeout_s: float = 5.0) -> None:
        """``sim`` as for ``CartTableEnv`` (None: an embedded server with ``num_envs``
        instances); a running server must hold at least ``num_envs`` instances (default: as
        many as it holds); the first ``num_envs`` are used and the rest stand still."""
        if task not in TASK_INITIAL_ANGLE:
            raise ValueError(f"task must be 1 (θ0 = 1°) or 2 (θ0 ~ U(-0.5°, 0.5°)), got {task!r}")
        self.task = task
        self.max_episode_steps = int(max_episode_steps or DEFAULT_MAX_EPISODE_STEPS)
        self.connection = connect("cart_table", sim, engine, timeout_s,
                                  instances=num_envs if sim is None and num_envs else 1)
        try:
            self.sim = self.connection.sim
            self.engine = self.connection.engine
            self.address = self.connection.address
            self._script = self.sim.scripttype_childscript
            try:
                self.instances = int(self._call("getInstances@Table"))
            except Exception as exc:
                if "getInstances@Table" not in str(exc):
                    raise
                raise ValueError(f"the server at {self.address} has no batch functions: start it "
                                 "with sim-server --instances N (N ≥ 2)") from None
            n = self.instances if num_envs is None else int(num_envs)
            if not 1 <= n <= self.instances:
                raise ValueError(f"the server at {self.address} holds {self.instances} cart-table "
                                 f"instances; cannot make {n} sub-envs of them")
            self.num_envs = n
            self.params: dict = self._call("getParameters@Table")
            self.dt: float = self.sim.getSimulationTimeStep()
        except BaseException:
            self.connection.close()
            raise
        f_max = float(self.params["force_limit"])
        self.half_top = 0.5 * float(self.params["top_length"])
        self.single_action_space = gym.spaces.Box(-f_max, f_max, shape=(1,), dtype=np.float32)
        high = np.array([1.0, 1.0, np.inf, np.inf, np.inf], dtype=np.float32)
        self.single_observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._steps = np.zeros(n, dtype=np.int64)
        self._sim_time = np.zeros(n)
        self._autoreset = np.zeros(n, dtype=bool)
        self._in_flight: tuple | None = None
        self._sync_reply: Any = None

    # --- the wire ------------------------------------------------------------------------------
    def _call(self, name: str, *args: Any) -> Any:
        return self.sim.callScriptFunction(name, self._script, *args)

    def _send(self, name: str, *args: Any) -> None:
        """Send without waiting where the transport can (ours); else call now, keep the reply."""
        remote = self.connection.remote
        if hasattr(remote, "send") and hasattr(remote, "receive"):
            remote.send("sim.callScriptFunction", [name, self._script, *args])
            self._sync_reply = None
        else:
            self._sync_reply = self._call(name, *args)

    def _receive(self) -> Any:
        remote = self.connection.remote
        if self._sync_reply is None and hasattr(remote, "receive"):
            return remote.receive()
        reply, self._sync_reply = self._sync_reply, None
        return reply

    def _states(self, packed: bytes) -> np.ndarray:
        return np.frombuffer(packed, dtype="<f8").reshape(self.instances, 4)[:self.num_envs]

    # --- initial conditions (Section 4.1) --------------------------------------------------------
    def _rng(self, i: int) -> np.random.Generator:
        if self._rngs[i] is None:
            self._rngs[i] = seeding.np_random(None)[0]
        return self._rngs[i]

    def _initial_angle(self, i: int) -> float:
        """θ0 (rad) of sub-env i's next episode, drawn as ``CartTableEnv.initial_angle``."""
        if self.task == 1:
            return math.radians(1.0)
        return math.radians(float(self._rng(i).uniform(-0.5, 0.5)))

    # --- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """All sub-envs (a fresh simulation run), or those in ``options["reset_mask"]`` (the
        others keep going). ``options["theta0"]``: initial angles (rad), one or one per sub-env."""
        if self._in_flight is not None:
            raise RuntimeError("a step is in flight: step_wait() first")
        n = self.num_envs
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        mask = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        if mask.shape != (n,) or not mask.any():
            raise ValueError(f"reset_mask must be {n} booleans with at least one True")
        for i, s in enumerate(_seeds(seed, n)):
            if mask[i] and s is not None:
                self._rngs[i] = seeding.np_random(s)[0]
        rows = np.flatnonzero(mask)
        forced = options.get("theta0")
        if forced is not None:
            theta0 = np.broadcast_to(np.asarray(forced, dtype=np.float64), (n,))[rows].copy()
        else:
            theta0 = np.array([self._initial_angle(int(i)) for i in rows])
        if mask.all():
            sim = self.sim
            sim.stopSimulation()  # a fresh run: t = 0; it also clears stepping, enabled again below
            while sim.getSimulationState() != sim.simulation_stopped:
                pass
            sim.setStepping(True)
            sim.startSimulation()
        states = self._states(self._call("envResetBatch@Table", rows.tolist(),
                                         theta0.astype("<f8").tobytes()))
        self._steps[rows] = 0
        self._sim_time[rows] = 0.0
        self._autoreset[rows] = False
        full0 = np.zeros(n)
        full0[rows] = theta0
        return observations_from_states(states), {
            "theta0": full0, "_theta0": mask.copy(), "sim_time": self._sim_time.copy(),
            "_sim_time": mask.copy()}

    def step_async(self, actions: np.ndarray) -> None:
        """Send the step (and the pending autoresets); returns at once."""
        if self._in_flight is not None:
            raise RuntimeError("a step is already in flight: step_wait() first")
        low, high = self.single_action_space.low[0], self.single_action_space.high[0]
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)[:, 0]
        forces = np.clip(a, low, high)  # what CartTableEnv.step clips to, element for element
        rows = np.flatnonzero(self._autoreset)
        theta0 = np.array([self._initial_angle(int(i)) for i in rows])
        sent = np.zeros(self.instances)
        sent[:self.num_envs] = forces
        args: list[Any] = [sent.astype("<f8").tobytes()]
        if rows.size:
            args += [rows.tolist(), theta0.astype("<f8").tobytes()]
        self._send("envStepBatch@Table", *args)
        self._in_flight = (forces, rows, theta0)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """The step's result: observations, rewards (Eq. 23), terminated, truncated, infos."""
        if self._in_flight is None:
            raise RuntimeError("no step in flight: step_async() first")
        forces, rows, theta0 = self._in_flight
        try:
            states = self._states(self._receive())
        finally:
            self._in_flight = None
        theta, x = states[:, 0], states[:, 2]
        stepped = ~self._autoreset
        self._steps[stepped] += 1
        self._sim_time[stepped] += self.dt
        reward = reward_from_theta(theta)
        terminated = (np.abs(theta) > THETA_LIMIT_RAD) | (np.abs(x) > self.half_top)
        truncated = ~terminated & (self._steps >= self.max_episode_steps)
        # next-step autoreset: the sub-envs reset in this call report their first observation
        reward[rows] = 0.0
        terminated[rows] = False
        truncated[rows] = False
        self._steps[rows] = 0
        self._sim_time[rows] = 0.0
        self._autoreset = terminated | truncated
        reset_mask = np.zeros(self.num_envs, dtype=bool)
        reset_mask[rows] = True
        theta0_full = np.zeros(self.num_envs)
        theta0_full[rows] = theta0
        ones = np.ones(self.num_envs, dtype=bool)
        infos = {"sim_time": self._sim_time.copy(), "_sim_time": ones,
                 "theta": theta.copy(), "_theta": ones, "x": x.copy(), "_x": ones,
                 "force": forces, "_force": stepped.copy(),
                 "theta0": theta0_full, "_theta0": reset_mask}
        return observations_from_states(states), reward, terminated, truncated, infos

    def step(self, actions: np.ndarray):
        self.step_async(actions)
        return self.step_wait()

    def close_extras(self, **kwargs: Any) -> None:
        if self._in_flight is not None:
            try:
                self._receive()
            except Exception:
                pass
            self._in_flight = None
        self.connection.close()


class MultiServerVectorEnv(VectorEnv):
    """Several vector envs (each over its own server: one per core, or per machine) as one.

    Sub-env numbering runs through the parts in order; ``reset(seed=s)`` gives global sub-env i
    the seed ``s + i``. A step sends every part's batch first, then waits for each, so the
    servers step concurrently. Autoreset as the parts' (next step)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, parts: Sequence[CartTableVectorEnv]) -> None:
        if not parts:
            raise ValueError("no parts")
        self.parts = list(parts)
        self.num_envs = sum(p.num_envs for p in self.parts)
        self.single_action_space = self.parts[0].single_action_space
        self.single_observation_space = self.parts[0].single_observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._bounds = np.cumsum([0] + [p.num_envs for p in self.parts])

    def _split(self, value: Any, k: int) -> Any:
        return None if value is None else value[self._bounds[k]:self._bounds[k + 1]]

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        seeds = _seeds(seed, self.num_envs)
        mask = None if options is None else options.get("reset_mask")
        obs, infos = [], []
        for k, part in enumerate(self.parts):
            opts = dict(options or {})
            if mask is not None:
                opts["reset_mask"] = self._split(np.asarray(mask, dtype=bool), k)
                if not opts["reset_mask"].any():
                    obs.append(None)
                    infos.append(None)
                    continue
            theta0 = opts.get("theta0")
            if theta0 is not None and np.ndim(theta0):
                opts["theta0"] = self._split(np.asarray(theta0), k)
            o, i = part.reset(seed=self._split(seeds, k), options=opts)
            obs.append(o)
            infos.append(i)
        # sub-envs not reset keep their last observations in the caller's hands: zeros here
        obs = [o if o is not None else np.zeros((p.num_envs, 5), np.float32)
               for o, p in zip(obs, self.parts)]
        return np.concatenate(obs), self._merge(infos)

    def _merge(self, infos: list[dict | None]) -> dict[str, Any]:
        keys = sorted({key for i in infos if i for key in i})
        out = {}
        for key in keys:
            chunks = []
            for i, p in zip(infos, self.parts):
                if i and key in i:
                    chunks.append(np.asarray(i[key]))
                else:
                    chunks.append(np.zeros(p.num_envs, dtype=bool if key.startswith("_") else float))
            out[key] = np.concatenate(chunks)
        return out

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        for k, part in enumerate(self.parts):
            part.step_async(self._split(actions, k))

    def step_wait(self):
        results = [part.step_wait() for part in self.parts]
        return (np.concatenate([r[0] for r in results]), np.concatenate([r[1] for r in results]),
                np.concatenate([r[2] for r in results]), np.concatenate([r[3] for r in results]),
                self._merge([r[4] for r in results]))

    def step(self, actions: np.ndarray):
        self.step_async(actions)
        return self.step_wait()

    def close_extras(self, **kwargs: Any) -> None:
        for part in self.parts:
            part.close()


def make_cart_table_vector_env(num_envs: int, task: int = 1, servers: int = 1,
                               sims: Sequence[Sim] | None = None, engine: str = "pybullet",
                               max_episode_steps: int | None = None
                               ) -> CartTableVectorEnv | MultiServerVectorEnv:
    """``num_envs`` cart-tables over ``servers`` embedded servers (split as evenly as possible),
    or over the running servers ``sims`` (each holding its share of instances)."""
    count = len(sims) if sims is not None else int(servers)
    if not 1 <= count <= num_envs:
        raise ValueError(f"cannot spread {num_envs} sub-envs over {count} servers")
    sizes = [num_envs // count + (1 if k < num_envs % count else 0) for k in range(count)]
    parts: list[CartTableVectorEnv] = []
    try:
        for k, size in enumerate(sizes):
            parts.append(CartTableVectorEnv(size, task, None if sims is None else sims[k], engine,
                                            max_episode_steps))
    except BaseException:
        for part in parts:
            part.close()
        raise
    return parts[0] if count == 1 else MultiServerVectorEnv(parts)
