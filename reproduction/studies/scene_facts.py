"""`python -m reproduction scene-facts` (`make scene-facts`): the scenes' physical facts that the
docs argue from, measured on the engines as they are, into the evidence ledger.

    python -m reproduction scene-facts [--out results]

Four measurements, seconds in all (no learning; the cart-table's engines in this process, the
biped through an embedded server over ZeroMQ):

- **engine agreement**: every engine that carries the cart-table (pybullet; MuJoCo when its
  extra is installed) against the reference engine's RK4 over one second from 1°, with no
  force and with ±5 N force steps: the largest |Δθ| (rad) and |Δx| (m) along the way; and the
  reference itself at 0.1 ms steps instead of its 2.5 ms (its own integration error)
  (docs/engines.md, Cart-table; tests/test_cart_table_engines.py holds the same
  trajectory to its bounds);
- **the LQR** (Eq. (6)'s discrete LQR, ``client.controllers.CartTableLQR``) on the reference
  engine for 10 s from 1° and from ±0.5°: whether it holds, its peak tilt and its largest force,
  against the force limit (docs/decisions.md, The cart-table's parameters);
- **no force**: when the table passes 15° from 1° and from 0.5°;
- **the biped's ZMP** on every engine that carries it: standing with no ball, the force
  sensors' vertical forces against the weight above them, and the ZMP of Eqs. (1)–(4) (read
  over the remote API, ``client.zmp``) against the engine's contact centre of pressure and the
  centre of mass's ground projection; after a 3 kg ball, the largest ZMP–CoP distance while
  both feet carry load (docs/decisions.md, Biped sensors).

Writes ``<out>/scene-facts.csv`` (one fact per row: ``fact``, ``engine``, ``condition``,
``value``, ``unit``) and ``scene-facts.json`` (``core.provenance``: who, where, what load);
``make publish`` adds both to the ledger and ``make docs`` prints them (``docs_lines``).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
from client.controllers import CartTableLQR
from client.transport import RemoteApiClient, SimServerProcess
from client.zmp import read_zmp
from sim_server.catalogue import SCENES, create_engine
from sim_server.engines.base import Engine

from ..core import provenance
from ..core.runs import RESULTS
from ..report.tables import markdown_table

CSV, RECORD = "scene-facts.csv", "scene-facts.json"
FIELDS = ["fact", "engine", "condition", "value", "unit"]
DT = 0.01                                   # s, one pass: the paper's step
PIVOT, SLIDER = 0, 2                        # the cart-table's joints (sim_server/scenes)
START = math.radians(1.0)                   # task 1's start, the agreement's trajectory
FALLEN = math.radians(15.0)                 # Section 4.1's limit
# ±5 N held for 0.2 s at a time, then none: 1 s that drives the table far from upright (≈ 40°)
STEP_N, STEP_PASSES = 5.0, 20
FORCE_STEPS = ([STEP_N] * STEP_PASSES + [-STEP_N] * STEP_PASSES) * 2 + [0.0] * STEP_PASSES
PROFILES = {"no force": [0.0] * 100, "±5 N steps": FORCE_STEPS}
LQR_STARTS_DEG = (1.0, 0.5, -0.5)
ZERO_FORCE_STARTS_DEG = (1.0, 0.5)
HOLD_S = 10.0
FINE, FINE_STEP_S = "reference at 0.1 ms", 1e-4   # the reference's RK4 against itself, finer


def trajectory(engine: Engine, theta0: float, forces: Iterable[float], x0: float = 0.0) -> np.ndarray:
    """The states (θ, θ̇, x, ẋ) after each pass, force ``forces[k]`` (N) during pass k, from tilt
    ``theta0`` (rad) and cart position ``x0`` (m); the engine is stopped (its scene restored)
    afterwards."""
    engine.set_joint_position(PIVOT, theta0)
    engine.set_joint_position(SLIDER, x0)
    engine.start()
    out = []
    try:
        for f in forces:
            engine.set_joint_target_force(SLIDER, f)
            engine.step(DT)
            out.append(engine.cart_table_state())
    finally:
        engine.stop()
    return np.array(out)


def balance(engine: Engine, force: Callable[..., float] | None, theta0: float,
            seconds: float = HOLD_S) -> tuple[float | None, float, float]:
    """One episode of ``force(θ, θ̇, x, ẋ)`` (None: no force) from ``theta0``: (the time the table
    passed 15° or the cart left the top, or None if it held ``seconds``; the peak |θ| in rad;
    the largest |force| in N)."""
    half_top = engine.params.top_length / 2
    engine.set_joint_position(PIVOT, theta0)
    engine.start()
    peak = largest = 0.0
    try:
        for k in range(round(seconds / DT)):
            f = force(*engine.cart_table_state()) if force else 0.0
            largest = max(largest, abs(f))
            engine.set_joint_target_force(SLIDER, f)
            engine.step(DT)
            theta, _, x, _ = engine.cart_table_state()
            peak = max(peak, abs(theta))
            if abs(theta) > FALLEN or abs(x) > half_top:
                return (k + 1) * DT, peak, largest
    finally:
        engine.stop()
    return None, peak, largest


# ----------------------------------------------------------------------------- the biped's ZMP
G = 9.81                                    # m/s²
SETTLE_STEPS = 150                          # 1.5 s: the stance settles
IMPACT_BALL_KG = 3.0                        # a ball the locked robot survives, from 30°
LOADED_N, UPRIGHT = 50.0, math.radians(5.0)  # both feet carry load, the pelvis nearly upright
WEIGHT_FACT = "sensors' vertical forces against the weight above them"
COP_FACT = "ZMP of Eqs. (1)–(4) against the contact centre of pressure"
COM_FACT = "ZMP of Eqs. (1)–(4) against the centre of mass's ground projection"
STEPS_FACT = "steps compared"
IMPACT_CONDITION = f"after a {IMPACT_BALL_KG:g} kg ball, both feet loaded"


def _call(sim: Any, name: str, *args: Any) -> Any:
    return sim.callScriptFunction(name, sim.scripttype_childscript, *args)


def restart(sim: Any, ball_mass: float, release_angle_deg: float = 30.0) -> None:
    """The biped scene stopped, its ball set (0: no ball), and started again, stepping."""
    sim.stopSimulation()
    while sim.getSimulationState() != sim.simulation_stopped:
        pass
    _call(sim, "setParameter@Robot", "ball_mass", ball_mass)
    _call(sim, "setParameter@Robot", "release_angle_deg", release_angle_deg)
    sim.setStepping(True)
    sim.startSimulation()


def stance(sim: Any) -> dict:
    """The robot standing with no ball, after ``SETTLE_STEPS``: the weight above the sensors
    (N), the sensors' vertical forces (N), the ZMP of Eqs. (1)–(4) read over the remote API, the
    engine's contact centre of pressure and the centre of mass (x, y in m), the sensors'
    positions, and the scene's parameters."""
    prm = _call(sim, "getParameters@Robot")
    restart(sim, ball_mass=0.0)
    for _ in range(SETTLE_STEPS):
        sim.step()
    right, left = sim.getObject("/rightFootSensor"), sim.getObject("/leftFootSensor")
    _, f_r, _ = sim.readForceSensor(right)
    _, f_l, _ = sim.readForceSensor(left)
    px, py, _ = read_zmp(sim, right, left, prm["sensor_height"])
    cx, cy, _ = _call(sim, "getContactCoP@Robot")
    com = _call(sim, "getCenterOfMass@Robot")
    out = {"weight": prm["mass_above_sensors"] * G, "fz": (f_r[2], f_l[2]), "zmp": (px, py),
           "cop": (cx, cy), "com": (com[0], com[1]), "params": prm,
           "sensors": (sim.getObjectPosition(right, -1), sim.getObjectPosition(left, -1))}
    sim.stopSimulation()
    return out


