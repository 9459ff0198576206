"""The run-directory format: what ``client.train`` writes and everything downstream reads.

One run = one directory:
- ``episodes.csv``: ``CSV_COLUMNS``, one row per episode, each row fsynced before the
  checkpoint that covers it is written; running score = 0.95 previous + 0.05 score (first =
  score), Section 4.2; wall and sim times cumulative (over resumes too).
- ``run.json`` (the manifest): algorithm, task, seed, every hyperparameter with its source, the
  env's spaces and scene parameters, engine, server address, package versions, git commit, ``status`` (running |
  complete | interrupted | server-died | failed), episodes done, wall time. Written (atomically,
  durably) once the server is reached, and at the end. ``read_manifest``: None when missing,
  ``DamagedRun`` when unreadable (never taken for a run that never started).
- ``checkpoint`` -> ``checkpoint-NNNNNN/``: the agent (``agent/arrays.npz``, read with
  ``allow_pickle=False``, and ``agent/state.json``: the format of client.algorithms.common, which
  executes nothing when read) and the loop state (``loop.json``), written at every episode end
  to ``checkpoint-NNNNNN.tmp/``, every file and directory fsynced, renamed, then swapped in by
  an atomic, fsynced symlink replace. The checkpoint it replaces stays as a spare while it is
  at most ``SPARE_MAX_BYTES`` (docs/decisions.md, Run directories survive crashes); older ones
  go. Pickle checkpoints (``agent/agent.pkl``) are refused: ``python -m client.convert_checkpoint``.
- ``.writer.lock``: held (``flock``) by the one trainer writing the run, so a second trainer on
  the same directory stops with a clear error instead of interleaving episodes with the first.
- ``replaced-K/``: an earlier run that ``--restart`` moved aside (never overwritten).

Resuming (``find_resume_point``) reads and checks before anything is written: the linked
checkpoint, else (link missing, dangling, or its checkpoint damaged or not covered by the CSV)
the newest other complete one, said in one line; the CSV's rows 1..N must be complete, numbered
and sum to the checkpoint's steps; rows beyond the checkpoint (complete or torn) are cut, said in
one line. With episodes but no usable checkpoint, ``RunDirError``: the trainer refuses.
Exit codes of the trainer: ``EXIT_OK``, ``EXIT_USAGE`` (also: a run directory that cannot be
used, one line naming the file), ``EXIT_SERVER_DIED`` (resumable), ``EXIT_INTERRUPTED``
(SIGINT/SIGTERM; resumable).
"""
from __future__ import annotations

import contextlib
import fcntl
import json
import os
import platform
import re
import shutil
import signal
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from . import cpu_kernels
from .durable import fsync_dir, replace_file, write_file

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


class RunDirError(ValueError):
    """A run directory that cannot be used as asked: damaged, or made with other settings than
    the command line's. One line naming the file; the trainer exits with EXIT_USAGE."""


class DamagedRun(RunDirError):
    """A file of the run directory is unreadable (run.json, loop.json, episodes.csv)."""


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
    """Atomically and durably: a reader, or the disk after a crash, sees the old file or the
    new one, never half of one."""
    replace_file(path, (json.dumps(obj, indent=2, default=str) + "\n").encode())


def _read_json(path: Path) -> dict:
    try:
        obj = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise DamagedRun(f"{path}: unreadable ({type(e).__name__}: {e})") from None
    if not isinstance(obj, dict):
        raise DamagedRun(f"{path}: not a JSON object")
    return obj


def read_manifest(run_dir: Path) -> dict | None:
    """run.json; None when there is none (the run never started); DamagedRun when it is there
    but unreadable (a damaged run is not a run that never started: it is never overwritten as
    one)."""
    path = Path(run_dir) / MANIFEST
    if not path.exists():
        return None
    return _read_json(path)


def run_status(run_dir: Path) -> str | None:
    """run.json's status; None without run.json, ``"damaged"`` when it is unreadable."""
    try:
        return (read_manifest(run_dir) or {}).get("status")
    except DamagedRun:
        return "damaged"


def recorded_params(manifest: dict) -> dict | None:
    """The agent's hyperparameter values as run.json recorded them (None if it has none)."""
    params = (manifest.get("hyperparameters") or {}).get("params")
    if params is None:
        return None
    return {k: (v.get("value") if isinstance(v, dict) else v) for k, v in params.items()}


