"""``make demo``: the cart-table of Fig. 2 on task 1 (θ0 = 1°), with no force and with the
classical controller (discrete LQR on the linearized model, Eq. (6)), through an embedded sim server.

Prints how long each kept |θ| < 15°, the simulated and wall time, and the real-time factor.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from client.controllers import CartTableLQR
from client.envs.cart_table import CartTableEnv


def run_episode(env: CartTableEnv, policy, seed: int = 0) -> dict:
    obs, _ = env.reset(seed=seed)
    score, steps, t0 = 0.0, 0, time.perf_counter()
    terminated = truncated = False
    info: dict = {}
    while not (terminated or truncated):
        obs, r, terminated, truncated, info = env.step(np.array([policy(obs)], dtype=np.float32))
        score += r
        steps += 1
    wall = time.perf_counter() - t0
    sim_time = info.get("sim_time", steps * env.dt)
    return {"steps": steps, "score": score, "sim_time": sim_time, "wall": wall,
            "fell": terminated, "rtf": sim_time / wall if wall > 0 else float("inf")}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--engine", default="pybullet", choices=["pybullet", "reference"])
    p.add_argument("--sim", default=None, help="use a running server (tcp://HOST:PORT) instead of an embedded one")
    p.add_argument("--max-seconds", type=float, default=20.0, help="episode cap in simulated seconds")
    args = p.parse_args(argv)
    env = CartTableEnv(task=1, address=args.sim, engine=args.engine,
                       max_episode_steps=int(round(args.max_seconds / 0.01)))
    try:
        print(f"sim server: {env.address} (engine {args.engine}, dt {env.dt:g} s); task 1, θ0 = 1°")
        print("scene: " + ", ".join(f"{k}={v:g}" for k, v in env.params.items()))
        lqr = CartTableLQR(env.params, dt=env.dt)
        rows = [("no force", run_episode(env, lambda obs: 0.0)),
                ("LQR (Eq. 6)", run_episode(env, lqr.from_observation))]
        print(f"{'policy':<14}{'kept |θ|<15° (s)':>18}{'score':>10}{'steps':>8}{'wall (s)':>10}{'real-time ×':>13}")
        for name, r in rows:
            kept = f"{r['sim_time']:.2f}" + ("" if r["fell"] else "+")
            print(f"{name:<14}{kept:>18}{r['score']:>10.1f}{r['steps']:>8d}{r['wall']:>10.3f}{r['rtf']:>13.0f}")
        print("(+ = still balanced when the episode cap was reached)")
    finally:
        env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
