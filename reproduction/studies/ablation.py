"""One change at a time: why does an algorithm fail (or work) on a task? (issue 14, item 3)

    python -m reproduction ablation ddpg-biped            # make ablation-ddpg (paper scale, 3 seeds)
    python -m reproduction ablation sac-biped --seeds 1,2,3,4,5
    python -m reproduction ablation ddpg-biped --scale smoke --variants table1,gamma-0.99

A study starts from one hyperparameter file (the paper's values for DDPG: Table 1) and changes
one value per variant (or a named pair) toward what works elsewhere. Every variant is a copy of
the file with the change and its reason written into the value's `source`, in its own directory
`<root>/ablation/<study>/<variant>/hyperparams/`, trained by the same pipeline as the figures
(`client.train --hyperparams DIR`; runs reused, resumed, set aside when stale), then judged two
ways:
- in training: how many of each run's last 20 episodes ran the full episode (3 s on the biped);
  a run *stays up* when at least 18 do;
- the saturation diagnosis: the final policy acting deterministically on the training ball
  (one episode): how long it stands and the fraction of steps its action sits within 5 % of a
  bound (DDPG's collapse pins the waist at ±3 rad/s, docs/results.md).
Writes `<root>/ablation-<study>.md` and `.csv`. A variant that names a value the file cannot
take fails before any run starts.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from client.rollout import episode_seed, run_episode
from client.run_dir import load_agent
from client.tasks import TASKS

from ..core import runs, variants
from ..execute import pipeline
from ..execute.jobs import take_back_sigint
from ..report import stats
from ..report.tables import markdown_table
from . import extensions, protocol

SATURATED = 0.95     # |a| within 5 % of the bound counts as pinned there
PROBE_EPISODE = 10_000   # the probe's reset seed: episode_seed(run seed, this), unseen in training


@dataclass(frozen=True)
class Variant:
    name: str
    change: dict            # parameter -> value; {} = the file as shipped
    why: str
    env: tuple[str, ...] = ()   # env options of the runs (client.train --env-option KEY=VALUE)


@dataclass(frozen=True)
class Study:
    task: str
    algo: str
    seeds: tuple[int, ...]
    variants: tuple[Variant, ...] = field(default_factory=tuple)


SAC_VALUES = {"lr_actor": 3.0e-4, "lr_critic": 3.0e-4, "gamma": 0.99, "tau": 0.005,
              "batch_size": 256, "buffer_size": 1000000, "learn_start": 100, "noise_sigma": 0.1}

STUDIES = {
    # DDPG from Table 1, one change at a time toward what works for TD3/SAC/SB3 (issue 14).
    "ddpg-biped": Study("biped", "ddpg", (1, 2, 3), (
        Variant("table1", {}, "Table 1 as printed (the baseline)"),
        Variant("gamma-0.99", {"gamma": 0.99},
                "a 1 s look-ahead (falls are decided 50-150 steps after the action); TD3/SAC/SB3 use 0.99"),
        Variant("batch-256", {"batch_size": 256}, "Table 1's batch of 8 is a noisy gradient; SAC/TD3 use 256"),
        Variant("noise-0.1", {"noise_sigma": 0.1},
                "behaviour noise of 0.1 action units, TD3's and SB3's example, instead of 1.0"),
        Variant("learn-start-100", {"learn_start": 100},
                "learn from the 100th transition (SB3) instead of once the 5000-transition buffer is full"),
        Variant("critic-l2", {"critic_l2": 0.01}, "critic weight decay 1e-2, as Lillicrap et al. 2016"),
        Variant("target-smoothing", {"target_smoothing": 0.2},
                "TD3's target policy smoothing, sigma 0.2 clipped at 0.4 (Fujimoto et al. 2018)"),
        Variant("saturation-penalty", {"preactivation_penalty": 1.0},
                "a penalty on the actor's pre-activation (keeps tanh off its flat ends; docs/results.md)"),
        Variant("gamma-0.99+batch-256", {"gamma": 0.99, "batch_size": 256},
                "the two changes that bring DDPG closest to SAC's defaults"),
        # every value SAC learns with (hyperparams/biped/sac.yaml) that DDPG has, the network
        # sizes aside: what is left between the two is the deterministic actor and its noise
        Variant("sac-values", SAC_VALUES, "SAC's values where DDPG has them (lr, gamma, tau, "
                "batch, buffer, learning start; noise 0.1)"),
        Variant("sac-values+saturation-penalty", {**SAC_VALUES, "preactivation_penalty": 1.0},
                "SAC's values and the penalty on the actor's pre-activation"),
    )),
    # SAC on the biped: the SAC paper's values (raw reward), then one change at a time; the
    # shipped file (hyperparams/biped/sac.yaml) is the change that worked: rewards x0.1.
    "sac-biped": Study("biped", "sac", (1, 2), (
        Variant("shipped", {}, "hyperparams/biped/sac.yaml as shipped (rewards x0.1)"),
        Variant("sac-paper", {"reward_scale": 1.0},
                "the SAC paper's and Stable-Baselines3's raw reward"),
        Variant("sac-paper+raw-obs", {"reward_scale": 1.0, "obs_scale": [1.0, 1.0, 1.0, 1.0]},
                "raw reward and no observation scaling, as Stable-Baselines3 ran it"),
        Variant("sac-paper+gamma-0.95", {"reward_scale": 1.0, "gamma": 0.95},
                "raw reward, a 0.2 s horizon: less bootstrapped value to fit"),
        Variant("sac-paper+target-entropy-0", {"reward_scale": 1.0, "target_entropy": 0.0},
                "raw reward, a wider policy: more exploration"),
        Variant("sac-paper+alpha-0.1", {"reward_scale": 1.0, "alpha_init": 0.1},
                "raw reward, a tenth of the initial entropy weight"),
        Variant("sac-paper+cm", {"reward_scale": 1.0},
                "raw reward, Eq. (24) read in centimetres (docs/decisions.md, Rewards and units)",
                ("zmp_unit=cm",)),
        Variant("reward-0.03", {"reward_scale": 0.03}, "rewards x0.03: Q of O(30)"),
        Variant("gamma-0.95", {"gamma": 0.95}, "rewards x0.1 and a 0.2 s horizon"),
        # trained on impacts drawn uniformly over the fall-probability sweep's range (its grid
        # points themselves are almost surely never drawn: the sweep stays unseen)
        Variant("random-impacts", {}, "the ball's mass and release angle drawn per episode",
                ("ball_mass_range=[3.2, 4.7]", "release_angle_range=[0.0, 30.0]")),
    )),
}


def variant_dir(root: Path, study: str, variant: Variant | str) -> Path:
    """Where a variant of a study keeps its hyperparameters and (per scale) its runs."""
    return Path(root) / "ablation" / study / (variant if isinstance(variant, str) else variant.name)


def variant_runs_root(root: Path, study: str, variant: Variant | str, scale: str) -> Path:
    """The tree holding a variant's runs (``<it>/runs/<task>/<algo>/seed<N>``) at a scale."""
    return runs.scale_root(scale, variant_dir(root, study, variant))


