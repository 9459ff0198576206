"""Fall probability of the struck biped (the abstract's claim; the paper's stated future work:
"change the weight and height of the iron ball", Section 5), per waist strategy.

Sweep (the same impacts for every strategy, so the comparison is paired): ball mass 3.2–4.7 kg in
0.1 kg steps (16 masses) × release angle 0°, 5°, …, 30° above horizontal (7 angles; release
heights L(1 + sin α) = 1.00–1.50 m above the strike point with the 1 m rod) = 112 impacts,
impact momentum m·v ≈ 14–26 N·s (v measured by the scene just before contact). Why this range
(the calibration in ``sim_server/scenes/biped_model.py``): with the waist locked the robot stands
up to ≈ 17–18 N·s, so it falls in most of the sweep; the model-ZMP waist controller keeps it up
with the feet planted to ≈ 19–20 N·s; the capture limit of a 0.24 m foot (≈ 22 N·s) bounds what
any waist strategy can do, and the sweep runs a little past it. ``--scale smoke``: 4 impacts (3.0 and
4.7 kg at 0° and 30°), for CI.

Each impact is one ``BipedEnv`` episode over the real server: the ball strikes, the strategy acts
for 3 s (300 steps); a fall is the env's termination (pelvis lean beyond 15°). By default 16
impacts run at a time, on the instances of one server (``client.envs.vector.BipedVectorEnv``,
whose sub-envs equal ``BipedEnv`` bit for bit: the rows are the same; ``--instances N``);
``--no-batch`` runs one episode at a time, as before.

Saved = no fall within the 3 s AND the feet stayed planted: the largest foot slide of the
episode (``BipedEnv``'s ``info["foot_slide"]``: horizontal displacement of either foot sensor
since the hit) below ``SLIDE_THRESHOLD_M`` = 2 cm. The paper's feet "did not leave the ground"
(Section 4.2); a policy that keeps the pelvis upright by vibrating the robot across the floor
does not recover balance. Why 2 cm: the locked robot, which cannot slide its feet on purpose,
stays below it (0.2–0.7 cm when it stands, ≤ 1.5 cm when it falls: the sensor, 4 cm above the
sole, swings forward as the foot tips over its toe), while a bang-bang waist without the scene's
acceleration limit slid the feet 17–79 cm (previous calibration). The report prints the slides
measured in its own run, so the threshold can be checked against them.

Strategies: ``locked`` (waist held still), ``model_zmp`` (``client.controllers``: lean
feedback from a pelvis IMU), ``zmp_feedback`` (the same from the agents' own four-number state), and the
trained DDPG / model-based MPC agents when run directories of ``client.train`` are given
(``--ddpg DIR``, ``--mbmpc DIR``; each agent is rebuilt from what its ``run.json`` recorded and
restored from its last checkpoint, ``client.run_dir.load_agent``; several directories, e.g. the
five seeds of Figure 13, are pooled: every impact for each, reported together and per run). A
run that cannot be loaded is skipped with a message.

Each (strategy, checkpoint) is one cell of ``Executor.map`` on its own servers: ``--jobs N``
evaluates N at a time in worker processes, ``--executor ray`` makes each a Ray task (its run
directory shipped with it), ``--from ledger`` writes the report of the sweep the evidence ledger
holds without evaluating anything. Without ``--ddpg`` and the like, the agents are every seed
that ``make figure-13`` (and ``figure-13-extended``, ``ablation-sac``) left at the scale.

Output: ``<out>/fall-probability.md`` (fall probability and "not saved" probability — fall OR
foot slide ≥ 2 cm — with 95 % Wilson intervals, overall and per momentum band),
``<out>/fall-probability.csv`` (every impact, with its largest foot slide),
``<out>/fall-probability.png`` (both probabilities against impact momentum).
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import io
import math
import sys
import time
from pathlib import Path

import numpy as np

from client.envs.biped import BipedEnv
from client.envs.vector import BipedVectorEnv
from client.rollout import Policy, run_episode
from client.tasks import TASKS

from ..core.policies import CONTROLLERS, controller, load_agent_policy
from ..core.shipping import RunRef
from ..execute.interface import Executor
from ..report.diff import load_claims
from ..report.stats import N_BOOTSTRAP, wilson_interval
from ..report.tables import markdown_table
from ..report.verdicts import margin_verdict
from . import ablation, protocol

MASSES_KG = tuple(round(3.2 + 0.1 * i, 2) for i in range(16))
ANGLES_DEG = tuple(5.0 * i for i in range(7))
SMOKE_IMPACTS = ((3.0, 0.0), (3.0, 30.0), (4.7, 0.0), (4.7, 30.0))
BASELINE = "locked"       # the do-nothing strategy (the claim file's baseline)
SLIDE_THRESHOLD_M = 0.02  # feet "planted": largest foot slide below 2 cm (module doc)
MOMENTUM_BANDS = (12.0, 14.0, 16.0, 17.0, 18.0, 19.0, 20.0, 22.0, 24.0, 28.0)  # N·s


def sweep(smoke: bool = False) -> list[tuple[float, float]]:
    """(ball mass kg, release angle °) of every impact."""
    if smoke:
        return list(SMOKE_IMPACTS)
    return [(m, a) for m in MASSES_KG for a in ANGLES_DEG]


def run_impact(env: BipedEnv, policy: Policy, mass: float, angle: float) -> dict:
    peak = {"tilt": 0.0, "foot_slide": 0.0}

    def track(obs, action, reward, next_obs, terminated, truncated, info):
        for key in peak:
            peak[key] = max(peak[key], info[key])

    episode = run_episode(env, policy, options={"ball_mass": mass, "release_angle_deg": angle},
                          on_step=track)
    return _impact_row(mass, angle, episode.reset_info, peak["tilt"], peak["foot_slide"],
                       episode.terminated, episode.steps)


def _impact_row(mass: float, angle: float, reset_info: dict, peak_tilt: float,
                peak_slide: float, fallen: bool, steps: int) -> dict:
    """One impact's row, from what its episode's reset and steps reported (as ``run_impact``)."""
    max_tilt = max(reset_info["tilt"], peak_tilt)
    max_slide = max(reset_info["foot_slide"], peak_slide)
    return {"ball_mass": mass, "release_angle_deg": angle,
            "hit_speed": reset_info["hit_speed"], "impact_momentum": reset_info["impact_momentum"],
            "fallen": int(fallen), "steps": steps, "max_tilt_deg": math.degrees(max_tilt),
            "max_foot_slide_m": max_slide,
            "not_saved": int(fallen or max_slide >= SLIDE_THRESHOLD_M)}


def run_impacts_batched(vec: BipedVectorEnv, policy: Policy,
                        impacts: list[tuple[float, float]]) -> list[dict]:
    """``run_impact`` of every impact, ``vec.num_envs`` episodes at a time in one server: each
    sub-env takes the next impact as soon as its episode ends (a partial reset, one round trip
    for all that ended in the same step), and is held once none is left. The policy acts on each
    sub-env's observation and info, one call per sub-env and step, as in ``run_episode``; rows
    in the order of ``impacts``, equal to ``run_impact``'s (tests/test_vector.py, test_biped.py)."""
    n = vec.num_envs
    rows: list[dict | None] = [None] * len(impacts)
    slot: list[dict | None] = [None] * n  # the episode each sub-env runs
    queue = list(range(len(impacts)))
    obs = np.zeros((n, 4), np.float32)
    infos: list[dict] = [{} for _ in range(n)]

    def start(free: list[int]) -> None:
        mask = np.zeros(n, dtype=bool)
        masses, angles = np.zeros(n), np.zeros(n)
        for i in free:
            if not queue:
                break
            j = queue.pop(0)
            mask[i] = True
            masses[i], angles[i] = impacts[j]
            slot[i] = {"impact": j, "tilt": 0.0, "slide": 0.0, "steps": 0}
        if mask.any():
            o, batch = vec.reset(options={"reset_mask": mask, "ball_mass": masses,
                                          "release_angle_deg": angles})
            for i in np.flatnonzero(mask):
                obs[i] = o[i]
                infos[i] = BipedVectorEnv.sub_info(batch, int(i))
                slot[i]["reset_info"] = infos[i]
        vec.hold(np.array([s is None for s in slot]))

    start(list(range(n)))
    actions = np.zeros((n, 1))
    while any(s is not None for s in slot):
        for i in range(n):
            if slot[i] is not None:
                actions[i] = policy(obs[i], infos[i])
        o, _, terminated, truncated, batch = vec.step(actions)
        ended = []
        for i in range(n):
            ep = slot[i]
            if ep is None:
                continue
            obs[i] = o[i]
            infos[i] = BipedVectorEnv.sub_info(batch, i)
            ep["steps"] += 1
            ep["tilt"] = max(ep["tilt"], infos[i]["tilt"])
            ep["slide"] = max(ep["slide"], infos[i]["foot_slide"])
            if terminated[i] or truncated[i]:
                mass, angle = impacts[ep["impact"]]
                rows[ep["impact"]] = _impact_row(mass, angle, ep["reset_info"], ep["tilt"],
                                                 ep["slide"], bool(terminated[i]), ep["steps"])
                slot[i] = None
                ended.append(i)
        if ended:
            start(ended)
    return rows  # type: ignore[return-value]


