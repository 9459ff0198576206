"""The same impacts on two physics engines: how much does the biped's fate depend on the engine?

    python -m reproduction engine-gap [--scale paper|smoke] [--engines pybullet,mujoco] [--out results] [--jobs N]

For every impact of the fall-probability sweep (``reproduction.studies.fall_probability``: 16 ball
masses × 7 release angles; ``--scale smoke``: its 4 impacts) and each classical strategy (waist locked,
model-ZMP controller), one ``BipedEnv`` episode per engine, each on its own embedded server:
nothing differs but the engine. Per episode: fall or not (the env's termination, pelvis tilt
> 15°), time of the fall after the hit (s), peak |ZMP x| (m, from the foot sensors, Eqs. (1)–(4)),
largest foot slide (m). Output ``<out>/engine-gap.md`` (summary per strategy and the impacts on
which the engines disagree about the fall) and ``<out>/engine-gap.csv`` (every episode). The
numbers are reported as measured; nothing is tuned to make the engines agree (docs/engines.md).
"""
from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

from client.envs.biped import BipedEnv
from client.rollout import run_episode

from ..core import provenance
from ..core.policies import controller
from ..execute import executors
from ..execute.interface import Executor
from ..report.tables import markdown_table
from . import protocol
from .fall_probability import SLIDE_THRESHOLD_M, sweep

STRATEGIES = ("locked", "model_zmp")
FIELDS = ("engine", "strategy", "ball_mass", "release_angle_deg", "impact_momentum", "fallen",
          "fall_time_s", "peak_zmp_x_m", "max_foot_slide_m")
DATA, SOURCE = "engine-gap.csv", "engine-gap.json"   # every episode; how it was measured