def impact_gap(sim: Any, ball_mass: float = IMPACT_BALL_KG) -> tuple[float, int, bool]:
    """The largest distance (m) between the ZMP of Eqs. (1)–(4) and the contact centre of
    pressure after the ball hits, over the steps where both feet carry load and the pelvis
    leans under 5° (flat feet: where Eqs. (1)–(2) apply); how many steps that was; whether the
    ball hit within ``SETTLE_STEPS``."""
    d = _call(sim, "getParameters@Robot")["sensor_height"]
    right, left = sim.getObject("/rightFootSensor"), sim.getObject("/leftFootSensor")
    pelvis = sim.getObject("/Pelvis")
    restart(sim, ball_mass=ball_mass)
    compared, worst, hit_seen = 0, 0.0, False
    for _ in range(SETTLE_STEPS):
        sim.step()
        hit_seen = hit_seen or sim.getInt32Signal("ballHit") == 1
        if not hit_seen:
            continue
        _, f_r, _ = sim.readForceSensor(right)
        _, f_l, _ = sim.readForceSensor(left)
        qx, qy, _, _ = sim.getObjectQuaternion(pelvis, -1)
        lean = math.acos(1 - 2 * (qx * qx + qy * qy))
        if min(f_r[2], f_l[2]) > LOADED_N and lean < UPRIGHT:
            px, py, _ = read_zmp(sim, right, left, d)
            cx, cy, _ = _call(sim, "getContactCoP@Robot")
            worst = max(worst, math.hypot(px - cx, py - cy))
            compared += 1
    sim.stopSimulation()
    return worst, compared, hit_seen