def evaluate_policy(policy: Policy, impacts: list[tuple[float, float]], env: BipedEnv,
                    vec: BipedVectorEnv | None = None) -> list[dict]:
    """Every impact for one policy: ``vec.num_envs`` at a time on the instances of one server
    (``run_impacts_batched``), or without ``vec`` one episode at a time on ``env``
    (``run_impact``); the rows are the same either way."""
    if vec is not None:
        return run_impacts_batched(vec, policy, impacts)
    return [run_impact(env, policy, mass, angle) for mass, angle in impacts]


# Learned strategies: name in the report -> the algorithm its run directories hold. The paper's
# DDPG and MB-MPC; SAC, an extension, trained on the training ball, and on random impacts.
LEARNED = {"ddpg": "ddpg", "mbmpc": "mbmpc", "sac": "sac", "sac_impacts": "sac"}


def evaluate_cell(name: str, checkpoint: str, run: RunRef | None,
                  impacts: list[tuple[float, float]], batch: int = 16,
                  sim: str | None = None) -> tuple[list[dict] | None, str, float]:
    """One cell of the grid: strategy ``name`` (a controller, or one trained checkpoint
    ``run``) over every impact, on its own servers (embedded, or ``sim``): ``batch`` impacts at
    a time on the instances of one server (0: one at a time; a ``sim`` with too few instances
    falls back to that, saying so). Returns (rows, or None if the agent cannot be loaded; what
    was said about it; seconds)."""
    said: list[str] = []
    env = TASKS["biped"].make_env(sim=sim)
    vec = None
    try:
        if batch > 0:
            try:
                vec = BipedVectorEnv(min(batch, len(impacts)), sim=sim)
            except ValueError as exc:   # sim names a one-instance server (or one with too few)
                if sim is None:
                    raise
                said.append(f"fall-probability: {exc}; evaluating one episode at a time")
        if run is None:
            policy = controller(name, float(env.action_space.high[0]))
        else:
            with run.opened() as where:
                text = io.StringIO()
                with contextlib.redirect_stderr(text):
                    policy = load_agent_policy(LEARNED[name], str(where), env)
            said.append(text.getvalue().replace(str(where), checkpoint).strip())
            if policy is None:
                return None, "\n".join(x for x in said if x), 0.0
        t0 = time.perf_counter()
        rows = [{"strategy": name, "checkpoint": checkpoint, **r}
                for r in evaluate_policy(policy, impacts, env, vec)]
        return rows, "\n".join(x for x in said if x), time.perf_counter() - t0
    finally:
        if vec is not None:
            vec.close()
        env.close()


