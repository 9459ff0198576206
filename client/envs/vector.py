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
from .biped import DEFAULT_MAX_EPISODE_STEPS as BIPED_MAX_EPISODE_STEPS
from .biped import FALL_TILT_RAD as BIPED_FALL_TILT_RAD
from .biped import ZMP_UNITS, observe, reward_from_zmp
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


class _Wire:
    """Calls of a vector env's scene functions; ``step_async`` sends without waiting."""

    connection: Any
    sim: Any
    _script: int
    _sync_reply: Any = None

    def _reset_rows(self, seed: Any, options: dict[str, Any]) -> np.ndarray:
        """The sub-envs a reset covers (``options["reset_mask"]``, popped; default all), their
        random streams reseeded as Gymnasium seeds sub-envs; a step in flight is an error."""
        if self._in_flight is not None:
            raise RuntimeError("a step is in flight: step_wait() first")
        n = self.num_envs
        mask = options.pop("reset_mask", None)
        mask = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        if mask.shape != (n,) or not mask.any():
            raise ValueError(f"reset_mask must be {n} booleans with at least one True")
        for i, s in enumerate(_seeds(seed, n)):
            if mask[i] and s is not None:
                self._rngs[i] = seeding.np_random(s)[0]
        return np.flatnonzero(mask)

    def _call(self, name: str, *args: Any) -> Any:
        return self.sim.callScriptFunction(name, self._script, *args)

    def _open(self, scene: str, alias: str, what: str, hint: str, num_envs: int | None,
              sim: Sim, engine: str, timeout_s: float, check: Any = None) -> int:
        """Connect to ``scene`` (an embedded server with ``num_envs`` instances, or ``sim``),
        read its instance count and parameters, and return the number of sub-envs; the
        connection is closed again if anything here fails. ``check()`` runs once connected."""
        self.connection = connect(scene, sim, engine, timeout_s,
                                  instances=num_envs if sim is None and num_envs else 1)
        try:
            self.sim = self.connection.sim
            self.engine = self.connection.engine
            self.address = self.connection.address
            self._script = self.sim.scripttype_childscript
            try:
                self.instances = int(self._call(f"getInstances@{alias}"))
            except Exception as exc:
                if f"getInstances@{alias}" not in str(exc):
                    raise
                raise ValueError(f"the server at {self.address} has no {what}batch functions: "
                                 f"start it with {hint}") from None
            if check is not None:
                check()
            n = self.instances if num_envs is None else int(num_envs)
            if not 1 <= n <= self.instances:
                raise ValueError(f"the server at {self.address} holds {self.instances} "
                                 f"{what or 'cart-table '}instances; cannot make {n} sub-envs of them")
            self.num_envs = n
            self.params: dict = self._call(f"getParameters@{alias}")
            self.dt: float = self.sim.getSimulationTimeStep()
        except BaseException:
            self.connection.close()
            raise
        return n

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


class CartTableVectorEnv(_Wire, VectorEnv):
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
        n = self._open("cart_table", "Table", "", "sim-server --instances N (N ≥ 2)",
                       num_envs, sim, engine, timeout_s)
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
        n = self.num_envs
        options = dict(options or {})
        rows = self._reset_rows(seed, options)
        mask = np.zeros(n, dtype=bool)
        mask[rows] = True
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


# One sub-env's row in the biped's batch replies (sim_server/scenes/biped_instances.py,
# OBS_FIELDS): checked against the server's getBatchLayout@Robot at connection.
BIPED_OBS_FIELDS: tuple[tuple[str, int], ...] = (
    ("t", 1), ("hit", 1), ("fL", 3), ("tL", 3), ("fR", 3), ("tR", 3), ("pL", 3), ("pR", 3),
    ("waist", 2), ("pelvisQuat", 4), ("pelvisAngVel", 3),
)
_BIPED_WIDTH = sum(w for _, w in BIPED_OBS_FIELDS)
_BIPED_RESET_WIDTH = 6  # pLx, pLy, pRx, pRy after the first pass; hit time, hit speed (NaN: none)
# info keys of a biped sub-env whose values are numbers (zmp_world is a pair: two columns)
_BIPED_INFO_KEYS = ("sim_time", "vertical_force", "tilt", "lean", "lean_rate", "hit",
                    "foot_slide", "ball_mass", "release_angle_deg", "hit_time", "hit_speed",
                    "impact_momentum")