def biped_rows(engine: str) -> list[dict]:
    """The biped's ZMP facts on ``engine``, through its own embedded server over ZeroMQ."""
    with SimServerProcess(scene="biped", engine=engine, dt=DT) as server:
        client = RemoteApiClient(server.address, timeout_s=10.0)
        try:
            sim = client.require("sim")
            st = stance(sim)
            worst, compared, _ = impact_gap(sim)
        finally:
            client.close()
    fact = lambda name, condition, value, unit: {"fact": name, "engine": engine,   # noqa: E731
                                                 "condition": condition, "value": value, "unit": unit}
    return [fact(WEIGHT_FACT, "standing", abs(sum(st["fz"]) - st["weight"]) / st["weight"], "relative"),
            fact(COP_FACT, "standing", math.dist(st["zmp"], st["cop"]), "m"),
            fact(COM_FACT, "standing", math.dist(st["zmp"], st["com"]), "m"),
            fact(COP_FACT, IMPACT_CONDITION, worst, "m"),
            fact(STEPS_FACT, IMPACT_CONDITION, float(compared), "steps")]


def compared_engines() -> tuple[list[str], list[str]]:
    """(engines compared with the reference here, those whose package is missing)."""
    here, missing = [], []
    for name in sorted(SCENES["cart_table"], key=lambda e: (e != "pybullet", e)):   # default first
        if name == "reference":
            continue
        try:
            create_engine(name, "cart_table").close()
            here.append(name)
        except ValueError:                   # e.g. MuJoCo, an optional extra, not installed
            missing.append(name)
    return here, missing


def measure() -> list[dict]:
    """Every fact, as rows of ``FIELDS``."""
    rows = []
    reference = create_engine("reference", "cart_table")
    try:
        engines, _ = compared_engines()
        for name in [FINE] + engines:
            other = create_engine("reference" if name == FINE else name, "cart_table")
            if name == FINE:                 # its own scheme at a 25 times finer step: its error
                other.max_step = FINE_STEP_S
            try:
                for condition, forces in PROFILES.items():
                    ref, got = trajectory(reference, START, forces), trajectory(other, START, forces)
                    rows += [{"fact": "max |Δθ| against the reference", "engine": name,
                              "condition": condition, "value": float(np.abs(got[:, 0] - ref[:, 0]).max()),
                              "unit": "rad"},
                             {"fact": "max |Δx| against the reference", "engine": name,
                              "condition": condition, "value": float(np.abs(got[:, 2] - ref[:, 2]).max()),
                              "unit": "m"}]
            finally:
                other.close()
        lqr = CartTableLQR(reference.script_functions()["getParameters@Table"].call()[0], dt=DT)
        for deg in LQR_STARTS_DEG:
            fell, peak, largest = balance(reference, lqr.force, math.radians(deg))
            condition = f"LQR from {deg:g}°"
            rows += [{"fact": "held 10 s", "engine": "reference", "condition": condition,
                      "value": float(fell is None), "unit": "yes=1"},
                     {"fact": "peak tilt", "engine": "reference", "condition": condition,
                      "value": math.degrees(peak), "unit": "deg"},
                     {"fact": "largest force", "engine": "reference", "condition": condition,
                      "value": largest, "unit": "N"}]
        rows.append({"fact": "force limit", "engine": "reference", "condition": "the scene",
                     "value": float(reference.params.force_limit), "unit": "N"})
        for deg in ZERO_FORCE_STARTS_DEG:
            fell, _, _ = balance(reference, None, math.radians(deg))
            rows.append({"fact": "falls past 15° after", "engine": "reference",
                         "condition": f"no force from {deg:g}°",
                         "value": float("nan") if fell is None else fell, "unit": "s"})
    finally:
        reference.close()
    for engine in biped_engines():
        rows += biped_rows(engine)
    return rows