def write_hyperparams(root: Path, study_name: str, variant: Variant) -> Path:
    """The variant's hyperparameter directory: the shipped file with the change, sourced."""
    study = STUDIES[study_name]
    family = TASKS[study.task].family.name
    known = variants.shipped(family, study.algo)["params"]
    for key in variant.change:
        if not variants.takes(study.algo, key, known):
            raise ValueError(f"ablation {study_name}/{variant.name}: {study.algo} has no value "
                             f"{key!r}; it takes {', '.join(variants.allowed(study.algo, known))}")
    source = f"assumption: ablation {study_name}/{variant.name}: {variant.why}"
    return variants.write(variant_dir(root, study_name, variant) / "hyperparams", family,
                          study.algo, {k: (v, source) for k, v in variant.change.items()})


def variant_specs(root: Path, study_name: str, variant: Variant, scale: str,
                  seeds: tuple[int, ...]) -> list[runs.RunSpec]:
    study = STUDIES[study_name]
    hp_dir = str(write_hyperparams(root, study_name, variant))
    episodes, steps = runs.budget(scale, study.task, study.algo, hp_dir)
    return [runs.RunSpec(study.task, study.algo, s, episodes, steps, hp_dir, variant.env) for s in seeds]


def probe(env, run_directory: Path, seed: int) -> dict:
    """The final policy, deterministic, one episode: steps stood and time at a bound."""
    agent = load_agent(run_directory, env)
    try:
        actions: list[np.ndarray] = []

        def policy(obs, info):
            a = agent.act(obs, explore=False)
            actions.append(np.asarray(a, float))
            return a

        ep = run_episode(env, policy, seed=episode_seed(seed, PROBE_EPISODE))
        a = np.abs(np.array(actions)) / np.maximum(np.abs(env.action_space.high), 1e-9)
        return {"probe_steps": ep.steps, "probe_saturated": float(np.mean(a >= SATURATED)),
                "probe_mean_action": float(np.mean(np.array(actions)))}
    finally:
        agent.close()


