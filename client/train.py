"""The training loop of Algorithm 1, for every algorithm and task.

    python -m client.train --algo ddpg --task cart-table-1 --seed 0 --out results/ddpg-1-0
    python -m client.train ... --resume            # continue from the last checkpoint

for ep = 1..EPISODE: reset (task's initial angle), then for t = 1..STEP: act, step, accumulate the
reward, learn (when and how is the algorithm's own schedule, inside `agent.observe`).

Output in --out DIR: the run-directory format of `client.run_dir` (episodes.csv, run.json, an
atomic checkpoint after every episode; `--resume` continues from it). Exit codes: 0 complete,
2 usage (also: the sim server refused our CURVE keys, or wants some), 3 the sim server died
(checkpoint resumable), 130 interrupted (SIGINT/SIGTERM; checkpoint resumable).

Seeds: the agent (numpy RNG, TF graph seed) uses --seed; episode k resets the env with a seed
derived from (--seed, k), so a resumed run sees the same initial angles.
Threads: TF sessions use 1 thread; set DRL_TF_THREADS=N to change (client/algorithms/common.py).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from . import run_dir as rd
from .algorithms import ALGORITHM_NAMES
from .hparams import load as load_hparams
from .rollout import episode_seed, run_episode
from .tasks import TASKS


# ----------------------------------------------------------------------------- CLI

def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="drl-train", description=__doc__.split("\n\n")[0],
        epilog="exit codes: 0 complete, 2 usage or keys refused, 3 the sim server died (resumable), 130 interrupted "
               "by SIGINT/SIGTERM (resumable). Environment: DRL_TF_THREADS=N TensorFlow threads per "
               "session (default 1); DRL_HYPERPARAMS_DIR another hyperparams/ directory.")
    p.add_argument("--algo", required=True, choices=ALGORITHM_NAMES)
    p.add_argument("--task", required=True, choices=sorted(TASKS))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, help="default: run.episodes of the hyperparameter file")
    p.add_argument("--max-episode-steps", type=int,
                   help="default: run.max_episode_steps of the hyperparameter file")
    p.add_argument("--sim", metavar="tcp://HOST:PORT", help="a running sim server (default: start one)")
    p.add_argument("--sim-keys", metavar="DIR",
                   help="CURVE keys for a --sim server run with --curve: DIR holds server.key and "
                        "client.key_secret (from 'sim-server keygen')")
    p.add_argument("--engine", default="pybullet", choices=("pybullet", "reference", "mujoco"),
                   help="engine of the embedded server (ignored with --sim)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--hyperparams", default=None, metavar="DIR",
                   help="hyperparameter directory (<DIR>/<family>/<algo>.yaml; default "
                        "$DRL_HYPERPARAMS_DIR, else hyperparams/): ablations and other readings")
    p.add_argument("--resume", action="store_true", help="continue from the last checkpoint in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--env-option", action="append", default=[], metavar="KEY=VALUE",
                   help="a keyword of the task's env, e.g. zmp_unit=cm (the centimetre reading of "
                        "Eq. (24)); repeatable; recorded in run.json")
    return p.parse_args(argv)


def env_options(pairs: list[str]) -> dict[str, Any]:
    """``["zmp_unit=cm", "ball_mass=4"]`` -> ``{"zmp_unit": "cm", "ball_mass": 4}`` (JSON values
    where they parse, else strings)."""
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"drl-train: --env-option wants KEY=VALUE, got {pair!r}")
        try:
            out[key] = json.loads(value)
        except ValueError:
            out[key] = value
    return out


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from .transport import Remote, load_client_keys
    sim: Any = args.sim
    if args.sim_keys is not None:
        if args.sim is None:
            print("drl-train: --sim-keys needs --sim (an embedded server listens on loopback "
                  "and needs no keys)", file=sys.stderr)
            return rd.EXIT_USAGE
        try:
            load_client_keys(args.sim_keys)
        except ValueError as exc:
            print(f"drl-train: {exc}", file=sys.stderr)
            return rd.EXIT_USAGE
        sim = Remote(args.sim, args.sim_keys)
    task = TASKS[args.task]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        writer_lock = rd.hold_writer_lock(out)
    except rd.RunBusy as exc:
        print(f"drl-train: {exc}", file=sys.stderr)
        return rd.EXIT_USAGE
    with writer_lock:
        return _train(args, sim, task, out, sys.argv[1:] if argv is None else argv)


def _train(args: argparse.Namespace, sim: Any, task: Any, out: Path, argv: list[str]) -> int:
    from .transport import SimServerError, SimServerRefused
    json_path = out / rd.MANIFEST

    hp = load_hparams(task.family.name, args.algo, args.hyperparams)
    manifest_hp = hp.manifest()
    episodes = args.episodes if args.episodes is not None else int(hp.run["episodes"])
    max_steps = args.max_episode_steps if args.max_episode_steps is not None \
        else int(hp.run["max_episode_steps"])
    if args.episodes is not None:
        manifest_hp["run"]["episodes"] = {"value": episodes, "source": "command line --episodes"}
    if args.max_episode_steps is not None:
        manifest_hp["run"]["max_episode_steps"] = {"value": max_steps,
                                                   "source": "command line --max-episode-steps"}

    ckpt = rd.read_checkpoint(out) if args.resume else None
    if not args.resume and rd.has_episodes(out):
        print(f"drl-train: {out / rd.EPISODES} already has episodes; use --resume or a new --out",
              file=sys.stderr)
        return rd.EXIT_USAGE
    if ckpt is None:
        rd.clear_checkpoints(out)
        ckpt = {"episodes_done": 0, "running_score": None, "wall_time_s": 0.0, "sim_time_s": 0.0,
                "total_steps": 0}
    rd.truncate_csv(out, ckpt["episodes_done"])

    run = {"algorithm": args.algo, "task": args.task, "task_family": task.family.name,
           "seed": args.seed, "episodes": episodes, "max_episode_steps": max_steps,
           "hyperparameters": manifest_hp, "hyperparameter_file": hp.path,
           "engine": None, "server_address": args.sim, "env_options": env_options(args.env_option),
           "tf_threads": int(os.environ.get("DRL_TF_THREADS", "1")),
           "versions": rd.versions(), "git_commit": rd.git_commit(),
           "argv": argv,
           "status": "running", "episodes_done": ckpt["episodes_done"],
           "total_wall_time_s": ckpt["wall_time_s"], "message": None}
    previous = rd.read_manifest(out)
    if previous is not None:               # keep the history of earlier sessions of this run
        run["resumed_from"] = previous.get("status")
    rd.write_json(json_path, run)

    env = agent = None
    code, state = rd.EXIT_OK, dict(ckpt)
    with rd.StopSignals() as stops:
        try:
            env = task.make_env(sim=sim, engine=args.engine, max_episode_steps=max_steps,
                                **run["env_options"])
            run.update(engine=env.engine, server_address=env.address, spaces=rd.env_spaces(env),
                       scene_parameters=env.params)
            from .algorithms import make_agent
            spaces = run["spaces"]
            agent = make_agent(args.algo, spaces["observation_dim"], len(spaces["action_low"]),
                               env.action_space.low, env.action_space.high, hp.params, args.seed,
                               scene=env.params)
            if state["episodes_done"] > 0:
                agent.restore(out / rd.CHECKPOINT / "agent")
            state = train_loop(env, agent, args.seed, episodes, state, out, stops,
                               progress=not args.no_progress)
            run["status"] = "complete"
        except SimServerRefused as e:  # keys missing or wrong: retrying will not help
            code, run["status"], run["message"] = rd.EXIT_USAGE, "failed", str(e)
        except SimServerError as e:
            code, run["status"] = rd.EXIT_SERVER_DIED, "server-died"
            run["message"] = f"sim server died or stopped answering: {e}"
        except (rd.Interrupted, KeyboardInterrupt) as e:
            code, run["status"] = rd.EXIT_INTERRUPTED, "interrupted"
            run["message"] = f"interrupted ({e or 'SIGINT'}); resume with --resume"
        except Exception as e:
            if env is not None and not env.connection.alive():
                code, run["status"] = rd.EXIT_SERVER_DIED, "server-died"
                run["message"] = f"sim server process exited: {type(e).__name__}: {e}"
            else:
                run["status"], run["message"] = "failed", f"{type(e).__name__}: {e}"
                _finish(run, state, out, agent, env)
                raise
        _finish(run, state, out, agent, env)
    if code != rd.EXIT_OK:
        print(f"drl-train: {run['status']}: {run['message']} "
              f"(checkpoint after episode {run['episodes_done']} in {out})", file=sys.stderr)
    return code


def _finish(run: dict, state: dict, out: Path, agent: Any, env: Any) -> None:
    last = rd.read_checkpoint(out) or state
    run["episodes_done"] = last["episodes_done"]
    run["total_wall_time_s"] = last["wall_time_s"]
    run["total_steps"] = last["total_steps"]
    rd.write_json(out / rd.MANIFEST, run)
    for closer in (getattr(agent, "close", None), getattr(env, "close", None)):
        try:
            if closer is not None:
                closer()
        except Exception:
            pass


# ----------------------------------------------------------------------------- Algorithm 1

def train_loop(env: Any, agent: Any, seed: int, episodes: int, state: dict, out: Path,
               stops: rd.StopSignals, progress: bool = True) -> dict:
    """Episodes state['episodes_done']+1 .. episodes; a checkpoint after each. Returns the state."""
    from tqdm import tqdm

    def learn(obs, action, reward, next_obs, terminated, truncated, info):
        agent.observe(obs, action, reward, next_obs, terminated, truncated)   # learn

    def policy(obs, info):
        return agent.act(obs)                                     # current policy

    start_wall = time.perf_counter() - state["wall_time_s"]   # cumulative over resumes
    session_start, session_steps = time.perf_counter(), 0
    bar = tqdm(total=episodes, initial=state["episodes_done"], file=sys.stderr,
               disable=not progress, unit="ep", dynamic_ncols=True)
    with open(out / rd.EPISODES, "a", newline="") as f:
        writer = csv.writer(f)
        for ep in range(state["episodes_done"] + 1, episodes + 1):
            # reset with the task's initial angle; act, step, add r_t to the score, learn
            episode = run_episode(env, policy, seed=episode_seed(seed, ep), on_step=learn)
            agent.end_episode()
            steps = episode.steps
            sim_time = float(episode.info.get("sim_time", steps * 0.01))
            state = {"episodes_done": ep,
                     "running_score": rd.running_score(state["running_score"], episode.score),
                     "wall_time_s": time.perf_counter() - start_wall,
                     "sim_time_s": state["sim_time_s"] + sim_time,
                     "total_steps": state["total_steps"] + steps}
            with stops.deferred():
                writer.writerow(rd.csv_row(state, ep, steps, episode.score))
                f.flush()
                rd.write_checkpoint(out, agent, state)
            session_steps += steps
            bar.update(1)
            bar.set_postfix(score=f"{episode.score:.1f}", running=f"{state['running_score']:.1f}",
                            steps_s=f"{session_steps / (time.perf_counter() - session_start):.0f}")
    bar.close()
    return state


if __name__ == "__main__":
    sys.exit(main())