def default_agents(args: argparse.Namespace) -> dict[str, list[str]]:
    """The trained runs the figures left under the scale's tree (``--from``): every seed of
    Figure 13's DDPG and MB-MPC and of its extended figure's SAC, and SAC trained on random
    impacts (``make ablation-sac``, variant random-impacts)."""
    root = protocol.runs_root(args)
    found = {name: sorted(str(d) for d in (root / "runs" / "biped" / LEARNED[name]).glob("seed*"))
             for name in ("ddpg", "mbmpc", "sac")}
    impacts = ablation.variant_runs_root(protocol.source_root(args), "sac-biped",
                                         "random-impacts", args.scale) / "runs" / "biped" / "sac"
    found["sac_impacts"] = sorted(str(d) for d in impacts.glob("seed*"))
    return found


def cells(args: argparse.Namespace) -> tuple[list[tuple[str, str]], list[str]]:
    """([(strategy, run directory or '' for a controller)], the paper's strategies without a
    checkpoint): the controllers, then every learned strategy given (``--ddpg`` ...), or, for
    one not given, the runs ``default_agents`` finds. DDPG and MB-MPC missing are said once."""
    entries = [(name, "") for name in CONTROLLERS]
    found = default_agents(args) if not args.no_default_agents else {}
    skipped = []
    for name in LEARNED:
        directories = getattr(args, name) or found.get(name) or []
        if directories:
            entries += [(name, str(d)) for d in directories]
        elif name in ("ddpg", "mbmpc"):
            print(f"fall-probability: skipping {name}: no checkpoint given "
                  f"(--{name.replace('_', '-')} DIR) or found", file=sys.stderr)
            skipped.append(name)
    return entries, skipped


