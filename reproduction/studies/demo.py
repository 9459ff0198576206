"""``make demo``: the cart-table of Fig. 2 on task 1 (θ0 = 1°), with no force and with the
classical controller (discrete LQR on the linearized model, Eq. (6)), through an embedded sim server.

Prints how long each kept |θ| < 15°, the simulated and wall time, and the real-time factor, and
keeps what it printed with where and when (``<out>/demo.json``, ``core.provenance``), which
``make publish`` adds to the ledger and the README prints (``make docs``).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from client.controllers import CartTableLQR
from client.rollout import run_episode
from client.tasks import TASKS
from reproduction.core import provenance
from reproduction.core.runs import RESULTS

RECORD = "demo.json"      # what it printed, with where and when: published, the README prints it


def no_force(obs, info):
    return [0.0]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m reproduction demo", description=__doc__)
    p.add_argument("--engine", default="pybullet", choices=["pybullet", "reference"])
    p.add_argument("--sim", default=None, help="use a running server (tcp://HOST:PORT) instead of an embedded one")
    p.add_argument("--max-seconds", type=float, default=20.0, help="episode cap in simulated seconds")
    p.add_argument("--out", type=Path, default=RESULTS, metavar="DIR",
                   help="where demo.json (what it printed, with its machine) goes (default results/)")
    args = p.parse_args(argv)
    measurement = provenance.Measurement("python -m reproduction demo " + " ".join(
        sys.argv[1:] if argv is None else argv))
    printed: list[str] = []

    def say(line: str) -> None:
        print(line)
        printed.append(line)

    env = TASKS["cart-table-1"].make_env(sim=args.sim, engine=args.engine,
                                         max_episode_steps=int(round(args.max_seconds / 0.01)))
    try:
        say(f"sim server: {env.address} (engine {env.engine}, dt {env.dt:g} s); task 1, θ0 = 1°")
        say("scene: " + ", ".join(f"{k}={v:g}" for k, v in env.params.items()))
        rows = [("no force", run_episode(env, no_force, seed=0)),
                ("LQR (Eq. 6)", run_episode(env, CartTableLQR(env.params, dt=env.dt), seed=0))]
        say(f"{'policy':<14}{'kept |θ|<15° (s)':>18}{'score':>10}{'steps':>8}{'wall (s)':>10}{'real-time ×':>13}")
        for name, ep in rows:
            kept = f"{ep.sim_time:.2f}" + ("" if ep.terminated else "+")
            rtf = ep.sim_time / ep.wall_s if ep.wall_s > 0 else float("inf")
            say(f"{name:<14}{kept:>18}{ep.score:>10.1f}{ep.steps:>8d}{ep.wall_s:>10.3f}{rtf:>13.0f}")
        say("(+ = still balanced when the episode cap was reached)")
    finally:
        env.close()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / RECORD).write_text(json.dumps({**measurement.record(), "output": "\n".join(printed)},
                                              indent=1, sort_keys=True) + "\n")
    return 0


def docs_lines(ledger: Path) -> list[str]:
    """What the newest published ``make demo`` printed (the table only), with where and when
    (a generated block of the README, ``make docs``)."""
    published = [json.loads(p.read_text()) for p in [ledger / RECORD, *ledger.glob(f"also/*/{RECORD}")]
                 if p.exists()]
    if not published:
        return ["(no run of `make demo` in the ledger yet: `make demo`, then `make publish`)"]
    record = max(published, key=lambda r: r["started_unix"])
    table = [line for line in record["output"].splitlines()
             if not line.startswith(("sim server:", "scene:"))]
    return [provenance.sentence(record, ":"), "", "```", *table, "```"]


if __name__ == "__main__":
    raise SystemExit(main())
