"""The classical controller's score on each cart-table task: the dashed line on Figs 9 and 10.

It shows the ceiling a learner is racing against (research notes §1: how balanceable the
table is depends on the model, so a reader needs the line to judge the curves). The LQR
runs the same episode length as the learners; task 2's random start angle makes the score a
random variable, so it is the mean over a few seeds. Results are cached per root in
`reference-scores.csv`, since the controller never changes between figure rebuilds.

The controller and env belong to other modules and are imported lazily: if they are not
importable the figures are drawn without the line and the reason is returned.
"""
from __future__ import annotations

from pathlib import Path

import pandas as pd

TASK_SEEDS = {"cart-table-1": (0,), "cart-table-2": (0, 1, 2, 3, 4)}  # task 1 is deterministic
CACHE = "reference-scores.csv"


def _scene_params(env) -> dict:
    """The controller needs the scene's physical parameters; ask the env for them."""
    base = getattr(env, "unwrapped", env)
    for name in ("scene_params", "params"):
        value = getattr(base, name, None)
        if callable(value):
            value = value()
        if isinstance(value, dict):
            return value
    getter = getattr(base, "get_params", None)
    if callable(getter):
        return getter()
    raise AttributeError("the cart-table env exposes no scene parameters for the LQR")


def episode_score(task: str, seed: int, max_steps: int, address: str | None = None) -> float:
    """Sum of rewards of one LQR episode, exactly as a learner's episode is scored."""
    from client.controllers import CartTableLQR
    from client.envs.cart_table import CartTableEnv

    env = CartTableEnv(task=int(task[-1]), address=address, max_episode_steps=max_steps)
    try:
        obs, _ = env.reset(seed=seed)
        ctrl = CartTableLQR(_scene_params(env), dt=0.01)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step([ctrl.from_observation(obs)])
            total += float(reward)
            done = terminated or truncated
        return total
    finally:
        env.close()


def reference_scores(root: Path, max_steps: dict[str, int], address: str | None = None
                     ) -> tuple[dict[str, float] | None, str]:
    """({task: mean LQR score}, note). The note says what was done or why there is no line."""
    path = Path(root) / CACHE
    cached = pd.read_csv(path) if path.exists() else pd.DataFrame(
        columns=["task", "max_episode_steps", "seed", "score"])
    rows, server = [], None
    try:
        for task, steps in max_steps.items():
            for seed in TASK_SEEDS[task]:
                hit = cached[(cached.task == task) & (cached.max_episode_steps == steps)
                             & (cached.seed == seed)]
                if len(hit):
                    score = float(hit["score"].iloc[0])
                else:
                    if address is None:  # one local server for every episode, not one each
                        from client.server_process import SimServerProcess
                        server = SimServerProcess(scene="cart_table", dt=0.01)
                        address = server.address
                    score = episode_score(task, seed, steps, address)
                rows.append({"task": task, "max_episode_steps": steps, "seed": seed, "score": score})
    except Exception as exc:  # noqa: BLE001 - any failure means "no line", never a failed figure
        return None, f"no classical reference line: {type(exc).__name__}: {exc}"
    finally:
        if server is not None:
            server.close()
    table = pd.DataFrame(rows)
    merged = pd.concat([cached, table]).drop_duplicates(["task", "max_episode_steps", "seed"])
    Path(root).mkdir(parents=True, exist_ok=True)
    merged.to_csv(path, index=False)
    means = table.groupby("task")["score"].mean().to_dict()
    note = "; ".join(f"{t}: LQR {means[t]:.1f} (mean of {len(TASK_SEEDS[t])} episode(s), "
                     f"{max_steps[t]} steps max)" for t in means)
    return means, note


BIPED_STRATEGIES = ("waist locked", "model-ZMP controller")


def biped_reference_scores(max_steps: int, address: str | None = None
                           ) -> tuple[dict[str, float] | None, str]:
    """({strategy: score}, note): the two non-learning strategies of ``client.biped_controller``
    on the ball the agents train on (the scene's default), scored as a learner's episode is.

    The dashed lines of Fig. 13: what doing nothing and what the classical controller score, so
    a reader can tell a learner that stays up from one that falls sooner than a locked waist.
    The episode is deterministic, so one each; not cached (two episodes take about a second, and
    a cache would outlive a recalibration of the scene). With no ``address`` the env starts
    (and stops) its own server."""
    try:
        from client.biped_controller import LockedWaist, ModelZmpController
        from client.envs.biped import BipedEnv

        env = BipedEnv(address=address, max_episode_steps=max_steps)
        try:
            w_max = float(env.action_space.high[0])
            scores, ball = {}, None
            for name, policy in zip(BIPED_STRATEGIES, (LockedWaist(), ModelZmpController(max_velocity=w_max))):
                obs, info = env.reset()
                ball = (info["ball_mass"], info["release_angle_deg"], info["impact_momentum"])
                total, done = 0.0, False
                while not done:
                    obs, reward, terminated, truncated, info = env.step(policy(obs, info))
                    total += float(reward)
                    done = terminated or truncated
                scores[name] = total
        finally:
            env.close()
    except Exception as exc:  # noqa: BLE001 - any failure means "no line", never a failed figure
        return None, f"no classical reference lines: {type(exc).__name__}: {exc}"
    note = (f"reference lines (the training ball, {ball[0]:g} kg from {ball[1]:g}°, "
            f"{ball[2]:.1f} N·s; one deterministic episode each, {max_steps} steps max): "
            + ", ".join(f"{k} {v:.0f}" for k, v in scores.items()))
    return scores, note