def evaluate(entries: list[tuple[str, str]], impacts: list[tuple[float, float]],
             ex: Executor, batch: int = 16, sim: str | None = None,
             progress: bool = True) -> tuple[list[dict], list[str]]:
    """Every (strategy, checkpoint) of ``entries`` one cell of ``ex.map`` (this process at
    JOBS 1, worker processes, or Ray tasks); (rows in the entries' order, the strategies none
    of whose checkpoints could be loaded)."""
    calls = [(name, d, ex.ship(d) if d else None, impacts, batch, sim) for name, d in entries]

    def report(i: int, result: tuple) -> None:
        rows, said, seconds = result
        name, d = entries[i]
        if said:
            print(said, file=sys.stderr)
        if rows is not None and progress:
            falls, lost = sum(r["fallen"] for r in rows), sum(r["not_saved"] for r in rows)
            label = f"{name} ({d})" if d else name
            print(f"fall-probability: {label}: {falls}/{len(impacts)} falls, {lost}/{len(impacts)} "
                  f"not saved ({seconds:.1f} s)", file=sys.stderr)
    results = ex.map(evaluate_cell, calls, report)
    rows = [r for result in results if result[0] is not None for r in result[0]]
    loaded = {entries[i][0] for i, result in enumerate(results) if result[0] is not None}
    not_loaded = [a for a in dict.fromkeys(n for n, _ in entries) if a not in loaded]
    return rows, not_loaded


def _band_label(lo: float, hi: float) -> str:
    return f"{lo:g}–{hi:g}"


def _bands(rows: list[dict], name: str):
    """(lo, hi, rows of ``name`` with lo ≤ momentum < hi) of every momentum band."""
    for lo_b, hi_b in zip(MOMENTUM_BANDS[:-1], MOMENTUM_BANDS[1:]):
        yield lo_b, hi_b, [r for r in rows if r["strategy"] == name
                           and lo_b <= r["impact_momentum"] < hi_b]


def _cell(rs: list[dict], key: str) -> str:
    k = sum(r[key] for r in rs)
    a, b = wilson_interval(k, len(rs))
    return f"{k}/{len(rs)}, {k / len(rs):.2f} [{a:.2f}, {b:.2f}]"


def _cm(x: float) -> str:
    return f"{100 * x:.1f}"


def slide_summary(rows: list[dict], name: str) -> str:
    """One plain sentence: how many of ``name``'s no-fall impacts slid the feet, and how far."""
    standing = [r for r in rows if r["strategy"] == name and not r["fallen"]]
    fell = [r for r in rows if r["strategy"] == name and r["fallen"]]
    if not standing:
        return f"**{name}**: no impact without a fall."
    slid = [r for r in standing if r["max_foot_slide_m"] >= SLIDE_THRESHOLD_M]
    sl = sorted(r["max_foot_slide_m"] for r in standing)
    text = (f"**{name}**: {len(standing)} impacts without a fall; in {len(slid)} of them the feet "
            f"slid ≥ {_cm(SLIDE_THRESHOLD_M)} cm (largest foot slide per impact, no-fall impacts: "
            f"median {_cm(float(np.median(sl)))} cm, range {_cm(sl[0])}–{_cm(sl[-1])} cm")
    if fell:
        text += f"; in its falls up to {_cm(max(r['max_foot_slide_m'] for r in fell))} cm"
    text += ")."
    if len(slid) > len(standing) / 2:
        most = "All" if len(slid) == len(standing) else "Most"
        text += (f" {most} of {name}'s \"saves\" slide the feet across the floor: they are not "
                 "balance recoveries with the feet planted, and count as not saved.")
    elif not slid:
        text += " Its feet stay planted."
    return text