def has_episodes(run_dir: Path) -> bool:
    path = Path(run_dir) / EPISODES
    return path.exists() and len(path.read_bytes().splitlines()) > 1   # bytes: damaged ones too


def has_data(run_dir: Path) -> bool:
    """Episodes or checkpoints that starting afresh would throw away."""
    run_dir = Path(run_dir)
    return has_episodes(run_dir) or bool(checkpoint_dirs(run_dir)) or (run_dir / CHECKPOINT).is_symlink()


def move_aside(run_dir: Path) -> Path | None:
    """For an explicit restart: episodes.csv, run.json and the checkpoints into a new
    ``replaced-K/`` inside the run directory (never overwritten, never deleted)."""
    run_dir = Path(run_dir)
    names = [p for p in sorted(run_dir.iterdir())
             if p.name in (EPISODES, MANIFEST, CHECKPOINT) or p.name.startswith("checkpoint-")]
    if not names:
        return None
    k = 1
    while (run_dir / f"replaced-{k}").exists():
        k += 1
    dest = run_dir / f"replaced-{k}"
    dest.mkdir()
    for p in names:
        os.rename(p, dest / p.name)
    fsync_dir(dest)
    fsync_dir(run_dir)
    return dest


def csv_row(state: dict, episode: int, steps: int, score: float) -> list[str]:
    return [str(episode), str(steps), f"{score:.6f}", f"{state['running_score']:.6f}",
            f"{state['wall_time_s']:.3f}", f"{state['sim_time_s']:.3f}"]


# ----------------------------------------------------------------------------- episodes.csv

@dataclass
class CsvScan:
    """What episodes.csv holds: ``lines``, the raw rows 1..len(lines) that are complete and
    well formed; ``rows``, every data line there (torn or bad ones too); ``problem``, what is
    wrong with row len(lines)+1 if there is one."""
    path: Path
    lines: list[str] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    rows: int = 0
    problem: str | None = None

    @property
    def good(self) -> int:
        return len(self.lines)

    def gap(self, episodes: int, total_steps: int) -> str | None:
        """Why these rows do not cover a checkpoint after ``episodes`` episodes of
        ``total_steps`` steps (None when they do)."""
        if self.good < episodes:
            return f"{self.path}: row {self.good + 1} {self.problem or 'is missing'}"
        if sum(self.steps[:episodes]) != total_steps:
            return (f"{self.path}: rows 1-{episodes} hold {sum(self.steps[:episodes])} steps, "
                    f"the checkpoint {total_steps}")
        return None


def scan_csv(run_dir: Path) -> CsvScan:
    """Read episodes.csv without changing it. DamagedRun for a wrong header."""
    path = Path(run_dir) / EPISODES
    scan = CsvScan(path)
    data = path.read_bytes() if path.exists() else b""
    if not data:
        return scan
    text = data.decode("utf-8", errors="replace")
    lines = text.splitlines(keepends=True)
    if lines[0].rstrip("\r\n") != ",".join(CSV_COLUMNS):
        raise DamagedRun(f"{path}: the header is {lines[0].strip()[:80]!r}, not "
                         f"{','.join(CSV_COLUMNS)!r}")
    scan.rows = len(lines) - 1
    for i, line in enumerate(lines[1:], start=1):
        problem = _row_problem(line, i)
        if problem:
            scan.problem = problem
            break
        scan.lines.append(line)
        scan.steps.append(int(line.split(",")[1]))
    return scan


def _row_problem(line: str, episode: int) -> str | None:
    if not line.endswith("\n"):
        return "is torn (no end of line)"
    fields = line.rstrip("\r\n").split(",")
    if len(fields) != len(CSV_COLUMNS):
        return f"has {len(fields)} fields, not {len(CSV_COLUMNS)}"
    if fields[0] != str(episode):
        return f"is numbered {fields[0][:20]!r}, not {episode}"
    try:
        if int(fields[1]) < 0:
            raise ValueError
        [float(x) for x in fields[2:]]
    except ValueError:
        return "holds a value that is not a number"
    return None