def read_rows(path: Path) -> list[dict]:
    """``engine-gap.csv`` back as the rows ``measure`` made (numbers as numbers)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("ball_mass", "release_angle_deg", "impact_momentum", "peak_zmp_x_m",
                  "max_foot_slide_m"):
            r[k] = float(r[k])
        r["fallen"] = int(r["fallen"])
        r["fall_time_s"] = float(r["fall_time_s"]) if r["fall_time_s"] else ""
    return rows


def docs_lines(root: Path, part: str) -> list[str]:
    """A part of the report from the data under ``root`` (a results root or the ledger):
    ``source`` (who measured it), ``summary`` or ``disagreements``."""
    data, source = root / DATA, root / SOURCE
    if not data.exists():
        return ["(no engine-gap data in the ledger yet: `python -m reproduction engine-gap`, "
                "then `make publish`)"]
    rows = read_rows(data)
    engines = list(dict.fromkeys(r["engine"] for r in rows))
    if part == "source":
        return [provenance.sentence_of(source, "(made before the measurement's record was kept: "
                                       "no machine or load)")]
    if len(engines) != 2 or part not in ("summary", "disagreements"):
        raise protocol.BadArguments(f"engine-gap: part {part!r} of {len(engines)} engines; "
                                    "known parts: source, summary, disagreements")
    render = summary_lines if part == "summary" else disagreement_lines
    return render(rows, *engines)


def episode_row(env: BipedEnv, strategy: str, mass: float, angle: float) -> dict:
    """One episode of ``strategy`` after the impact (mass kg, release angle °)."""
    peak = {"zmp": 0.0, "slide": 0.0}

    def track(obs, action, reward, next_obs, terminated, truncated, info):
        peak["zmp"] = max(peak["zmp"], abs(float(next_obs[0])))
        peak["slide"] = max(peak["slide"], info["foot_slide"])

    policy = controller(strategy, float(env.params["waist_max_velocity"]))
    ep = run_episode(env, policy, options={"ball_mass": mass, "release_angle_deg": angle},
                     on_step=track)
    return {"engine": env.engine, "strategy": strategy, "ball_mass": mass,
            "release_angle_deg": angle, "impact_momentum": ep.reset_info["impact_momentum"],
            "fallen": int(ep.terminated),
            "fall_time_s": ep.steps * env.dt if ep.terminated else "",
            "peak_zmp_x_m": peak["zmp"], "max_foot_slide_m": peak["slide"]}


def measure_cell(engine: str, strategy: str, impacts: list[tuple[float, float]]) -> list[dict]:
    """One cell of the grid: ``strategy`` over every impact on ``engine``, on its own server."""
    env = BipedEnv(engine=engine)
    try:
        return [episode_row(env, strategy, mass, angle) for mass, angle in impacts]
    finally:
        env.close()


def measure(engines: list[str], impacts: list[tuple[float, float]],
            ex: Executor | None = None) -> list[dict]:
    """Every (engine, strategy) cell through ``ex.map`` (default: in this process), rows
    engine by engine, strategy by strategy."""
    ex = ex or executors.make("local", jobs=1)
    calls = [(engine, strategy, impacts) for engine in engines for strategy in STRATEGIES]
    return [row for cell in ex.map(measure_cell, calls) for row in cell]


def _paired(rows: list[dict], a: str, b: str, strategy: str) -> list[tuple[dict, dict]]:
    key = lambda r: (r["ball_mass"], r["release_angle_deg"])  # noqa: E731
    other = {key(r): r for r in rows if r["engine"] == b and r["strategy"] == strategy}
    return [(r, other[key(r)]) for r in rows
            if r["engine"] == a and r["strategy"] == strategy and key(r) in other]


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):.3g}" if values else "–"


def summary_lines(rows: list[dict], a: str, b: str) -> list[str]:
    """Markdown: per strategy, falls and saves on each engine and the paired differences."""
    header = ["strategy", "impacts", f"falls {a}", f"falls {b}", "fall agrees",
              "median Δ fall time (s)", "median Δ peak ZMP x (mm)",
              f"slides ≥ {SLIDE_THRESHOLD_M * 100:.0f} cm {a} / {b}", f"median slide {a} / {b} (mm)"]
    table = []
    for s in STRATEGIES:
        pairs = _paired(rows, a, b, s)
        if not pairs:
            continue
        dt = [r2["fall_time_s"] - r1["fall_time_s"] for r1, r2 in pairs if r1["fallen"] and r2["fallen"]]
        dz = [1000 * (r2["peak_zmp_x_m"] - r1["peak_zmp_x_m"]) for r1, r2 in pairs]
        slid = lambda e: sum(r[e]["max_foot_slide_m"] >= SLIDE_THRESHOLD_M for r in ({0: p[0], 1: p[1]} for p in pairs))  # noqa: E731
        med_slide = [_median([1000 * p[i]["max_foot_slide_m"] for p in pairs]) for i in (0, 1)]
        table.append([s, len(pairs), sum(p[0]["fallen"] for p in pairs),
                      sum(p[1]["fallen"] for p in pairs),
                      f"{sum(p[0]['fallen'] == p[1]['fallen'] for p in pairs)}/{len(pairs)}",
                      _median(dt), _median(dz), f"{slid(0)} / {slid(1)}",
                      f"{med_slide[0]} / {med_slide[1]}"])
    return markdown_table(header, table)


def disagreement_lines(rows: list[dict], a: str, b: str) -> list[str]:
    fate = lambda r: f"falls at {r['fall_time_s']:.2f} s" if r["fallen"] else "stands"  # noqa: E731
    table = [[s, f"{r1['ball_mass']:g}", f"{r1['release_angle_deg']:g}",
              f"{r1['impact_momentum']:.1f}", fate(r1), fate(r2)]
             for s in STRATEGIES for r1, r2 in _paired(rows, a, b, s)
             if r1["fallen"] != r2["fallen"]]
    if not table:
        return ["The engines agree on every fall."]
    return markdown_table(["strategy", "ball (kg)", "release (°)", f"momentum {a} (N·s)", a, b],
                          table)


def write_report(rows: list[dict], out: Path, engines: list[str], smoke: bool,
                 measurement: provenance.Measurement) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    wall_s = measurement.write(out / SOURCE)["wall_s"]
    with open(out / DATA, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)
    a, b = engines[:2]
    n = len({(r["ball_mass"], r["release_angle_deg"]) for r in rows})
    text = [f"# The same impacts on {a} and {b}", "",
            f"{n} impacts ({'smoke: 4' if smoke else 'the fall-probability sweep'}), waist locked "
            f"and model-ZMP controller, one episode each per engine; measured in {wall_s:.0f} s. "
            "Δ = " f"{b} − {a}, over impacts where both fell (fall time) or all (peak ZMP).", "",
            *summary_lines(rows, a, b), "", "## Impacts where the engines disagree about the fall",
            "", *disagreement_lines(rows, a, b), ""]
    path = out / "engine-gap.md"
    path.write_text("\n".join(text))
    return path


def main(argv: list[str] | None = None) -> int:
    p = protocol.parser("engine-gap", __doc__, source=False,
                        jobs_help="(engine, strategy) cells at a time (JOBS; default 1)")
    p.add_argument("--smoke", dest="scale", action="store_const", const="smoke",
                   help=argparse.SUPPRESS)   # the old spelling of --scale smoke
    p.add_argument("--engines", default="pybullet,mujoco")
    return protocol.run("engine-gap", p, _main, argv)


def _main(args: argparse.Namespace) -> int:
    engines = [e for e in args.engines.split(",") if e]
    if len(engines) != 2:
        raise protocol.BadArguments("--engines takes two engines, e.g. pybullet,mujoco")
    smoke = args.scale == "smoke"
    measurement = provenance.Measurement(f"python -m reproduction engine-gap --scale {args.scale} "
                                         f"--engines {args.engines}")
    rows = measure(engines, sweep(smoke), protocol.executor(args))
    path = write_report(rows, protocol.output_root(args), engines, smoke, measurement)
    print(path.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