def strategy_table(rows: list[dict]) -> list[str]:
    """Per strategy (its checkpoints pooled): impacts, falls and the fall probability, feet
    slid, not saved and its probability, with 95 % Wilson intervals (the report's first table,
    and the one docs/results.md publishes from the ledger)."""
    table = []
    for n in dict.fromkeys(r["strategy"] for r in rows):
        rs = [r for r in rows if r["strategy"] == n]
        k = sum(r["fallen"] for r in rs)
        u = sum(r["not_saved"] for r in rs)
        lo, hi = wilson_interval(k, len(rs))
        ulo, uhi = wilson_interval(u, len(rs))
        table.append([n, len(rs), k, f"{k / len(rs):.2f} [{lo:.2f}, {hi:.2f}]", u - k, u,
                      f"{u / len(rs):.2f} [{ulo:.2f}, {uhi:.2f}]"])
    return markdown_table(
        ["strategy", "impacts", "falls", "fall probability [95 % Wilson]",
         f"stood but slid ≥ {_cm(SLIDE_THRESHOLD_M)} cm", "not saved",
         "not-saved probability [95 % Wilson]"], table)


def band_table(rows: list[dict], key: str = "fallen") -> list[str]:
    """Per impact-momentum band, each strategy's count of ``key`` (fallen or not_saved) over its
    impacts there, with the probability and its 95 % Wilson interval."""
    names = list(dict.fromkeys(r["strategy"] for r in rows))
    table = []
    for i, (lo_b, hi_b, _) in enumerate(_bands(rows, names[0])):
        cells = [_cell(rs, key) if rs else "–" for rs in
                 (list(_bands(rows, n))[i][2] for n in names)]
        if any(c != "–" for c in cells):
            table.append([_band_label(lo_b, hi_b)] + cells)
    return markdown_table(["momentum (N·s)"] + names, table)


def threshold_lines(rows: list[dict]) -> list[str]:
    """Per strategy (checkpoints pooled), in impact momentum (N·s): every impact below the
    first it does not save is saved, none above the last it saves is; and the largest impact
    any strategy saves (a save: no fall, feet planted)."""
    lines = []
    for n in dict.fromkeys(r["strategy"] for r in rows):
        rs = sorted((r for r in rows if r["strategy"] == n), key=lambda r: r["impact_momentum"])
        saved = [r["impact_momentum"] for r in rs if not r["not_saved"]]
        lost = [r["impact_momentum"] for r in rs if r["not_saved"]]
        if not saved:
            lines.append(f"- **{n}**: saves none of its {len(rs)} impacts "
                         f"({rs[0]['impact_momentum']:.1f}–{rs[-1]['impact_momentum']:.1f} N·s)")
            continue
        if not lost:
            lines.append(f"- **{n}**: saves all of its {len(rs)} impacts, up to {saved[-1]:.1f} N·s")
        elif lost[0] <= saved[0]:   # the weakest impact already lost (by one checkpoint or all)
            lines.append(f"- **{n}**: loses even the weakest impact ({lost[0]:.1f} N·s) at least "
                         f"once; saves {len(saved)} of {len(rs)}, none above {saved[-1]:.1f} N·s")
        else:
            lines.append(f"- **{n}**: saves every impact below {lost[0]:.1f} N·s and none above "
                         f"{saved[-1]:.1f} N·s ({len(saved)} of {len(rs)} saved)")
    best = max((r for r in rows if not r["not_saved"]), key=lambda r: r["impact_momentum"],
               default=None)
    if best is not None:
        lines.append(f"- the largest impact any strategy saves: {best['impact_momentum']:.1f} N·s "
                     f"({best['strategy']}, {best['ball_mass']:g} kg from "
                     f"{best['release_angle_deg']:g}°)")
    return lines