def _raw_from_row(row: list[float]) -> dict:
    """An ``envStep@Robot`` dict from one packed row: the same floats, so ``biped.observe``
    computes the same numbers as for the one-instance reply."""
    raw: dict[str, Any] = {}
    i = 0
    for name, width in BIPED_OBS_FIELDS:
        raw[name] = row[i] if width == 1 else row[i:i + width]
        i += width
    raw["hit"] = int(raw["hit"])
    return raw


class BipedVectorEnv(_Wire, VectorEnv):
    """``num_envs`` struck bipeds (``BipedEnv``) on the instances of one sim server
    (``sim-server --scene biped --instances N``), all stepped in one round trip.

    Sub-env i is ``BipedEnv`` exactly (observation, Eq. (24) reward, fall termination, 300-step
    truncation, ``info`` with tilt, lean, foot_slide, hit time and speed, impact momentum), on
    instance i: with the same actions and balls it gives what ``BipedEnv`` gives, bit for bit
    (tests/test_vector.py). Its ball: ``ball_mass`` / ``release_angle_deg`` (None: the scene's
    3.25 kg, 30°), or drawn per episode from ``ball_mass_range`` / ``release_angle_range`` with
    the sub-env's own generator (seed ``seed + i``), or given per sub-env with
    ``reset(options={"ball_mass": m, "release_angle_deg": a})`` (a number, or one per sub-env).
    A reset runs, server-side, the passes until that sub-env's ball hits, as ``BipedEnv.reset``
    does; the others do not move meanwhile.

    Autoreset as ``CartTableVectorEnv``: next step, in the same call. ``hold(mask)`` parks
    sub-envs: until they are reset, they are neither stepped nor autoreset (their last
    observation is returned with reward 0 and neither flag, and ``infos["_held"]`` says so):
    an evaluation whose sub-env has finished its last episode stops paying for its physics.
    ``infos`` are Gymnasium's dict of arrays with ``_key`` masks; ``sub_info(infos, i)`` gives
    sub-env i's as ``BipedEnv`` would (what a controller's ``act(obs, info)`` reads)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def _check_layout(self) -> None:
        layout = [tuple(f) for f in self._call("getBatchLayout@Robot")]
        if layout != [tuple(f) for f in BIPED_OBS_FIELDS]:
            raise ValueError(f"the server at {self.address} sends biped rows {layout}, this "
                             f"client reads {list(BIPED_OBS_FIELDS)}: versions differ")

    def __init__(self, num_envs: int | None = None, sim: Sim = None, engine: str = "pybullet",
                 max_episode_steps: int = BIPED_MAX_EPISODE_STEPS,
                 ball_mass: float | None = None, release_angle_deg: float | None = None,
                 ball_mass_range: tuple[float, float] | None = None,
                 release_angle_range: tuple[float, float] | None = None,
                 zmp_unit: str = "m", hit_timeout_s: float = 2.0, timeout_s: float = 30.0) -> None:
        """As ``BipedEnv``'s arguments; ``sim`` None starts a server with ``num_envs``
        instances, a running one must hold at least ``num_envs`` (default: all it holds)."""
        if zmp_unit not in ZMP_UNITS:
            raise ValueError(f"zmp_unit must be one of {', '.join(ZMP_UNITS)}, got {zmp_unit!r}")
        self.max_episode_steps = int(max_episode_steps)
        self.zmp_unit = zmp_unit
        self.ball_mass_range = ball_mass_range
        self.release_angle_range = release_angle_range
        # a reset of 16 instances runs ~16 × 70 passes server-side before it replies
        n = self._open("biped", "Robot", "biped ", "sim-server --scene biped --instances N",
                       num_envs, sim, engine, timeout_s, check=self._check_layout)
        self.d = float(self.params["sensor_height"])
        self.ball_mass = float(self.params["ball_mass"]) if ball_mass is None else float(ball_mass)
        self.release_angle_deg = (float(self.params["release_angle_deg"])
                                  if release_angle_deg is None else float(release_angle_deg))
        self.max_wait = max(1, int(round(float(hit_timeout_s) / self.dt)))  # as BipedEnv.reset
        w_max = float(self.params["waist_max_velocity"])
        self.single_action_space = gym.spaces.Box(-w_max, w_max, shape=(1,), dtype=np.float32)
        high = np.array([1.0, 1.0, math.pi, 50.0], dtype=np.float32)  # as BipedEnv
        self.single_observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._steps = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._held = np.zeros(n, dtype=bool)
        self._centre: list[tuple[float, float]] = [(0.0, 0.0)] * n
        self._zmp: list[tuple[float, float]] = [(0.0, 0.0)] * n
        self._feet0: list[tuple] = [()] * n
        self._hit: list[dict] = [{} for _ in range(n)]
        self._obs = np.zeros((n, 4), dtype=np.float32)
        self._in_flight: tuple | None = None

    # --- balls --------------------------------------------------------------------------------
    def _rng(self, i: int) -> np.random.Generator:
        if self._rngs[i] is None:
            self._rngs[i] = seeding.np_random(None)[0]
        return self._rngs[i]

    def _ball(self, i: int) -> tuple[float, float]:
        """Sub-env i's next ball, drawn as ``BipedEnv.reset`` draws it (mass, then angle)."""
        mass, angle = self.ball_mass, self.release_angle_deg
        if self.ball_mass_range is not None:
            mass = float(self._rng(i).uniform(*self.ball_mass_range))
        if self.release_angle_range is not None:
            angle = float(self._rng(i).uniform(*self.release_angle_range))
        return mass, angle

    # --- replies -> Gymnasium ---------------------------------------------------------------------
    def _rows(self, packed: bytes) -> list[list[float]]:
        return np.frombuffer(packed, dtype="<f8").reshape(self.instances, _BIPED_WIDTH)[
            :self.num_envs].tolist()

    def _start_episode(self, i: int, raw: dict, reset_row: list[float], ball: tuple[float, float]
                       ) -> tuple[np.ndarray, dict]:
        """Sub-env i's state after its reset, as ``BipedEnv.reset`` leaves it."""
        self._centre[i] = (0.5 * (reset_row[0] + reset_row[2]), 0.5 * (reset_row[1] + reset_row[3]))
        self._zmp[i] = (0.0, 0.0)
        self._feet0[i] = (tuple(raw["pL"][:2]), tuple(raw["pR"][:2]))
        obs, info, self._zmp[i] = observe(raw, self.d, self._centre[i], self._zmp[i],
                                          self._feet0[i], self.single_observation_space)
        hit_time = reset_row[4] if raw["hit"] else None
        hit_speed = reset_row[5] if raw["hit"] else None
        self._hit[i] = {"ball_mass": ball[0], "release_angle_deg": ball[1], "hit_time": hit_time,
                        "hit_speed": hit_speed,
                        "impact_momentum": None if hit_speed is None else ball[0] * hit_speed}
        self._steps[i] = 0
        self._autoreset[i] = False
        self._held[i] = False
        info.update(self._hit[i])
        return obs, info

    def _batch_infos(self, per: list[dict | None]) -> dict[str, Any]:
        """Gymnasium's dict of arrays from per-sub-env info dicts (None: no info this time)."""
        n = self.num_envs
        present = np.array([d is not None for d in per])
        out: dict[str, Any] = {}
        keys = list(_BIPED_INFO_KEYS) + ["action", "fallen"]
        for key in keys:
            have = np.array([d is not None and key in d for d in per])
            if not have.any():
                continue
            vals = np.full(n, np.nan)
            for i, d in enumerate(per):
                if have[i]:
                    v = d[key]
                    vals[i] = np.nan if v is None else float(v)
            out[key] = vals.astype(bool) if key == "fallen" else vals
            out[f"_{key}"] = have
        zw = np.full((n, 2), np.nan)
        for i, d in enumerate(per):
            if d is not None:
                zw[i] = d["zmp_world"]
        out["zmp_world"], out["_zmp_world"] = zw, present
        out["_held"] = self._held.copy()
        return out

    @staticmethod
    def sub_info(infos: dict[str, Any], i: int) -> dict:
        """Sub-env i's info as ``BipedEnv`` returns it (None for a hit that did not happen)."""
        out: dict[str, Any] = {}
        for key, value in infos.items():
            if key.startswith("_"):
                continue
            mask = infos.get(f"_{key}")
            if mask is not None and not mask[i]:
                continue
            v = value[i]
            if key == "zmp_world":
                out[key] = (float(v[0]), float(v[1]))
            elif key in ("hit_time", "hit_speed", "impact_momentum") and math.isnan(v):
                out[key] = None
            elif key == "hit":
                out[key] = int(v)
            elif key == "fallen":
                out[key] = bool(v)
            else:
                out[key] = float(v)
        return out

    # --- Gymnasium API ----------------------------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """All sub-envs, or those in ``options["reset_mask"]`` (the others keep their state and
        do not move). ``options["ball_mass"]`` / ``["release_angle_deg"]``: one value, or one per
        sub-env, instead of the drawn ball."""
        n = self.num_envs
        options = dict(options or {})
        rows = self._reset_rows(seed, options)
        mask = np.zeros(n, dtype=bool)
        mask[rows] = True
        balls = [self._ball(int(i)) for i in rows]
        for key, col in (("ball_mass", 0), ("release_angle_deg", 1)):
            if options.get(key) is not None:
                forced = np.broadcast_to(np.asarray(options[key], dtype=np.float64), (n,))
                balls = [(float(forced[i]), b[1]) if col == 0 else (b[0], float(forced[i]))
                         for i, b in zip(rows, balls)]
        sim = self.sim
        if sim.getSimulationState() == sim.simulation_stopped:
            sim.setStepping(True)
            sim.startSimulation()
        else:
            sim.setStepping(True)  # a reset runs no pass of the others: stepping is ours anyway
        packed, resets = self._call("envResetBatch@Robot", rows.tolist(),
                                    np.asarray(balls, dtype="<f8").tobytes(), self.max_wait)
        obs_rows = self._rows(packed)
        reset_rows = np.frombuffer(resets, dtype="<f8").reshape(-1, _BIPED_RESET_WIDTH).tolist()
        per: list[dict | None] = [None] * n
        for j, i in enumerate(rows.tolist()):
            self._obs[i], per[i] = self._start_episode(i, _raw_from_row(obs_rows[i]),
                                                       reset_rows[j], balls[j])
        return self._obs.copy(), self._batch_infos(per)

    def hold(self, mask: np.ndarray | None) -> None:
        """Park the sub-envs in ``mask`` (None: release all) until they are reset."""
        self._held = (np.zeros(self.num_envs, dtype=bool) if mask is None
                      else np.asarray(mask, dtype=bool).copy())

    def step_async(self, actions: np.ndarray) -> None:
        """Send the step (with the pending autoresets and holds); returns at once."""
        if self._in_flight is not None:
            raise RuntimeError("a step is already in flight: step_wait() first")
        low, high = self.single_action_space.low[0], self.single_action_space.high[0]
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)[:, 0]
        w = np.clip(a, low, high)  # BipedEnv.step's clip, element for element
        rows = np.flatnonzero(self._autoreset & ~self._held)
        balls = [self._ball(int(i)) for i in rows]
        sent = np.zeros(self.instances)
        sent[:self.num_envs] = w
        held = np.ones(self.instances, dtype=bool)  # instances beyond num_envs stand still
        held[:self.num_envs] = self._held
        args: list[Any] = [sent.astype("<f8").tobytes(), rows.tolist(),
                           np.asarray(balls, dtype="<f8").reshape(-1).tobytes(),
                           np.flatnonzero(held).tolist(), self.max_wait]
        self._send("envStepBatch@Robot", *args)
        self._in_flight = (w, rows, balls)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """The step's result: observations, rewards (Eq. 24), terminated, truncated, infos."""
        if self._in_flight is None:
            raise RuntimeError("no step in flight: step_async() first")
        w, rows, balls = self._in_flight
        try:
            packed, resets = self._receive()
        finally:
            self._in_flight = None
        n = self.num_envs
        obs_rows = self._rows(packed)
        reset_rows = np.frombuffer(resets, dtype="<f8").reshape(-1, _BIPED_RESET_WIDTH).tolist()
        reward = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        per: list[dict | None] = [None] * n
        scale = ZMP_UNITS[self.zmp_unit]
        reset_at = {int(i): j for j, i in enumerate(rows)}
        for i in range(n):
            if i in reset_at:  # next-step autoreset: the first observation, reward 0
                j = reset_at[i]
                self._obs[i], per[i] = self._start_episode(i, _raw_from_row(obs_rows[i]),
                                                           reset_rows[j], balls[j])
                continue
            if self._held[i]:
                continue
            raw = _raw_from_row(obs_rows[i])
            self._steps[i] += 1
            self._obs[i], info, self._zmp[i] = observe(raw, self.d, self._centre[i], self._zmp[i],
                                                       self._feet0[i], self.single_observation_space)
            reward[i] = reward_from_zmp(self._zmp[i][0], self._zmp[i][1], scale)
            terminated[i] = info["tilt"] > BIPED_FALL_TILT_RAD
            truncated[i] = not terminated[i] and self._steps[i] >= self.max_episode_steps
            info.update(self._hit[i], action=float(w[i]), fallen=bool(terminated[i]))
            per[i] = info
        self._autoreset = terminated | truncated
        return self._obs.copy(), reward, terminated, truncated, self._batch_infos(per)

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

    def __init__(self, parts: Sequence[VectorEnv]) -> None:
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
        shape = self.single_observation_space.shape
        obs = [o if o is not None else np.zeros((p.num_envs, *shape), np.float32)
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
