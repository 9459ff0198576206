"""Fall probability of the struck biped (the abstract's claim; the paper's stated future work:
"change the weight and height of the iron ball", Section 5), per waist strategy.

Sweep (the same impacts for every strategy, so the comparison is paired): ball mass 3.0–8.0 kg in
0.25 kg steps (21 masses) × release angle 0°, 7.5°, 15°, 22.5°, 30° above horizontal (5 angles;
release heights L(1 + sin α) = 1.00–1.50 m above the strike point with the 1 m rod) = 105
impacts, impact momentum m·v ≈ 13–43 N·s (v measured by the scene just before contact).
Why this range: with the waist locked the robot stands up to ≈ 17 N·s, so it falls in most of
the sweep; the classical model-ZMP controller saves it up to ≈ 30 N·s; above ≈ 35 N·s nothing we
tried saves it. ``--smoke``: 4 impacts (3 and 8 kg at 0° and 30°), for CI.

Each impact is one ``BipedEnv`` episode over the real server: the ball strikes, the strategy acts
for 3 s (300 steps); a fall is the env's termination (pelvis lean beyond 15°).

Strategies: ``locked`` (waist held still), ``model_zmp`` (``client.biped_controller``), and the
trained DDPG / model-based MPC agents when checkpoint directories are given (``--ddpg DIR``,
``--mbmpc DIR``; a run directory of ``client.train``, its ``checkpoint`` or the ``agent``
directory inside it). A strategy whose checkpoint is missing is skipped with a message.

Output: ``<out>/fall-probability.md`` (falls / impacts with 95 % Wilson intervals, overall and per
momentum band), ``<out>/fall-probability.csv`` (every impact), ``<out>/fall-probability.png``
(fall probability against impact momentum).
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

from client.biped_controller import LockedWaist, ModelZmpController
from client.envs.biped import BipedEnv

MASSES_KG = tuple(3.0 + 0.25 * i for i in range(21))
ANGLES_DEG = (0.0, 7.5, 15.0, 22.5, 30.0)
SMOKE_IMPACTS = ((3.0, 0.0), (3.0, 30.0), (8.0, 0.0), (8.0, 30.0))
MOMENTUM_BANDS = (10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 50.0)  # N·s
Policy = Callable[[np.ndarray, dict], np.ndarray]


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion k/n (sound at k = 0 or n)."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def sweep(smoke: bool = False) -> list[tuple[float, float]]:
    """(ball mass kg, release angle °) of every impact."""
    if smoke:
        return list(SMOKE_IMPACTS)
    return [(m, a) for m in MASSES_KG for a in ANGLES_DEG]


def _agent_dir(path: Path) -> Path | None:
    for cand in (path, path / "agent", path / "checkpoint" / "agent"):
        if (cand / "agent.pkl").exists():
            return cand
    return None


def load_agent_policy(algo: str, directory: str, env: BipedEnv) -> Policy | None:
    """A trained agent as a policy (deterministic: no exploration noise), or None with a message."""
    found = _agent_dir(Path(directory))
    if found is None:
        print(f"fall-probability: skipping {algo}: no agent.pkl under {directory}", file=sys.stderr)
        return None
    try:
        from client import hparams
        from client.algorithms import make_agent

        hp = hparams.load("biped", algo)
        agent = make_agent(algo, 4, 1, env.action_space.low, env.action_space.high, hp.params, 0)
        agent.restore(found)
    except Exception as exc:  # a checkpoint of another shape, missing TF, ...: say so, go on
        print(f"fall-probability: skipping {algo}: cannot restore {found}: {exc}", file=sys.stderr)
        return None
    return lambda obs, info: agent.act(obs, explore=False)


def run_impact(env: BipedEnv, policy: Policy, mass: float, angle: float) -> dict:
    obs, info = env.reset(options={"ball_mass": mass, "release_angle_deg": angle})
    hit_info = dict(info)
    fallen, steps, max_tilt = False, 0, info["tilt"]
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        steps += 1
        max_tilt = max(max_tilt, info["tilt"])
        if terminated or truncated:
            fallen = bool(terminated)
            break
    return {"ball_mass": mass, "release_angle_deg": angle,
            "hit_speed": hit_info["hit_speed"], "impact_momentum": hit_info["impact_momentum"],
            "fallen": int(fallen), "steps": steps, "max_tilt_deg": math.degrees(max_tilt)}


def evaluate(policies: dict[str, Policy], impacts: list[tuple[float, float]], env: BipedEnv,
             progress: bool = True) -> list[dict]:
    rows = []
    for name, policy in policies.items():
        t0 = time.perf_counter()
        for mass, angle in impacts:
            rows.append({"strategy": name, **run_impact(env, policy, mass, angle)})
        if progress:
            falls = sum(r["fallen"] for r in rows if r["strategy"] == name)
            print(f"fall-probability: {name}: {falls}/{len(impacts)} falls "
                  f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return rows


def _band_label(lo: float, hi: float) -> str:
    return f"{lo:g}–{hi:g}"


def write_report(rows: list[dict], out: Path, smoke: bool, skipped: list[str]) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "fall-probability.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    names = list(dict.fromkeys(r["strategy"] for r in rows))
    lines = ["# Fall probability of the struck biped", "",
             "Generated by `python -m reproduction.fall_probability`" + (" --smoke" if smoke else "")
             + " (see its docstring for the sweep and the fall criterion: pelvis lean > 15° "
             "within 3 s of the hit).", "",
             ("Sweep: smoke, 3 and 8 kg at 0° and 30° release." if smoke else
              f"Sweep: ball mass {MASSES_KG[0]:g}–{MASSES_KG[-1]:g} kg in 0.25 kg steps × release "
              "angle " + ", ".join(f"{a:g}°" for a in ANGLES_DEG) + " above horizontal (1 m rod: "
              "release 1.00–1.50 m above the strike point); impact momentum = mass × ball speed "
              "measured just before contact."), "",
             "| strategy | impacts | falls | fall probability | 95 % Wilson interval |",
             "|---|---|---|---|---|"]
    for n in names:
        rs = [r for r in rows if r["strategy"] == n]
        k = sum(r["fallen"] for r in rs)
        lo, hi = wilson_interval(k, len(rs))
        lines.append(f"| {n} | {len(rs)} | {k} | {k / len(rs):.2f} | [{lo:.2f}, {hi:.2f}] |")
    lines += ["", "Per impact momentum band (N·s): falls / impacts, fall probability [95 % Wilson].", "",
              "| momentum (N·s) | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for lo_b, hi_b in zip(MOMENTUM_BANDS[:-1], MOMENTUM_BANDS[1:]):
        cells = []
        for n in names:
            rs = [r for r in rows if r["strategy"] == n and lo_b <= r["impact_momentum"] < hi_b]
            if not rs:
                cells.append("–")
                continue
            k = sum(r["fallen"] for r in rs)
            a, b = wilson_interval(k, len(rs))
            cells.append(f"{k}/{len(rs)}, {k / len(rs):.2f} [{a:.2f}, {b:.2f}]")
        if any(c != "–" for c in cells):
            lines.append(f"| {_band_label(lo_b, hi_b)} | " + " | ".join(cells) + " |")
    if skipped:
        lines += ["", "Skipped (no usable checkpoint): " + ", ".join(skipped) + "."]
    lines += ["", "Plot: `fall-probability.png`; every impact: `fall-probability.csv`.", ""]
    report = out / "fall-probability.md"
    report.write_text("\n".join(lines))
    _plot(rows, names, out / "fall-probability.png")
    return report


def _plot(rows: list[dict], names: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for i, n in enumerate(names):
        xs, ps, los, his = [], [], [], []
        for lo_b, hi_b in zip(MOMENTUM_BANDS[:-1], MOMENTUM_BANDS[1:]):
            rs = [r for r in rows if r["strategy"] == n and lo_b <= r["impact_momentum"] < hi_b]
            if rs:
                k = sum(r["fallen"] for r in rs)
                a, b = wilson_interval(k, len(rs))
                # At the band's mean momentum, strategies nudged apart so the bars do not overlap.
                mean = sum(r["impact_momentum"] for r in rs) / len(rs)
                xs.append(mean + 0.4 * (i - (len(names) - 1) / 2))
                ps.append(k / len(rs))
                los.append(max(0.0, k / len(rs) - a))  # rounding can make these -1e-17
                his.append(max(0.0, b - k / len(rs)))
        ax.errorbar(xs, ps, yerr=[los, his], marker="o", capsize=3, label=n)
    ax.set_xlabel("impact momentum m·v (N·s)")
    ax.set_ylabel("fall probability (95 % Wilson)")
    ax.set_ylim(-0.05, 1.05)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--smoke", action="store_true", help="4 impacts (CI)")
    ap.add_argument("--ddpg", metavar="DIR", help="trained DDPG run / checkpoint directory")
    ap.add_argument("--mbmpc", metavar="DIR", help="trained model-based MPC run / checkpoint directory")
    ap.add_argument("--sim", metavar="tcp://HOST:PORT", help="a running sim server (default: start one)")
    ap.add_argument("--out", default="results", help="output directory (default: results)")
    args = ap.parse_args(argv)
    env = BipedEnv(address=args.sim)
    try:
        policies: dict[str, Policy] = {"locked": LockedWaist(),
                                       "model_zmp": ModelZmpController(max_velocity=float(env.action_space.high[0]))}
        skipped = []
        for algo, directory in (("ddpg", args.ddpg), ("mbmpc", args.mbmpc)):
            if directory is None:
                print(f"fall-probability: skipping {algo}: no checkpoint given (--{algo} DIR)", file=sys.stderr)
                skipped.append(algo)
                continue
            pol = load_agent_policy(algo, directory, env)
            if pol is None:
                skipped.append(algo)
            else:
                policies[algo] = pol
        rows = evaluate(policies, sweep(args.smoke), env)
    finally:
        env.close()
    report = write_report(rows, Path(args.out), args.smoke, skipped)
    print(f"fall-probability: wrote {report}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