def paired_table(rows: list[dict], baseline: str = BASELINE) -> list[str]:
    """Each strategy against ``baseline`` on the same impacts (mass and release angle): the
    baseline's falls it saves, the impacts the baseline stands where it falls, and, for a
    strategy of several checkpoints, its falls per checkpoint."""
    fell = {(r["ball_mass"], r["release_angle_deg"]): bool(r["fallen"])
            for r in rows if r["strategy"] == baseline}
    table = []
    for n in dict.fromkeys(r["strategy"] for r in rows if r["strategy"] != baseline):
        rs = [r for r in rows if r["strategy"] == n
              and (r["ball_mass"], r["release_angle_deg"]) in fell]
        on_falls = [r for r in rs if fell[(r["ball_mass"], r["release_angle_deg"])]]
        on_stands = [r for r in rs if not fell[(r["ball_mass"], r["release_angle_deg"])]]
        checkpoints = list(dict.fromkeys(r["checkpoint"] for r in rs))
        per = (", ".join(str(sum(r["fallen"] for r in rs if r["checkpoint"] == c))
                         for c in checkpoints) if len(checkpoints) > 1 else "–")
        table.append([n, len(checkpoints),
                      f"{sum(not r['fallen'] for r in on_falls)} of {len(on_falls)}",
                      f"{sum(r['fallen'] for r in on_stands)} of {len(on_stands)}", per])
    return markdown_table(["strategy", "checkpoints", f"saves among the {baseline} waist's falls",
                           f"falls where the {baseline} waist stands",
                           f"falls per checkpoint (of {len(fell)})"], table)


def write_report(rows: list[dict], out: Path, smoke: bool, skipped: list[str]) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "fall-probability.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    names = list(dict.fromkeys(r["strategy"] for r in rows))
    thr = _cm(SLIDE_THRESHOLD_M)
    lines = ["# Fall probability of the struck biped", "",
             "Generated by `python -m reproduction fall-probability`" + (" --scale smoke" if smoke else "")
             + " (see its docstring for the sweep and the criteria).", "",
             "- **Fall**: pelvis lean > 15° within 3 s of the hit.",
             f"- **Not saved**: a fall, OR the feet slid: the largest horizontal displacement of "
             f"either foot sensor since the hit reached {thr} cm. The paper's feet stay on the "
             "ground (Section 4.2); keeping the pelvis upright by vibrating the robot across the "
             f"floor is not a balance recovery. Why {thr} cm: see the module docstring; the "
             "slides measured in this run are listed below.", "",
             ("Sweep: smoke, " + ", ".join(f"{m:g} kg at {a:g}°" for m, a in SMOKE_IMPACTS) + " release."
              if smoke else
              f"Sweep: ball mass {MASSES_KG[0]:g}–{MASSES_KG[-1]:g} kg in "
              f"{MASSES_KG[1] - MASSES_KG[0]:.2g} kg steps × release "
              "angle " + ", ".join(f"{a:g}°" for a in ANGLES_DEG) + " above horizontal (1 m rod: "
              "release 1.00–1.50 m above the strike point); impact momentum = mass × ball speed "
              "measured just before contact."), "",
             "Foot slide, measured in this run:", ""]
    lines += [f"- {slide_summary(rows, n)}" for n in names]
    for n in names:
        checkpoints = list(dict.fromkeys(r["checkpoint"] for r in rows if r["strategy"] == n))
        if len(checkpoints) > 1:
            per = []
            for c in checkpoints:
                rs = [r for r in rows if r["strategy"] == n and r["checkpoint"] == c]
                per.append(f"`{c}` {sum(r['fallen'] for r in rs)}/{len(rs)}")
            lines += ["", f"**{n}** pools {len(checkpoints)} trained checkpoints, every impact for "
                      "each (falls per checkpoint: " + ", ".join(per) + ")."]
    lines += [""] + strategy_table(rows)
    if BASELINE in names:
        lines += ["", f"Against the {BASELINE} waist, impact by impact:", ""] + paired_table(rows)
    for key, title in (("fallen", "Falls"), ("not_saved", f"Not saved (fall or foot slide ≥ {thr} cm)")):
        lines += ["", f"{title} per impact momentum band (N·s): count / impacts, probability "
                  "[95 % Wilson].", ""]
        lines += band_table(rows, key)
    lines += claim_lines(rows)
    if skipped:
        lines += ["", "Skipped (no usable checkpoint): " + ", ".join(skipped) + "."]
    lines += ["", "Plot: `fall-probability.png` (solid: fall, dashed: not saved); every impact, with "
              "its largest foot slide (`max_foot_slide_m`): `fall-probability.csv`.", ""]
    report = out / "fall-probability.md"
    report.write_text("\n".join(lines))
    _plot(rows, names, out / "fall-probability.png")
    return report


