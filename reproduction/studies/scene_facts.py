"""`python -m reproduction scene-facts` (`make scene-facts`): the cart-table scene's physical facts
that the docs argue from, measured on the engines as they are, into the evidence ledger.

    python -m reproduction scene-facts [--out results]

Three measurements, each seconds long (no learning, no server: the engines in this process):

- **engine agreement**: every engine that carries the cart-table (pybullet; MuJoCo when its
  extra is installed) against the reference engine's RK4 over one second from 1°, with no
  force and with ±5 N force steps: the largest |Δθ| (rad) and |Δx| (m) along the way; and the
  reference itself at 0.1 ms steps instead of its 2.5 ms (its own integration error)
  (docs/engines.md, Cart-table; tests/test_cart_table_engines.py holds the same
  trajectory to its bounds);
- **the LQR** (Eq. (6)'s discrete LQR, ``client.controllers.CartTableLQR``) on the reference
  engine for 10 s from 1° and from ±0.5°: whether it holds, its peak tilt and its largest force,
  against the force limit (docs/decisions.md, The cart-table's parameters);
- **no force**: when the table passes 15° from 1° and from 0.5°.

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
from typing import Callable, Iterable

import numpy as np
from client.controllers import CartTableLQR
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
    return rows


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
    for line in docs_lines(args.out, "agreement") + [""] + docs_lines(args.out, "balance"):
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
    raise ValueError(f"scene-facts: no part {part!r} (agreement, balance, source)")


if __name__ == "__main__":
    sys.exit(main())
