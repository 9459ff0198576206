"""What the vrep physics profile does to the scenes (issue 27 item 2), measured beside the project
profile; the numbers in docs/engines.md, Physics profiles, come from here.

    python -m bench.profile_gap [--sweep] [--out results]

Everything runs in-process (``sim_server.local.LocalClient``: the server's own API, simulation
and engines without the wire; the same numbers as over ZeroMQ), pybullet with
``--physics-profile project`` and ``vrep``:

1. cart-table against the exact reference engine: 1 s from 1°, no force and ±5 N steps
   (tests/test_cart_table_engines.py's trajectory): max |Δθ|, max |Δx|;
2. the biped's calibration: the training ball (3.25 kg from 30°) and the calibration's 3.5 kg
   from 30°, waist locked and the model-ZMP controller: falls or not, when (s after the hit),
   largest foot slide, and the contact's steadiness: the standard deviation of the pass-to-pass
   change of the feet's total vertical force from 0.2 to 0.7 s after the hit (N; the impact's
   own transient is over by then), and the number of times a foot's vertical force crosses 1 N
   (contact made or lost) over the whole episode: a fall lifts a foot once or twice, "chatter"
   would be many;
3. ``--sweep``: the 112 impacts of the fall-probability sweep for both strategies and both
   profiles (falls, same outcome, fall-time gap, largest slide).

The data go to ``<out>`` (default ``results/``) as ``profile-gap-cart-table.csv``,
``profile-gap.csv`` (every biped episode) and ``profile-gap.json`` (when, where, the command);
``make publish`` adds them to the ledger and ``make docs`` prints docs/engines.md's tables from
there (``reproduction.studies.profile_gap``), so a measurement is never typed.
"""
from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

import numpy as np

from client.controllers import LockedWaist, ModelZmpController
from client.envs.biped import BipedEnv
from client.rollout import run_episode
from reproduction.core import provenance
from reproduction.studies import profile_gap as report
from reproduction.studies.fall_probability import ANGLES_DEG, MASSES_KG
from sim_server.local import LocalClient

PROFILES = report.PROFILES
CONTACT_N = 1.0  # a foot whose vertical force is below this has lost the floor
STEPS = [5.0] * 20 + [-5.0] * 20 + [5.0] * 20 + [-5.0] * 20 + [0.0] * 20  # N, 1 s


# ----------------------------------------------------------------------------- cart-table

def cart_table_run(engine: str, profile: str | None, forces: list[float]) -> np.ndarray:
    client = LocalClient("cart_table", engine, profile=profile)
    try:
        sim = client.require("sim")
        sim.stopSimulation()
        sim.setJointPosition(sim.getObject("/pivot"), math.radians(1.0))
        sim.setStepping(True)
        sim.startSimulation()
        rows = [sim.callScriptFunction("envStep@Table", sim.scripttype_childscript, f)
                for f in forces]
        sim.stopSimulation()
        return np.array(rows)
    finally:
        client.close()


def cart_table_gap() -> list[dict]:
    """Per profile and forcing (``none``: 1 s unforced; ``steps``: the ±5 N steps), the largest
    gap of pybullet's trajectory from the reference engine's."""
    rows = []
    for profile in PROFILES:
        for forcing, forces in (("none", [0.0] * 100), ("steps", STEPS)):
            ref = cart_table_run("reference", None, forces)
            other = cart_table_run("pybullet", profile, forces)
            rows.append({"profile": profile, "forcing": forcing,
                         "max_abs_dtheta_rad": float(np.abs(other[:, 0] - ref[:, 0]).max()),
                         "max_abs_dx_m": float(np.abs(other[:, 2] - ref[:, 2]).max())})
    return rows


# ----------------------------------------------------------------------------- biped

class _RecordingEnv(BipedEnv):
    """BipedEnv keeping every raw observation of the scene (for the contact's steadiness)."""

    def _observe(self, raw):
        self.raws.append(raw)
        return super()._observe(raw)

    def reset(self, *args, **kwargs):
        self.raws = []
        return super().reset(*args, **kwargs)


def _policy(strategy: str, env: BipedEnv):
    w = float(env.params["waist_max_velocity"])
    return LockedWaist() if strategy == "locked" else ModelZmpController(max_velocity=w)


def episode(env: _RecordingEnv, strategy: str, mass: float, angle: float) -> dict:
    slides = [0.0]
    ep = run_episode(env, _policy(strategy, env),
                     options={"ball_mass": mass, "release_angle_deg": angle},
                     on_step=lambda *s: slides.append(s[-1]["foot_slide"]))
    after = [r for r in env.raws if r["hit"]]
    fz = np.array([r["fL"][2] + r["fR"][2] for r in after[20:70]])  # 0.2-0.7 s after the hit
    flips = sum(int((a["fL"][2] >= CONTACT_N) != (b["fL"][2] >= CONTACT_N))
                + int((a["fR"][2] >= CONTACT_N) != (b["fR"][2] >= CONTACT_N))
                for a, b in zip(after, after[1:]))
    return {"strategy": strategy, "ball_mass": mass, "release_angle_deg": angle,
            "impact_momentum": ep.reset_info["impact_momentum"], "fallen": int(ep.terminated),
            "fall_time_s": ep.steps * env.dt if ep.terminated else None,
            "max_foot_slide_m": max(slides),
            "dfz_std_N": float(np.std(np.diff(fz))) if fz.size > 1 else math.nan,
            "contact_flips": flips}


def calibration_rows() -> list[dict]:
    """The training ball (3.25 kg) and the calibration's 3.5 kg, both from 30°, per profile and
    strategy."""
    rows = []
    for profile in PROFILES:
        env = _RecordingEnv(sim=LocalClient("biped", "pybullet", profile=profile))
        try:
            for mass in (3.25, 3.5):
                for strategy in ("locked", "model_zmp"):
                    rows.append({"set": "calibration", "profile": profile,
                                 **episode(env, strategy, mass, 30.0)})
        finally:
            env.close()
    return rows


def sweep_rows() -> list[dict]:
    rows = []
    for profile in PROFILES:
        env = _RecordingEnv(sim=LocalClient("biped", "pybullet", profile=profile))
        try:
            for strategy in ("locked", "model_zmp"):
                for m in MASSES_KG:
                    for a in ANGLES_DEG:
                        rows.append({"set": "sweep", "profile": profile,
                                     **episode(env, strategy, m, a)})
        finally:
            env.close()
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sweep", action="store_true", help="also the 112-impact sweep")
    ap.add_argument("--out", type=Path, default=Path("results"),
                    help="where the data files go (default results/, which make publish reads)")
    args = ap.parse_args(argv)
    command = "python -m bench.profile_gap" + (" --sweep" if args.sweep else "")
    measurement = provenance.Measurement(command)
    print(f"(load average {measurement.load_before[0]:.1f} on {os.cpu_count()} cores)", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    report.write_csv(args.out / report.CART_TABLE_CSV, report.CART_TABLE_FIELDS, cart_table_gap())
    episodes = calibration_rows() + (sweep_rows() if args.sweep else [])
    report.write_csv(args.out / report.EPISODES_CSV, report.EPISODE_FIELDS, episodes)
    source = measurement.write(args.out / report.SOURCE_JSON)
    parts = ["cart-table", "calibration"] + (["sweep", "disagreements"] if args.sweep else [])
    for part in parts:
        print(f"\n## {part}", *report.lines(args.out, part), sep="\n")
    print(f"\n{provenance.sentence(source)}\n(data in {args.out}: make publish adds it to the ledger)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