def fall_margin(rows: list[dict], strategy: str, baseline: str, n_boot: int | None = None,
                seed: int = 3) -> np.ndarray:
    """P(fall | baseline) − P(fall | strategy) over the sweep; with ``n_boot``, on that many
    bootstrap resamples of the impacts (the same for both: paired) and of the strategy's runs
    (checkpoints). One value per resample (or the point estimate)."""
    impacts = sorted({(r["ball_mass"], r["release_angle_deg"]) for r in rows})
    index = {imp: i for i, imp in enumerate(impacts)}
    base = np.zeros(len(impacts))
    for r in rows:
        if r["strategy"] == baseline:
            base[index[(r["ball_mass"], r["release_angle_deg"])]] = r["fallen"]
    runs = sorted({r["checkpoint"] for r in rows if r["strategy"] == strategy})
    mine = np.zeros((len(runs), len(impacts)))
    for r in rows:
        if r["strategy"] == strategy:
            mine[runs.index(r["checkpoint"]), index[(r["ball_mass"], r["release_angle_deg"])]] = r["fallen"]
    if n_boot is None:
        return np.array([base.mean() - mine.mean()])
    rng = np.random.default_rng(seed)
    imp = rng.integers(0, len(impacts), (n_boot, len(impacts)))
    run = rng.integers(0, len(runs), (n_boot, len(runs)))
    strat = np.array([mine[run[b]][:, imp[b]].mean() for b in range(n_boot)])
    return base[imp].mean(axis=1) - strat


def claim_lines(rows: list[dict]) -> list[str]:
    """The abstract's claim (``paper_figures/fall-probability.yaml``) against this sweep, with
    the same verdict rule as the figure diffs (``reproduction.report.diff``)."""
    names = set(r["strategy"] for r in rows)
    out = []
    for claim in load_claims("fall-probability")["claims"]:
        rule = claim["rule"]
        out += ["", f"## {claim['id']}: {claim['summary']}", "",
                f"> {claim['statement'].strip()}", "", f"Rule: {claim['rule_text'].strip()}", ""]
        if rule["baseline"] not in names:
            out.append(f"Not testable: no {rule['baseline']} trials in this sweep.")
            continue
        compared = [s for s in rule["strategies"] if s in names]
        for strategy in compared + [s for s in ("model_zmp",) if s in names]:
            point = float(fall_margin(rows, strategy, rule["baseline"])[0])
            boot = fall_margin(rows, strategy, rule["baseline"], N_BOOTSTRAP)
            n_runs = len({r["checkpoint"] for r in rows if r["strategy"] == strategy})
            o = margin_verdict(point, boot, n_runs, "", f"needs P(fall | {rule['baseline']}) "
                              f"− P(fall | {strategy}) > 0")
            label = strategy if strategy in compared else f"{strategy} (classical, for reference)"
            out.append(f"- **{label}**: {o.verdict}: {o.why}.")
        for strategy in rule["strategies"]:
            if strategy not in names:
                out.append(f"- **{strategy}**: not testable: no trained {strategy} given "
                           f"(`--{strategy} DIR`).")
    return out


