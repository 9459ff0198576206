"""The tables of "What the vrep profile does to the scenes" (docs/engines.md, issue 27 item 2),
from the data ``python -m bench.profile_gap`` writes and ``make publish`` keeps in the ledger:

- ``profile-gap-cart-table.csv``: per profile and forcing, the largest gap of pybullet's
  cart-table trajectory from the exact reference engine's (rad, m);
- ``profile-gap.csv``: one row per biped episode, ``set`` = ``calibration`` (the training ball
  and the calibration's 3.5 kg from 30°) or ``sweep`` (the fall-probability sweep's impacts),
  per profile and strategy;
- ``profile-gap.json``: when, where and how they were measured.

Rows are read from CSV, so every function here takes strings and converts them itself. Not a
command of the dispatcher: the measurement is a benchmark's (it runs the server in-process, which
this package does not), the tables are the docs'.
"""
from __future__ import annotations

import csv
import statistics
from pathlib import Path

from ..core import provenance
from ..report.tables import markdown_table
from . import protocol
from .fall_probability import SLIDE_THRESHOLD_M

PROFILES = ("project", "vrep")
STRATEGIES = {"locked": "waist locked", "model_zmp": "model-ZMP controller"}
CART_TABLE_CSV, EPISODES_CSV, SOURCE_JSON = ("profile-gap-cart-table.csv", "profile-gap.csv",
                                             "profile-gap.json")
EPISODE_FIELDS = ("set", "profile", "strategy", "ball_mass", "release_angle_deg",
                  "impact_momentum", "fallen", "fall_time_s", "max_foot_slide_m", "dfz_std_N",
                  "contact_flips")
CART_TABLE_FIELDS = ("profile", "forcing", "max_abs_dtheta_rad", "max_abs_dx_m")


def write_csv(path: Path, fields: tuple[str, ...], rows: list[dict]) -> Path:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows({k: ("" if r.get(k) is None else r[k]) for k in fields} for r in rows)
    return path


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _fallen(r: dict) -> bool:
    return int(r["fallen"]) == 1


def _fate(r: dict) -> str:
    return f"falls at {float(r['fall_time_s']):.2f} s" if _fallen(r) else "stands"


def cart_table_lines(rows: list[dict]) -> list[str]:
    """Per profile, the largest |Δθ| unforced and under the ±5 N steps, and the largest |Δx|."""
    by = {(r["profile"], r["forcing"]): r for r in rows}
    table = []
    for profile in PROFILES:
        none, steps = by.get((profile, "none")), by.get((profile, "steps"))
        if none is None or steps is None:
            continue
        dx = max(float(none["max_abs_dx_m"]), float(steps["max_abs_dx_m"]))
        table.append([profile, f"{float(none['max_abs_dtheta_rad']):.1e} rad",
                      f"{float(steps['max_abs_dtheta_rad']):.1e} rad", f"{dx:.1e} m"])
    return markdown_table(["pybullet profile vs reference", "no force: max \\|Δθ\\|",
                           "±5 N steps: max \\|Δθ\\|", "max \\|Δx\\|"], table)


def calibration_lines(rows: list[dict]) -> list[str]:
    table = []
    for r in (r for r in rows if r["set"] == "calibration"):
        outcome = (f"falls {float(r['fall_time_s']):.2f} s after the hit" if _fallen(r)
                   else "stands 3 s")
        table.append([r["profile"], f"{float(r['ball_mass']):g} kg from "
                      f"{float(r['release_angle_deg']):g}° ({float(r['impact_momentum']):.1f} N·s)",
                      STRATEGIES[r["strategy"]], outcome,
                      f"{float(r['max_foot_slide_m']) * 100:.2f} cm", f"{float(r['dfz_std_N']):.1f} N",
                      r["contact_flips"]])
    return markdown_table(["profile", "ball", "strategy", "outcome", "largest slide",
                           "Δf_z std, 0.2–0.7 s after the hit",
                           "contact made/lost, whole episode"], table)


