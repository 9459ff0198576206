"""The run-directory format: what ``client.train`` writes and everything downstream reads.

One run = one directory:
- ``episodes.csv``: ``CSV_COLUMNS``, one row per episode, flushed; running score =
  0.95 previous + 0.05 score (first = score), Section 4.2; wall and sim times cumulative (over
  resumes too).
- ``run.json`` (the manifest): algorithm, task, seed, every hyperparameter with its source, the
  env's spaces and scene parameters, engine, server address, package versions, git commit, ``status`` (running |
  complete | interrupted | server-died | failed), episodes done, wall time.
- ``checkpoint`` -> ``checkpoint-NNNNNN/``: the agent (``agent/``) and the loop state
  (``loop.json``), written at every episode end to a new directory, then swapped in by an atomic
  symlink replace; a resumed run truncates the CSV to the checkpoint's row count.
- ``.writer.lock``: held (``flock``) by the one trainer writing the run, so a second trainer on
  the same directory stops with a clear error instead of interleaving episodes with the first.
Exit codes of the trainer: ``EXIT_OK``, ``EXIT_USAGE``, ``EXIT_SERVER_DIED`` (resumable),
``EXIT_INTERRUPTED`` (SIGINT/SIGTERM; resumable).
"""
from __future__ import annotations

import contextlib
import fcntl
import json
import os
import platform
import shutil
import signal
import subprocess
from pathlib import Path
from typing import Any, Iterator

CSV_COLUMNS = ["episode", "steps", "score", "running_score", "wall_time_s", "sim_time_s"]
RUNNING_DECAY = 0.95                       # Section 4.2: 0.95 old + 0.05 new
EXIT_OK, EXIT_USAGE, EXIT_SERVER_DIED, EXIT_INTERRUPTED = 0, 2, 3, 130
MANIFEST, EPISODES, CHECKPOINT = "run.json", "episodes.csv", "checkpoint"
WRITER_LOCK = ".writer.lock"


def running_score(previous: float | None, score: float) -> float:
    """Section 4.2's running score after an episode that scored ``score``."""
    return score if previous is None else RUNNING_DECAY * previous + (1.0 - RUNNING_DECAY) * score


# ----------------------------------------------------------------------------- files

class RunBusy(RuntimeError):
    """Another live process is writing this run directory."""


def hold_writer_lock(run_dir: Path) -> Any:
    """Take the run's writer lock for as long as the returned file stays open.

    The lock is the kernel's (``flock``): it goes away with the process however it dies, so a
    killed trainer never leaves a stale lock behind."""
    fh = open(Path(run_dir) / WRITER_LOCK, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        holder = fh.read().strip() or "?"
        fh.close()
        raise RunBusy(f"another trainer (pid {holder}) is writing {run_dir}; stop it first, "
                      "or train into another --out") from None
    fh.seek(0)
    fh.truncate()
    fh.write(f"{os.getpid()}\n")
    fh.flush()
    return fh

def write_json(path: Path, obj: dict) -> None:
    """Atomically: a reader sees the old file or the new one, never half of one."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=str) + "\n")
    os.replace(tmp, path)


def read_manifest(run_dir: Path) -> dict | None:
    """run.json, or None when the run never started (or the file is unreadable)."""
    try:
        return json.loads((Path(run_dir) / MANIFEST).read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def recorded_params(manifest: dict) -> dict | None:
    """The agent's hyperparameter values as run.json recorded them (None if it has none)."""
    params = (manifest.get("hyperparameters") or {}).get("params")
    if params is None:
        return None
    return {k: (v.get("value") if isinstance(v, dict) else v) for k, v in params.items()}


def has_episodes(run_dir: Path) -> bool:
    path = Path(run_dir) / EPISODES
    return path.exists() and len(path.read_text().splitlines()) > 1


def truncate_csv(run_dir: Path, rows: int) -> None:
    """Keep the header and the first ``rows`` data rows (those the checkpoint covers)."""
    path = Path(run_dir) / EPISODES
    lines = path.read_text().splitlines(keepends=True) if path.exists() else []
    keep = [",".join(CSV_COLUMNS) + "\n"] + lines[1:1 + rows]
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(keep))
    os.replace(tmp, path)


def csv_row(state: dict, episode: int, steps: int, score: float) -> list[str]:
    return [str(episode), str(steps), f"{score:.6f}", f"{state['running_score']:.6f}",
            f"{state['wall_time_s']:.3f}", f"{state['sim_time_s']:.3f}"]


# ----------------------------------------------------------------------------- checkpoints