def _plot(rows: list[dict], names: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for i, n in enumerate(names):
        colour = f"C{i}"
        for key, style, label in (("fallen", "-", f"{n}: fall"), ("not_saved", "--", f"{n}: not saved")):
            xs, ps, los, his = [], [], [], []
            for _, _, rs in _bands(rows, n):
                if rs:
                    k = sum(r[key] for r in rs)
                    a, b = wilson_interval(k, len(rs))
                    # At the band's mean momentum, nudged apart so the bars do not overlap.
                    mean = sum(r["impact_momentum"] for r in rs) / len(rs)
                    j = 2 * i + (key == "not_saved")
                    xs.append(mean + 0.06 * (j - (2 * len(names) - 1) / 2))
                    ps.append(k / len(rs))
                    los.append(max(0.0, k / len(rs) - a))  # rounding can make these -1e-17
                    his.append(max(0.0, b - k / len(rs)))
            ax.errorbar(xs, ps, yerr=[los, his], marker="o", capsize=3, color=colour,
                        linestyle=style, label=label)
    ax.set_xlabel("impact momentum m·v (N·s)")
    ax.set_ylabel("probability (95 % Wilson)")
    ax.set_ylim(-0.05, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = protocol.parser("fall-probability", __doc__, jobs_help="cells (strategy × checkpoint) "
                        "at a time, each on its own server (JOBS; default 1: in this process)")
    p.add_argument("--smoke", dest="scale", action="store_const", const="smoke",
                   help=argparse.SUPPRESS)   # the old spelling of --scale smoke
    p.add_argument("--ddpg", metavar="DIR", nargs="+",
                   help="trained DDPG run directories (several: pooled, e.g. all seeds; default "
                        "every seed under the scale's runs/biped/ddpg/)")
    p.add_argument("--mbmpc", metavar="DIR", nargs="+",
                   help="trained model-based MPC run directories (several: pooled; default as "
                        "for --ddpg)")
    p.add_argument("--sac", metavar="DIR", nargs="+",
                   help="SAC run directories (an extension beyond the paper; pooled; default as "
                        "for --ddpg)")
    p.add_argument("--sac-impacts", metavar="DIR", nargs="+",
                   help="SAC runs trained on impacts drawn over the sweep's range "
                        "(env options ball_mass_range, release_angle_range; pooled; default the "
                        "runs of make ablation-sac's random-impacts variant)")
    p.add_argument("--no-default-agents", action="store_true",
                   help="only the agents given: find none under the results root")
    p.add_argument("--sim", metavar="tcp://HOST:PORT",
                   help="a running sim server (default: each cell starts its own)")
    p.add_argument("--instances", type=int, default=16, metavar="N",
                   help="impacts evaluated at once, on N instances of one server (default 16; "
                   "with --sim, that server must hold them: sim-server --scene biped --instances N)")
    p.add_argument("--no-batch", action="store_true",
                   help="one episode at a time over a one-instance server (the old path)")
    return protocol.run("fall-probability", p, _main, argv)


INTS, TEXT = ("fallen", "steps", "not_saved"), ("strategy", "checkpoint")
# A row of fall-probability.csv is one fact: this strategy (this trained run of it) under this
# impact. ``make publish`` merges a new sweep's rows into the ledger's by it: the impacts of a
# run the ledger lacks (another strategy's, another seed's) are added; the same impact again,
# with the same outcome, is already there; with another outcome, the sweep goes beside.
MERGE_KEY = ["strategy", "checkpoint", "ball_mass", "release_angle_deg"]


def run_identity(checkpoint: str) -> str:
    """The run a checkpoint column names, whatever path it was evaluated from on whichever
    machine (a run directory or a policy export: ``.../<task>/<algo>/seed<N>``): its last three
    parts; a controller's (empty) as it is."""
    parts = Path(checkpoint).parts
    return "/".join(parts[-3:]) if len(parts) >= 3 and parts[-1].startswith("seed") else checkpoint


def read_rows(path: Path) -> list[dict]:
    """The rows of a ``fall-probability.csv`` as ``evaluate`` made them (numbers as numbers)."""
    with open(path, newline="") as f:
        return [{k: (v if k in TEXT else int(v) if k in INTS else float(v)) for k, v in r.items()}
                for r in csv.DictReader(f)]


def _main(args: argparse.Namespace) -> int:
    if args.source == "ledger":   # the sweep the ledger holds, reported again: nothing evaluated
        path = protocol.runs_root(args) / "fall-probability.csv"
        if not path.exists():
            raise protocol.BadArguments(f"--from ledger: the ledger holds no sweep at {path}")
        rows = read_rows(path)
        missing = [n for n in ("ddpg", "mbmpc") if n not in {r["strategy"] for r in rows}]
        report = write_report(rows, protocol.output_root(args), args.scale == "smoke", missing)
        print(f"fall-probability: wrote {report} from {path} (nothing evaluated)")
        return 0
    ex = protocol.executor(args)
    if args.sim and (ex.name != "local" or (args.jobs or 1) > 1):
        raise protocol.BadArguments("--sim is for one cell at a time on this machine; with "
                                    "--jobs N or --executor ray every cell starts its own server")
    entries, skipped = cells(args)
    rows, not_loaded = evaluate(entries, sweep(args.scale == "smoke"), ex,
                                batch=0 if args.no_batch else args.instances, sim=args.sim)
    report = write_report(rows, protocol.output_root(args), args.scale == "smoke",
                          skipped + not_loaded)
    print(f"fall-probability: wrote {report}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