def biped_engines() -> list[str]:
    """The engines that carry the biped here (pybullet first; MuJoCo with its extra)."""
    here = []
    for name in sorted(SCENES["biped"], key=lambda e: (e != "pybullet", e)):
        try:
            create_engine(name, "biped").close()
            here.append(name)
        except ValueError:
            pass
    return here


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m reproduction scene-facts",
                                description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=RESULTS, metavar="DIR",
                   help=f"where {CSV} and {RECORD} go (default results/)")
    args = p.parse_args(argv)
    measurement = provenance.Measurement("python -m reproduction scene-facts")
    rows = measure()
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / CSV, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows({**r, "value": repr(r["value"])} for r in rows)
    measurement.write(args.out / RECORD)
    for line in (docs_lines(args.out, "agreement") + [""] + docs_lines(args.out, "balance") + [""]
                 + docs_lines(args.out, "zmp")):
        print(line)
    print(f"scene-facts: wrote {args.out / CSV} and {args.out / RECORD}")
    return 0


# ----------------------------------------------------------------------------- the docs' blocks
def newest(root: Path) -> Path | None:
    """The folder of the newest measurement under a ledger (its top, or a copy beside it,
    ``also/<k>/``: a measurement on other code or another machine goes beside the first)."""
    held = [d for d in [root, *sorted(root.glob("also/*"))]
            if (d / CSV).exists() and (d / RECORD).exists()]
    return max(held, key=lambda d: json.loads((d / RECORD).read_text())["started_unix"],
               default=None)


def docs_lines(root: Path, part: str) -> list[str]:
    """``part=agreement``: the engines against the reference (a table); ``part=balance``: the LQR
    and no force (one sentence); ``part=source``: who measured them. From the newest
    measurement under ``root``."""
    where = newest(root)
    if where is None:
        return ["(no scene facts in the ledger yet: `make scene-facts`, then `make publish`)"]
    with open(where / CSV, newline="") as f:
        rows = [{**r, "value": float(r["value"])} for r in csv.DictReader(f)]
    if part == "source":
        return [provenance.sentence(json.loads((where / RECORD).read_text()))]
    value = {(r["fact"], r["engine"], r["condition"]): r["value"] for r in rows}
    if part == "agreement":
        engines = list(dict.fromkeys(r["engine"] for r in rows if r["fact"].startswith("max |Δθ|")))
        return [f"Over {len(FORCE_STEPS) * DT:g} s from {math.degrees(START):g}°, with no force "
                f"and with force steps of ±{STEP_N:g} N held {STEP_PASSES * DT:g} s each (then none), "
                "the largest difference along the way from the reference engine's trajectory:",
                ""] + markdown_table(
            ["engine vs reference", "no force: max \\|Δθ\\|", "±5 N steps: max \\|Δθ\\|", "max \\|Δx\\|"],
            [[e, f"{value[('max |Δθ| against the reference', e, 'no force')]:.1e} rad",
              f"{value[('max |Δθ| against the reference', e, '±5 N steps')]:.1e} rad",
              f"{max(value[('max |Δx| against the reference', e, c)] for c in PROFILES):.1e} m"]
             for e in engines])
    if part == "balance":
        limit = value[("force limit", "reference", "the scene")]
        said = []
        for deg in LQR_STARTS_DEG:
            c = f"LQR from {deg:g}°"
            held = "holds the table" if value[("held 10 s", "reference", c)] else "loses the table"
            said.append(f"from {deg:g}° it {held} for {HOLD_S:g} s, peak tilt "
                        f"{value[('peak tilt', 'reference', c)]:.1f}°, largest force "
                        f"{value[('largest force', 'reference', c)]:.1f} N")
        falls = [f"from {deg:g}° after {value[('falls past 15° after', 'reference', f'no force from {deg:g}°')]:.2f} s"
                 for deg in ZERO_FORCE_STARTS_DEG]
        return [f"The LQR (Eq. (6)) on the reference engine, against the {limit:g} N force limit: "
                + "; ".join(said) + ". With no force the table passes 15° " + " and ".join(falls) + "."]
    if part == "zmp":
        impact = IMPACT_CONDITION
        engines = list(dict.fromkeys(r["engine"] for r in rows if r["fact"] == STEPS_FACT))
        return markdown_table(
            ["engine", "standing: sensors' Σ F_z against the weight", "standing: ZMP vs contact CoP",
             "standing: ZMP vs CoM projection", "after the ball: ZMP vs contact CoP (largest)"],
            [[e, f"{value[(WEIGHT_FACT, e, 'standing')]:.1e}",
              f"{1000 * value[(COP_FACT, e, 'standing')]:.2g} mm",
              f"{1000 * value[(COM_FACT, e, 'standing')]:.2g} mm",
              f"{1000 * value[(COP_FACT, e, impact)]:.1f} mm over "
              f"{value[(STEPS_FACT, e, impact)]:.0f} steps"] for e in engines])
    raise ValueError(f"scene-facts: no part {part!r} (agreement, balance, zmp, source)")


if __name__ == "__main__":
    sys.exit(main())