def write_checkpoint(run_dir: Path, agent: Any, loop_state: dict) -> None:
    """New directory checkpoint-NNNNNN, then an atomic swap of the ``checkpoint`` symlink."""
    out = Path(run_dir)
    name = f"checkpoint-{loop_state['episodes_done']:06d}"
    tmp = out / (name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    agent.save(tmp / "agent")
    write_json(tmp / "loop.json", loop_state)
    final = out / name
    shutil.rmtree(final, ignore_errors=True)
    os.rename(tmp, final)
    link_tmp = out / "checkpoint.lnk"
    if link_tmp.is_symlink() or link_tmp.exists():
        link_tmp.unlink()
    os.symlink(name, link_tmp)
    os.replace(link_tmp, out / CHECKPOINT)
    for old in out.glob("checkpoint-*"):
        if old.name != name:
            shutil.rmtree(old, ignore_errors=True)


def read_checkpoint(run_dir: Path) -> dict | None:
    """The loop state of the last checkpoint, or None without one."""
    link = Path(run_dir) / CHECKPOINT
    if not (link.exists() and (link / "loop.json").exists()):
        return None
    return json.loads((link / "loop.json").read_text())


def clear_checkpoints(run_dir: Path) -> None:
    for old in Path(run_dir).glob("checkpoint*"):
        (old.unlink() if old.is_symlink() or old.is_file() else shutil.rmtree(old, ignore_errors=True))


def load_agent(run_dir: Path, env: Any = None) -> Any:
    """The agent of a run directory at its last checkpoint, rebuilt from what run.json recorded
    (algorithm, hyperparameter values, the env's spaces, seed), not from today's YAML files.
    Runs made before run.json recorded the spaces need ``env`` for them."""
    from .algorithms import make_agent

    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    if manifest is None:
        raise FileNotFoundError(f"{run_dir}: no readable {MANIFEST}: not a run directory")
    if read_checkpoint(run_dir) is None:
        raise FileNotFoundError(f"{run_dir}: no checkpoint (the run never finished an episode)")
    spaces = manifest.get("spaces")
    if spaces is None:
        if env is None:
            raise ValueError(f"{run_dir}: run.json records no spaces; pass the env")
        spaces = env_spaces(env)
    agent = make_agent(manifest["algorithm"], spaces["observation_dim"], len(spaces["action_low"]),
                       spaces["action_low"], spaces["action_high"], recorded_params(manifest),
                       int(manifest.get("seed", 0)),
                       scene=manifest.get("scene_parameters") or getattr(env, "params", None))
    agent.restore(run_dir / CHECKPOINT / "agent")
    return agent


def env_spaces(env: Any) -> dict:
    """What an agent's constructor needs of an env, as plain values for run.json."""
    return {"observation_dim": int(env.observation_space.shape[0]),
            "action_low": [float(v) for v in env.action_space.low],
            "action_high": [float(v) for v in env.action_space.high]}


# ----------------------------------------------------------------------------- provenance

def git_commit() -> str | None:
    try:
        root = Path(__file__).resolve().parents[1]
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return (commit + ("+dirty" if dirty else "")) or None
    except Exception:
        return None


def versions() -> dict[str, str]:
    from importlib import metadata
    out = {"python": platform.python_version()}
    for pkg in ("numpy", "tensorflow-cpu", "tensorflow", "gymnasium", "pyzmq", "cbor2", "pybullet"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


# ----------------------------------------------------------------------------- clean stops

class Interrupted(Exception):
    """SIGTERM (or SIGINT) asked for a clean stop."""


class StopSignals:
    """While active, SIGTERM and SIGINT raise :class:`Interrupted`, except inside
    :meth:`deferred`, where they wait until the block is done: an episode's CSV row and its
    checkpoint are written as one unit a signal cannot split (else run.json could end one episode
    behind its own CSV)."""

    def __init__(self) -> None:
        self._pending: list[int] = []
        self._deferring = False
        self._previous: tuple[Any, Any] | None = None

    def _on_signal(self, signum: int, frame: Any) -> None:
        if self._deferring:
            self._pending.append(signum)
            return
        raise Interrupted(signal.Signals(signum).name)

    def __enter__(self) -> "StopSignals":
        self._previous = (signal.signal(signal.SIGTERM, self._on_signal),
                          signal.signal(signal.SIGINT, self._on_signal))
        return self

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous[0])
            signal.signal(signal.SIGINT, self._previous[1])
            self._previous = None

    @contextlib.contextmanager
    def deferred(self) -> Iterator[None]:
        self._deferring = True
        try:
            yield
        finally:
            self._deferring = False
        if self._pending:
            raise Interrupted(signal.Signals(self._pending.pop()).name)