def _paired(rows: list[dict], strategy: str) -> list[tuple[dict, dict]]:
    """(project row, vrep row) of every sweep impact both profiles ran."""
    key = lambda r: (float(r["ball_mass"]), float(r["release_angle_deg"]))  # noqa: E731
    sweep = [r for r in rows if r["set"] == "sweep" and r["strategy"] == strategy]
    vrep = {key(r): r for r in sweep if r["profile"] == "vrep"}
    return sorted(((r, vrep[key(r)]) for r in sweep if r["profile"] == "project" and key(r) in vrep),
                  key=lambda p: key(p[0]))


NO_SWEEP = "(this measurement has no fall sweep: `python -m bench.profile_gap --sweep`)"


def sweep_lines(rows: list[dict]) -> list[str]:
    """Per strategy: falls under each profile, same outcome, fall-time gap, slides, contacts."""
    if not any(r["set"] == "sweep" for r in rows):
        return [NO_SWEEP]
    table = []
    for strategy, label in STRATEGIES.items():
        pairs = _paired(rows, strategy)
        if not pairs:
            continue
        n = len(pairs)
        dt = [float(b["fall_time_s"]) - float(a["fall_time_s"]) for a, b in pairs
              if _fallen(a) and _fallen(b)]
        dts = (f"mean {statistics.mean(dt):+.2f} s, max \\|Δ\\| {max(abs(d) for d in dt):.2f} s"
               if dt else "–")
        col = lambda i, f: [float(p[i][f]) for p in pairs]  # noqa: E731
        slide, flips = [col(i, "max_foot_slide_m") for i in (0, 1)], [col(i, "contact_flips") for i in (0, 1)]
        table.append([label, f"{sum(_fallen(a) for a, _ in pairs)} / {n}",
                      f"{sum(_fallen(b) for _, b in pairs)} / {n}",
                      f"{sum(_fallen(a) == _fallen(b) for a, b in pairs)} / {n}", dts,
                      f"{max(slide[0]) * 1e3:.1f} / {max(slide[1]) * 1e3:.1f} mm",
                      " / ".join(str(sum(s >= SLIDE_THRESHOLD_M for s in run)) for run in slide),
                      f"{statistics.mean(flips[0]):.1f} / {max(flips[0]):.0f}; "
                      f"{statistics.mean(flips[1]):.1f} / {max(flips[1]):.0f}"])
    return markdown_table(["strategy", "falls project", "falls vrep", "same outcome",
                           "Δ fall time vrep − project (both fell)",
                           "largest slide project / vrep", "slides ≥ 2 cm project / vrep",
                           "contact made/lost per episode, mean / max: project; vrep"], table)


def disagreement_lines(rows: list[dict]) -> list[str]:
    """The sweep's impacts on which the two profiles disagree about the fall."""
    if not any(r["set"] == "sweep" for r in rows):
        return [NO_SWEEP]
    table = [[STRATEGIES[s], f"{float(a['ball_mass']):g} kg", f"{float(a['release_angle_deg']):g}°",
              f"{float(a['impact_momentum']):.1f} N·s", _fate(a), _fate(b)]
             for s in STRATEGIES for a, b in _paired(rows, s) if _fallen(a) != _fallen(b)]
    if not table:
        return ["The profiles agree on every impact."]
    return markdown_table(["strategy", "ball", "release", "momentum", "project", "vrep"], table)


PARTS = {"cart-table": (CART_TABLE_CSV, cart_table_lines),
         "calibration": (EPISODES_CSV, calibration_lines),
         "sweep": (EPISODES_CSV, sweep_lines),
         "disagreements": (EPISODES_CSV, disagreement_lines)}


def lines(root: Path, part: str) -> list[str]:
    """One part of the report from the files under ``root`` (a results root or the ledger)."""
    if part == "source":
        return [provenance.sentence_of(root / SOURCE_JSON, _missing())]
    if part not in PARTS:
        raise protocol.BadArguments(f"unknown profile-gap part {part!r}; known: source, "
                                    f"{', '.join(PARTS)}")
    name, render = PARTS[part]
    path = root / name
    return render(read_csv(path)) if path.exists() else [_missing()]


def _missing() -> str:
    return ("(no profile-gap data in the ledger yet: `python -m bench.profile_gap --sweep`, "
            "then `make publish`)")
