"""The training loop of Algorithm 1, for every algorithm and task.

    python -m client.train --algo ddpg --task cart-table-1 --seed 0 --out results/ddpg-1-0
    python -m client.train ... --resume            # continue from the last checkpoint

for ep = 1..EPISODE: reset (task's initial angle), then for t = 1..STEP: act, step, accumulate the
reward, learn (when and how is the algorithm's own schedule, inside `agent.observe`).

Output in --out DIR:
- `episodes.csv`: episode,steps,score,running_score,wall_time_s,sim_time_s; one row per episode,
  flushed; running score = 0.95 previous + 0.05 score (first = score), Section 4.2; wall and sim
  times cumulative (over resumes too).
- `run.json`: algorithm, task, seed, hyperparameters with sources, engine, server address,
  package versions, git commit, status (running|complete|interrupted|server-died), wall time.
- `checkpoint` -> `checkpoint-NNNNNN/`: agent state (networks, optimiser slots, buffers, noise,
  RNG) and loop state, written at every episode end to a new directory, then swapped in with an
  atomic symlink replace. `--resume` truncates the CSV to the checkpoint's row count.

Exit codes: 0 complete, 2 usage, 3 the sim server died (checkpoint resumable), 130 interrupted
(SIGINT/SIGTERM; checkpoint resumable).

Seeds: the agent (numpy RNG, TF graph seed) uses --seed; episode k resets the env with a seed
derived from (--seed, k), so a resumed run sees the same initial angles.
Threads: TF sessions use 1 thread; set DRL_TF_THREADS=N to change (client/algorithms/common.py).
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .hparams import load as load_hparams

CSV_COLUMNS = ["episode", "steps", "score", "running_score", "wall_time_s", "sim_time_s"]
RUNNING_DECAY = 0.95                       # Section 4.2: 0.95 old + 0.05 new
EXIT_OK, EXIT_USAGE, EXIT_SERVER_DIED, EXIT_INTERRUPTED = 0, 2, 3, 130


# ----------------------------------------------------------------------------- task table

def _cart_table(task: int) -> Callable[..., Any]:
    def make(address: str, engine: str, max_episode_steps: int):
        from .envs.cart_table import CartTableEnv
        return CartTableEnv(task=task, address=address, engine=engine,
                            max_episode_steps=max_episode_steps)
    return make


def _biped(address: str, engine: str, max_episode_steps: int):
    from .envs.biped import BipedEnv      # lazily: the biped scene may not be installed
    return BipedEnv(address=address, engine=engine, max_episode_steps=max_episode_steps)


@dataclass(frozen=True)
class Task:
    family: str                            # hyperparams/<family>/
    scene: str                             # the sim server's scene
    make_env: Callable[..., Any]           # (address, engine, max_episode_steps) -> env


TASKS: dict[str, Task] = {
    "cart-table-1": Task("cart_table", "cart_table", _cart_table(1)),   # θ0 = 1° (Section 4.1)
    "cart-table-2": Task("cart_table", "cart_table", _cart_table(2)),   # θ0 ~ U(-0.5°, 0.5°)
    "biped": Task("biped", "biped", _biped),
}
ALGOS = ("pg", "ac_mc", "ac_td", "ppo", "ddpg", "mbmpc")


def episode_seed(run_seed: int, episode: int) -> int:
    """The env reset seed of `episode` (1-based), a pure function of the run seed."""
    return int(np.random.SeedSequence([int(run_seed), int(episode)]).generate_state(1)[0])


# ----------------------------------------------------------------------------- bookkeeping

class Interrupted(Exception):
    """SIGTERM (or SIGINT) asked for a clean stop."""


_pending_signal: list[int] = []     # a signal that arrived while an episode was being recorded
_recording = False


def _on_signal(signum, frame):
    if _recording:                  # the CSV row and its checkpoint go together: stop just after
        _pending_signal.append(signum)
        return
    raise Interrupted(signal.Signals(signum).name)


@contextlib.contextmanager
def _episode_record():
    """Write an episode's CSV row and checkpoint as one unit that SIGTERM/SIGINT cannot split.

    Without it a signal between the row and the checkpoint leaves a row that no checkpoint covers
    (harmless for --resume, which truncates the CSV, but a run.json behind its own CSV)."""
    global _recording
    _recording = True
    try:
        yield
    finally:
        _recording = False
    if _pending_signal:
        raise Interrupted(signal.Signals(_pending_signal.pop()).name)


def _git_commit() -> str | None:
    try:
        root = Path(__file__).resolve().parents[1]
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return (commit + ("+dirty" if dirty else "")) or None
    except Exception:
        return None


def _versions() -> dict[str, str]:
    from importlib import metadata
    out = {"python": platform.python_version()}
    for pkg in ("numpy", "tensorflow-cpu", "tensorflow", "gymnasium", "pyzmq", "cbor2", "pybullet"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


def _write_json(path: Path, obj: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=str) + "\n")
    os.replace(tmp, path)


def _truncate_csv(path: Path, rows: int) -> None:
    """Keep the header and the first `rows` data rows (those the checkpoint covers)."""
    lines = path.read_text().splitlines(keepends=True) if path.exists() else []
    keep = [",".join(CSV_COLUMNS) + "\n"] + lines[1:1 + rows]
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(keep))
    os.replace(tmp, path)


def write_checkpoint(out: Path, agent, loop_state: dict) -> None:
    """New directory checkpoint-NNNNNN, then an atomic swap of the `checkpoint` symlink."""
    name = f"checkpoint-{loop_state['episodes_done']:06d}"
    tmp = out / (name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    agent.save(tmp / "agent")
    _write_json(tmp / "loop.json", loop_state)
    final = out / name
    shutil.rmtree(final, ignore_errors=True)
    os.rename(tmp, final)
    link_tmp = out / "checkpoint.lnk"
    if link_tmp.is_symlink() or link_tmp.exists():
        link_tmp.unlink()
    os.symlink(name, link_tmp)
    os.replace(link_tmp, out / "checkpoint")
    for old in out.glob("checkpoint-*"):
        if old.name != name:
            shutil.rmtree(old, ignore_errors=True)


def read_checkpoint(out: Path) -> dict | None:
    link = out / "checkpoint"
    if not (link.exists() and (link / "loop.json").exists()):
        return None
    return json.loads((link / "loop.json").read_text())


# ----------------------------------------------------------------------------- CLI

def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="drl-train", description=__doc__.split("\n\n")[0],
        epilog="exit codes: 0 complete, 2 usage, 3 the sim server died (resumable), 130 interrupted "
               "by SIGINT/SIGTERM (resumable). Environment: DRL_TF_THREADS=N TensorFlow threads per "
               "session (default 1); DRL_HYPERPARAMS_DIR another hyperparams/ directory.")
    p.add_argument("--algo", required=True, choices=ALGOS)
    p.add_argument("--task", required=True, choices=sorted(TASKS))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, help="default: run.episodes of the hyperparameter file")
    p.add_argument("--max-episode-steps", type=int,
                   help="default: run.max_episode_steps of the hyperparameter file")
    p.add_argument("--sim", metavar="tcp://HOST:PORT", help="a running sim server (default: start one)")
    p.add_argument("--engine", default="pybullet", choices=("pybullet", "reference"),
                   help="engine of the embedded server (ignored with --sim)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--resume", action="store_true", help="continue from the last checkpoint in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    task = TASKS[args.task]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = out / "episodes.csv", out / "run.json"

    hp = load_hparams(task.family, args.algo)
    manifest_hp = hp.manifest()
    episodes = args.episodes if args.episodes is not None else int(hp.run["episodes"])
    max_steps = args.max_episode_steps if args.max_episode_steps is not None \
        else int(hp.run["max_episode_steps"])
    if args.episodes is not None:
        manifest_hp["run"]["episodes"] = {"value": episodes, "source": "command line --episodes"}
    if args.max_episode_steps is not None:
        manifest_hp["run"]["max_episode_steps"] = {"value": max_steps,
                                                   "source": "command line --max-episode-steps"}

    ckpt = read_checkpoint(out) if args.resume else None
    if not args.resume and csv_path.exists() and len(csv_path.read_text().splitlines()) > 1:
        print(f"drl-train: {csv_path} already has episodes; use --resume or a new --out",
              file=sys.stderr)
        return EXIT_USAGE
    if ckpt is None:
        for old in out.glob("checkpoint*"):
            (old.unlink() if old.is_symlink() or old.is_file() else shutil.rmtree(old, ignore_errors=True))
        ckpt = {"episodes_done": 0, "running_score": None, "wall_time_s": 0.0, "sim_time_s": 0.0,
                "total_steps": 0}
    _truncate_csv(csv_path, ckpt["episodes_done"])

    run = {"algorithm": args.algo, "task": args.task, "task_family": task.family, "seed": args.seed,
           "episodes": episodes, "max_episode_steps": max_steps, "hyperparameters": manifest_hp,
           "hyperparameter_file": hp.path,
           "engine": None if args.sim else args.engine, "server_address": args.sim,
           "tf_threads": int(os.environ.get("DRL_TF_THREADS", "1")),
           "versions": _versions(), "git_commit": _git_commit(), "argv": sys.argv[1:] if argv is None else argv,
           "status": "running", "episodes_done": ckpt["episodes_done"],
           "total_wall_time_s": ckpt["wall_time_s"], "message": None}
    if json_path.exists():                 # keep the history of earlier sessions of this run
        try:
            run["resumed_from"] = json.loads(json_path.read_text()).get("status")
        except ValueError:
            pass
    _write_json(json_path, run)

    old_term = signal.signal(signal.SIGTERM, _on_signal)
    old_int = signal.signal(signal.SIGINT, _on_signal)
    _pending_signal.clear()
    server = env = agent = None
    code, state = EXIT_OK, dict(ckpt)
    try:
        from .remote_api import SimServerError
    except ImportError:                    # pragma: no cover
        SimServerError = RuntimeError      # noqa: N806
    try:
        address = args.sim
        if address is None:
            from .server_process import SimServerProcess
            server = SimServerProcess(scene=task.scene, engine=args.engine, dt=0.01)
            address = server.address
        run["server_address"] = address
        env = task.make_env(address, args.engine, max_steps)
        from .algorithms import make_agent
        agent = make_agent(args.algo, env.observation_space.shape[0], env.action_space.shape[0],
                           env.action_space.low, env.action_space.high, hp.params, args.seed)
        if state["episodes_done"] > 0:
            agent.restore(out / "checkpoint" / "agent")
        state = train_loop(env, agent, args.seed, episodes, state, out, csv_path,
                           progress=not args.no_progress)
        run["status"] = "complete"
    except SimServerError as e:
        code, run["status"] = EXIT_SERVER_DIED, "server-died"
        run["message"] = f"sim server died or stopped answering: {e}"
    except (Interrupted, KeyboardInterrupt) as e:
        code, run["status"] = EXIT_INTERRUPTED, "interrupted"
        run["message"] = f"interrupted ({e or 'SIGINT'}); resume with --resume"
    except Exception as e:
        if server is not None and not server.alive():
            code, run["status"] = EXIT_SERVER_DIED, "server-died"
            run["message"] = f"sim server process exited: {type(e).__name__}: {e}"
        else:
            run["status"], run["message"] = "failed", f"{type(e).__name__}: {e}"
            _finish(run, state, json_path, agent, env, server, (old_term, old_int))
            raise
    _finish(run, state, json_path, agent, env, server, (old_term, old_int))
    if code != EXIT_OK:
        print(f"drl-train: {run['status']}: {run['message']} "
              f"(checkpoint after episode {run['episodes_done']} in {out})", file=sys.stderr)
    return code


def _finish(run, state, json_path, agent, env, server, old_handlers) -> None:
    last = read_checkpoint(json_path.parent) or state
    run["episodes_done"] = last["episodes_done"]
    run["total_wall_time_s"] = last["wall_time_s"]
    run["total_steps"] = last["total_steps"]
    _write_json(json_path, run)
    for closer in (getattr(agent, "close", None), getattr(env, "close", None),
                   getattr(server, "close", None)):
        try:
            if closer is not None:
                closer()
        except Exception:
            pass
    signal.signal(signal.SIGTERM, old_handlers[0])
    signal.signal(signal.SIGINT, old_handlers[1])


# ----------------------------------------------------------------------------- Algorithm 1

def train_loop(env, agent, seed: int, episodes: int, state: dict, out: Path, csv_path: Path,
               progress: bool = True) -> dict:
    """Episodes state['episodes_done']+1 .. episodes; a checkpoint after each. Returns the state."""
    from tqdm import tqdm

    start_wall = time.perf_counter() - state["wall_time_s"]   # cumulative over resumes
    session_start, session_steps = time.perf_counter(), 0
    bar = tqdm(total=episodes, initial=state["episodes_done"], file=sys.stderr,
               disable=not progress, unit="ep", dynamic_ncols=True)
    with open(csv_path, "a", newline="") as f:
        writer = csv.writer(f)
        for ep in range(state["episodes_done"] + 1, episodes + 1):
            obs, info = env.reset(seed=episode_seed(seed, ep))   # task's initial angle
            score, steps, sim_time = 0.0, 0, 0.0
            while True:
                action = agent.act(obs)                           # current policy
                next_obs, reward, terminated, truncated, info = env.step(action)
                score += float(reward)                            # add r_t to the score
                steps += 1
                agent.observe(obs, action, reward, next_obs, terminated, truncated)   # learn
                obs = next_obs
                if terminated or truncated:
                    break
            agent.end_episode()
            sim_time = float(info.get("sim_time", steps * 0.01))
            running = score if state["running_score"] is None \
                else RUNNING_DECAY * state["running_score"] + (1.0 - RUNNING_DECAY) * score
            wall = time.perf_counter() - start_wall
            state = {"episodes_done": ep, "running_score": running, "wall_time_s": wall,
                     "sim_time_s": state["sim_time_s"] + sim_time,
                     "total_steps": state["total_steps"] + steps}
            with _episode_record():
                writer.writerow([ep, steps, f"{score:.6f}", f"{running:.6f}", f"{wall:.3f}",
                                 f"{state['sim_time_s']:.3f}"])
                f.flush()
                write_checkpoint(out, agent, state)
            session_steps += steps
            bar.update(1)
            bar.set_postfix(score=f"{score:.1f}", running=f"{running:.1f}",
                            steps_s=f"{session_steps / (time.perf_counter() - session_start):.0f}")
    bar.close()
    return state


if __name__ == "__main__":
    sys.exit(main())