def evaluate(root: Path, study_name: str, variants: list[Variant], scale: str,
             seeds: tuple[int, ...], sim: str | None = None) -> pd.DataFrame:
    study = STUDIES[study_name]
    env = TASKS[study.task].make_env(sim=sim)
    rows = []
    try:
        for v in variants:
            vroot = variant_runs_root(root, study_name, v, scale)
            specs = variant_specs(root, study_name, v, scale, seeds)
            try:
                df = runs.load_episodes(vroot, specs)
            except FileNotFoundError:       # no finished run of this variant yet
                continue
            for r in extensions.run_rows(df).to_dict("records"):
                r.update(variant=v.name, change=_change_text(v))
                r.update(probe(env, runs.run_dir(vroot, r["task"], r["algorithm"], r["seed"]),
                               r["seed"]))
                rows.append(r)
    finally:
        env.close()
    return pd.DataFrame(rows)


def _change_text(v: Variant) -> str:
    return ", ".join([f"{k} = {val}" for k, val in v.change.items()]
                     + [f"env {option}" for option in v.env]) or "none"


def method_lines() -> list[str]:
    """What the table's columns mean."""
    return [f"Final score: mean of a run's last {stats.FINAL_FRACTION:.0%} of episodes (at least "
            "one), IQM over runs "
            f"[95 % bootstrap CI]. Stays up: ≥ {extensions.STAND_MIN} of the last "
            f"{extensions.LAST_STAND} episodes ran the full length. Probe: the final policy without "
            f"exploration on the training ball, one episode: steps stood, the fraction of its "
            f"steps with the action within {100 * (1 - SATURATED):.0f} % of a bound (saturated), "
            "and its mean action (rad/s: at a bound of the waist's velocity when it is pinned there, "
            "near zero when it alternates between them)."]


def table_lines(table: pd.DataFrame) -> list[str]:
    """One row per variant, from the per-run table ``evaluate`` makes (or its CSV, read back)."""
    cells = []
    for name, t in table.groupby("variant", sort=False):
        t = t.sort_values("seed")
        s = stats.summarize(t["final_score"].to_numpy())
        cells.append([name, t["change"].iloc[0], f"{int(t['stays_up'].sum())} of {len(t)}",
                      s.format(), ", ".join(map(str, t["full_length_last"])),
                      ", ".join(str(int(x)) for x in t["probe_steps"]),
                      ", ".join(f"{x:.2f}" for x in t["probe_saturated"]),
                      ", ".join(f"{x:+.2f}" for x in t["probe_mean_action"])])
    return markdown_table(["variant", "change", "runs that stay up", "final score",
                           "full-length of last 20, per run", "probe: steps, per run",
                           "probe: saturated, per run", "probe: mean action, per run"],
                          cells)