def truncate_csv(run_dir: Path, rows: int, scan: CsvScan | None = None) -> None:
    """The header and the first ``rows`` complete rows (those the checkpoint covers), written
    atomically and durably; a torn row is never kept."""
    scan = scan or scan_csv(run_dir)
    keep = [",".join(CSV_COLUMNS) + "\n"] + scan.lines[:rows]
    replace_file(Path(run_dir) / EPISODES, "".join(keep).encode())


# ----------------------------------------------------------------------------- checkpoints

SPARE_MAX_BYTES = 8 * 2 ** 20   # keep the previous checkpoint as a spare up to this size
_CHECKPOINT_NAME = re.compile(r"checkpoint-(\d{6})")
LOOP_KEYS = {"episodes_done": int, "running_score": (float, int, type(None)),
             "wall_time_s": (float, int), "sim_time_s": (float, int), "total_steps": int}


def write_checkpoint(run_dir: Path, agent: Any, loop_state: dict) -> None:
    """New directory checkpoint-NNNNNN (written as .tmp, every file and then the directory
    fsynced, renamed), then an atomic, durable swap of the ``checkpoint`` symlink. The
    checkpoint it replaces stays as a spare when it is at most SPARE_MAX_BYTES (a fallback
    for a newest one that is damaged later); older ones go."""
    out = Path(run_dir)
    name = f"checkpoint-{loop_state['episodes_done']:06d}"
    tmp = out / (name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    agent.save(tmp / "agent")
    write_file(tmp / "loop.json", (json.dumps(loop_state, indent=2) + "\n").encode())
    fsync_dir(tmp)
    final = out / name
    shutil.rmtree(final, ignore_errors=True)
    os.rename(tmp, final)
    fsync_dir(out)
    previous = linked_checkpoint(out)
    point_checkpoint(out, name)
    keep = {name}
    if previous is not None and previous.name != name and directory_bytes(previous) <= SPARE_MAX_BYTES:
        keep.add(previous.name)
    for old in out.glob("checkpoint-*"):
        if old.name not in keep:
            shutil.rmtree(old, ignore_errors=True)


def point_checkpoint(run_dir: Path, name: str) -> None:
    """``checkpoint`` -> ``name``, atomically (a new link renamed over the old), durably."""
    out = Path(run_dir)
    link_tmp = out / "checkpoint.lnk"
    if link_tmp.is_symlink() or link_tmp.exists():
        link_tmp.unlink()
    os.symlink(name, link_tmp)
    os.replace(link_tmp, out / CHECKPOINT)
    fsync_dir(out)


def directory_bytes(directory: Path) -> int:
    """Bytes of the files below ``directory`` (symlinks not followed into twice)."""
    return sum(p.stat().st_size for p in Path(directory).rglob("*")
               if p.is_file() and not p.is_symlink())


def linked_checkpoint(run_dir: Path) -> Path | None:
    """The directory the ``checkpoint`` link names, if the link is there and not dangling."""
    link = Path(run_dir) / CHECKPOINT
    if not link.is_symlink() or not link.is_dir():
        return None
    return Path(run_dir) / os.readlink(link)


def checkpoint_dirs(run_dir: Path) -> list[Path]:
    """The complete checkpoint-NNNNNN directories (a .tmp one is not), newest first."""
    found = [p for p in Path(run_dir).glob("checkpoint-*")
             if _CHECKPOINT_NAME.fullmatch(p.name) and p.is_dir() and not p.is_symlink()]
    return sorted(found, key=lambda p: p.name, reverse=True)


def read_loop(checkpoint_dir: Path) -> dict:
    """A checkpoint's loop.json, checked (DamagedRun naming the file otherwise)."""
    path = Path(checkpoint_dir) / "loop.json"
    state = _read_json(path)
    for key, kind in LOOP_KEYS.items():
        if key not in state or isinstance(state[key], bool) or not isinstance(state[key], kind):
            raise DamagedRun(f"{path}: {key} missing or not a number")
    number = _CHECKPOINT_NAME.fullmatch(Path(checkpoint_dir).name)
    if number and int(number.group(1)) != state["episodes_done"]:
        raise DamagedRun(f"{path}: episodes_done {state['episodes_done']} in "
                         f"{Path(checkpoint_dir).name}")
    return state


def read_checkpoint(run_dir: Path) -> dict | None:
    """The loop state of the linked checkpoint; None without one (or a dangling link);
    DamagedRun when its loop.json is unreadable."""
    target = linked_checkpoint(run_dir)
    if target is None or not (target / "loop.json").exists():
        return None
    return read_loop(target)


FRESH_STATE = {"episodes_done": 0, "running_score": None, "wall_time_s": 0.0, "sim_time_s": 0.0,
               "total_steps": 0}


@dataclass
class ResumePoint:
    """Where a resumed run continues: the checkpoint (None: the first episode), its loop
    state, and the one-line notes of what resuming from it changes (rows cut, a fallback)."""
    checkpoint: Path | None
    state: dict
    notes: list[str] = field(default_factory=list)


def find_resume_point(run_dir: Path, scan: CsvScan,
                      restore: Callable[[Path], None]) -> ResumePoint:
    """The newest checkpoint that loads (``restore`` of its agent/ directory raises
    CheckpointError otherwise) and that episodes.csv covers: the linked one, else the others
    newest first. Reads only. RunDirError when none is usable while episodes exist."""
    from .algorithms.common import CheckpointError, LegacyCheckpoint

    run_dir = Path(run_dir)
    linked = linked_checkpoint(run_dir)
    candidates = ([linked] if linked else []) + [p for p in checkpoint_dirs(run_dir) if p != linked]
    notes, refused = [], []
    if linked is None and (run_dir / CHECKPOINT).is_symlink():
        notes.append(f"{run_dir / CHECKPOINT} names {os.readlink(run_dir / CHECKPOINT)}, which is not there")
    elif linked is None and candidates:
        notes.append(f"{run_dir / CHECKPOINT} is missing")
    for ckpt in candidates:
        try:
            state = read_loop(ckpt)
            gap = scan.gap(state["episodes_done"], state["total_steps"])
            if gap:
                raise DamagedRun(f"{gap}, which {ckpt.name} covers")
            restore(ckpt / "agent")
        except LegacyCheckpoint as e:
            raise RunDirError(str(e)) from None
        except (DamagedRun, CheckpointError) as e:
            refused.append(str(e))
            continue
        if refused or ckpt != linked:
            notes.append(f"resuming from {ckpt.name}" + (f" ({'; '.join(refused)})" if refused else ""))
        return ResumePoint(ckpt, state, notes + _cut_note(scan, state["episodes_done"]))
    return _no_checkpoint(run_dir, scan, candidates, refused, notes)


def _no_checkpoint(run_dir: Path, scan: CsvScan, candidates: list, refused: list,
                   notes: list) -> ResumePoint:
    # Killed during its first episode's write: at most that episode's row, no checkpoint yet.
    if not candidates and not (run_dir / CHECKPOINT).is_symlink() and scan.rows <= 1:
        return ResumePoint(None, dict(FRESH_STATE), _cut_note(scan, 0))
    why = "; ".join(refused or notes or [f"{scan.rows} episodes and no checkpoint"])
    raise RunDirError(f"{run_dir}: no usable checkpoint ({why}); --restart starts over, "
                      "moving the episodes aside")


def _cut_note(scan: CsvScan, episodes: int) -> list[str]:
    extra = scan.rows - episodes
    if extra <= 0:
        return []
    torn = " (the last torn)" if scan.problem and "torn" in scan.problem else ""
    return [f"{scan.path}: cut {extra} row{'s' * (extra > 1)}{torn} after episode {episodes}, "
            "beyond the checkpoint (re-run)"]


def clear_checkpoints(run_dir: Path) -> None:
    for old in Path(run_dir).glob("checkpoint*"):
        (old.unlink() if old.is_symlink() or old.is_file() else shutil.rmtree(old, ignore_errors=True))


def agent_manifest(directory: Path) -> dict | None:
    """The run.json of what ``directory`` holds: a run directory's own, or the one a policy
    export (:func:`export_policy`) keeps in its policy.json; None when it holds neither."""
    directory = Path(directory)
    if (directory / POLICY_FILE).exists():
        return _read_json(directory / POLICY_FILE).get("run")
    return read_manifest(directory)


def load_agent(run_dir: Path, env: Any = None) -> Any:
    """The agent of a run directory at its last checkpoint, rebuilt from what run.json recorded
    (algorithm, hyperparameter values, the env's spaces, seed), not from today's YAML files;
    or, from a policy export (:func:`export_policy`), the agent that acts as that checkpoint's.
    Runs made before run.json recorded the spaces need ``env`` for them. Reads no pickle:
    a pickle checkpoint raises CheckpointError saying how to convert it."""
    run_dir = Path(run_dir)
    exported = (run_dir / POLICY_FILE).exists()
    manifest = agent_manifest(run_dir)
    if manifest is None:
        raise FileNotFoundError(f"{run_dir}: no {MANIFEST}: not a run directory")
    if not exported and read_checkpoint(run_dir) is None:
        raise FileNotFoundError(f"{run_dir}: no checkpoint (the run never finished an episode)")
    agent = _agent_of(run_dir, manifest, env)
    try:
        if exported:
            _load_policy(agent, run_dir)
        else:
            agent.restore(run_dir / CHECKPOINT / "agent")
    except Exception:
        agent.close()
        raise
    return agent


def _agent_of(run_dir: Path, manifest: dict, env: Any) -> Any:
    """A new agent as run.json describes it (its weights not yet loaded)."""
    from .algorithms import make_agent

    spaces = manifest.get("spaces")
    if spaces is None:
        if env is None:
            raise ValueError(f"{run_dir}: run.json records no spaces; pass the env")
        spaces = env_spaces(env)
    return make_agent(manifest["algorithm"], spaces["observation_dim"], len(spaces["action_low"]),
                      spaces["action_low"], spaces["action_high"], recorded_params(manifest),
                      int(manifest.get("seed", 0)),
                      scene=manifest.get("scene_parameters") or getattr(env, "params", None))


# ----------------------------------------------------------------------------- policy exports
#
# A trained agent as what it needs to act (issue 26: the ledger keeps agents, not training
# state): every network variable (policy, critics, targets, the model and its normalisers), the
# RNG state and the counters that decide how it acts (MB-MPC's episodes: planning, not random),
# without optimiser slots, replay buffers or datasets. In the checkpoint format (.npz read with
# allow_pickle=False and JSON: nothing executes when read); POLICY_FILE holds the run's run.json
# (what the agent is rebuilt from) and what was kept and dropped. No run.json of its own: an
# export is not a run.

POLICY_FILE = "policy.json"
POLICY_FORMAT = "drl-policy/1"
# Adam (every agent's optimiser) keeps <var>/Adam and <var>/Adam_1 slots and beta1/2_power.
_OPTIMIZER_SLOT = re.compile(r"/Adam(_\d+)?:\d+$|^beta[12]_power(_\d+)?:\d+$")


def policy_state(state: dict) -> dict:
    """The part of an agent's ``state_dict`` it acts with (see above)."""
    from .algorithms.common import STATE_CLASSES

    buffers = tuple(STATE_CLASSES.values())
    return {"tf": {k: v for k, v in state["tf"].items() if not _OPTIMIZER_SLOT.search(k)},
            "rng": state["rng"],
            "extra": {k: v for k, v in state["extra"].items() if not isinstance(v, buffers)}}


def export_policy(run_dir: Path, out: Path, from_run: str | None = None) -> dict:
    """Write the policy of the run's last checkpoint to ``out`` (``agent/`` and
    ``policy.json``); returns policy.json's content. ``out`` must not exist yet. ``from_run``:
    the run the policy stands for, when ``run_dir`` is a retraining of it that will not be kept
    (policy.json then names the kept run, and says where it was retrained)."""
    from .algorithms.common import write_state

    run_dir, out = Path(run_dir), Path(out)
    if out.exists():
        raise FileExistsError(f"{out}: exists; a policy export is never written over")
    manifest = read_manifest(run_dir)
    checkpoint = read_checkpoint(run_dir)
    if manifest is None or checkpoint is None:
        raise FileNotFoundError(f"{run_dir}: not a run directory with a checkpoint")
    agent = load_agent(run_dir)
    try:
        full = agent.state_dict()
        kept = policy_state(full)
        tmp = out.with_name(out.name + ".tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        write_state(tmp / "agent", kept, agent.name)
        info = {"format": POLICY_FORMAT, "algorithm": agent.name,
                "from_run": from_run or str(run_dir),
                **({"retrained_in": str(run_dir)} if from_run else {}),
                "episodes_done": manifest.get("episodes_done"), "git_commit": manifest.get("git_commit"),
                "kept_variables": sorted(kept["tf"]), "kept_counters": sorted(kept["extra"]),
                "dropped": sorted(set(full["tf"]) - set(kept["tf"])) +
                           sorted(set(full["extra"]) - set(kept["extra"])),
                "run": manifest}
        write_json(tmp / POLICY_FILE, info)
        tmp.rename(out)
        fsync_dir(out.parent)
        return info
    finally:
        agent.close()


def _load_policy(agent: Any, directory: Path) -> None:
    """Load a policy export into a new agent: its variables over the new agent's own (whose
    optimiser slots and buffers stay fresh), its RNG and counters."""
    from .algorithms.common import CheckpointError, read_state

    info = json.loads((directory / POLICY_FILE).read_text())
    if info.get("format") != POLICY_FORMAT:
        raise CheckpointError(f"{directory / POLICY_FILE}: not a {POLICY_FORMAT} file")
    state, algorithm = read_state(directory / "agent")
    if algorithm != agent.name:
        raise CheckpointError(f"{directory}: holds a {algorithm} policy, not {agent.name}")
    mine = agent.state_dict()
    unknown = set(state["tf"]) - set(mine["tf"])
    if unknown or set(state["extra"]) - set(mine["extra"]):
        raise CheckpointError(f"{directory}: variables this agent does not have: "
                              f"{sorted(unknown)[:3]} (another network size?)")
    for name, value in state["tf"].items():
        if np.shape(value) != np.shape(mine["tf"][name]):
            raise CheckpointError(f"{directory}: {name} has shape {np.shape(value)}, this agent "
                                  f"{np.shape(mine['tf'][name])}")
    mine["tf"].update(state["tf"])
    mine["extra"].update(state["extra"])
    mine["rng"] = state["rng"]
    agent.load_state_dict(mine)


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


def machine() -> dict[str, Any]:
    """The machine a run was made on, as far as it can matter to its numbers: CPU model and
    count, OS and architecture (the evidence ledger compares runs across machines by it). A
    virtual machine may name its CPU only by brand ("AMD EPYC"), so the CPU's family, model and
    stepping and the vector extensions that change floating-point kernels (``cpu_id``, ``simd``)
    are recorded too: two runs are on the same CPU model only where these agree."""
    cpu, info = platform.processor() or "", {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            key = key.strip().lower()
            if key and key not in info:   # the first processor's entry
                info[key] = value.strip()
    except OSError:
        pass
    cpu = info.get("model name") or cpu
    record: dict[str, Any] = {"cpu": cpu or "unknown", "cores": os.cpu_count(),
                              "system": f"{platform.system()} {platform.release()}",
                              "arch": platform.machine()}
    if "cpu family" in info:
        record["cpu_id"] = (f"{info.get('vendor_id', '?')} family {info['cpu family']} "
                            f"model {info.get('model', '?')} stepping {info.get('stepping', '?')}")
        flags = set(info.get("flags", "").split())
        record["simd"] = sorted(flags & SIMD_FLAGS)
    record["cpu_kernels"] = {"state": cpu_kernels.STATE, **cpu_kernels.in_effect()}
    return record


# The CPU features whose presence changes which kernels numpy, TensorFlow (oneDNN) and Bullet run.
SIMD_FLAGS = frozenset({"sse4_2", "avx", "avx2", "fma", "avx512f", "avx512_bf16", "avx512_vnni",
                        "amx_tile"})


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
    behind its own CSV). A signal whose exception was swallowed where it fired is raised at the
    end of the next deferred block."""

    def __init__(self) -> None:
        self._pending: list[int] = []
        self._deferring = False
        self._previous: tuple[Any, Any] | None = None

    def _on_signal(self, signum: int, frame: Any) -> None:
        # Kept even when raised: a handler's exception that fires inside a C extension calling
        # back into Python (cbor2 encoding a request, a finaliser) can be swallowed there as
        # "Exception ignored in ...", and the run would go on; the end of the next deferred
        # block then raises it.
        self._pending.append(signum)
        if self._deferring:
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