def docs_lines(source: Path, study: str) -> list[str]:
    """The ablation's table from ``ablation-<study>.csv`` under ``source`` (a results root or
    the ledger), and how many of its runs that holds (docs block ``ablation study=...``)."""
    path = source / f"ablation-{study}.csv"
    if not path.exists():
        return [f"(no ablation {study} in the ledger yet: `python -m reproduction ablation "
                f"{study}`, then `make publish`)"]
    table = pd.read_csv(path)
    total = len(STUDIES[study].variants) * len(STUDIES[study].seeds)
    return [f"{len(table)} of the study's {total} runs (seeds "
            f"{', '.join(map(str, sorted(set(table['seed']))))}). " + method_lines()[0], "",
            *table_lines(table)]


def report(study_name: str, table: pd.DataFrame, out: Path, header: list[str]) -> Path:
    study = STUDIES[study_name]
    md = [f"# Ablation {study_name}: {study.algo} on {study.task}, one change at a time", ""]
    md += [f"- {h}" for h in header]
    md += ["", *method_lines(), "", *table_lines(table)]
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"ablation-{study_name}.md"
    path.write_text("\n".join(md) + "\n")
    table.to_csv(path.with_suffix(".csv"), index=False)
    return path


def main(argv: list[str] | None = None) -> int:
    take_back_sigint()
    p = protocol.parser("ablation", __doc__, source=False,
                        jobs_help="runs at a time (JOBS; default: the cores)")
    p.add_argument("study", choices=sorted(STUDIES))
    p.add_argument("--variants", default=None, help="only these variants (comma-separated)")
    p.add_argument("--seeds", default=None, help="seeds (comma-separated; default the study's)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--no-run", action="store_true",
                   help="report from the runs already on disk (the finished ones)")
    args = p.parse_args(argv)
    study = STUDIES[args.study]
    names = [v.name for v in study.variants]
    wanted = args.variants.split(",") if args.variants else names
    unknown = [w for w in wanted if w not in names]
    if unknown:
        print(f"unknown variant(s) {', '.join(unknown)} of {args.study}; choose from "
              f"{', '.join(names)}", file=sys.stderr)
        return 2
    variants = [v for v in study.variants if v.name in wanted]
    seeds = tuple(int(s) for s in args.seeds.split(",")) if args.seeds else study.seeds
    if args.scale == "smoke":
        seeds = seeds[:1]
    try:
        plans = [(v, variant_specs(args.out, args.study, v, args.scale, seeds)) for v in variants]
    except ValueError as exc:               # a value the file cannot take: before any run
        print(str(exc), file=sys.stderr)
        return 2
    t0 = time.monotonic()
    print(f"ablation {args.study}: {len(variants)} variants × {len(seeds)} seeds = "
          f"{len(variants) * len(seeds)} runs", flush=True)
    batches = [(variant_runs_root(args.out, args.study, v, args.scale), specs)
               for v, specs in ([] if args.no_run else plans)]
    code = pipeline.run_roots(batches, jobs=args.jobs, progress=not args.no_progress,
                              executor=args.executor)
    if code:
        return code
    table = evaluate(args.out, args.study, variants, args.scale, seeds)
    header = [f"scale: {args.scale}; seeds {', '.join(map(str, seeds))}; "
              f"runs under `{Path(args.out) / 'ablation' / args.study}`",
              f"wall time of this command: {time.monotonic() - t0:.0f} s",
              f"complete runs: {len(table)} of {len(variants) * len(seeds)}"
              + ("" if len(table) == len(variants) * len(seeds) else
                 " (a variant's row counts only its finished runs; run the same command to "
                 "finish the others)")]
    if args.scale == "smoke":
        header.append("**SCALE=smoke**: runs this short only exercise the path")
    path = report(args.study, table, runs.scale_root(args.scale, args.out), header)
    print(f"ablation report: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
