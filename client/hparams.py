"""Hyperparameter files: load, validate, and return plain values plus their sources.

`hyperparams/<task_family>/<algorithm>.yaml`:
    algorithm: ddpg
    task_family: cart_table
    params:                    # what the agent reads
      lr_actor: {value: 1.0e-3, source: "Table 1"}
    run:                       # what the training loop reads (episodes, max_episode_steps)
      episodes: {value: 80, source: "Table 1 (running episodes)"}
Every value must carry a `source`: `Table 1 ...`, `Section ...` / `Eq. ...` of the paper, or
`assumption: <reason>`; for the extensions beyond the paper (SAC) also `reference: <paper or
library and where in it>`. The files are the only place the values live.
`$DRL_HYPERPARAMS_DIR` overrides the directory (default: `hyperparams/` at the repo root).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

DEFAULT_DIR = Path(__file__).resolve().parents[1] / "hyperparams"
REQUIRED_RUN = ("episodes", "max_episode_steps")


class HyperparamError(ValueError):
    pass


@dataclass
class HParams:
    algorithm: str
    task_family: str
    params: dict[str, Any]
    run: dict[str, Any]
    sources: dict[str, str] = field(default_factory=dict)
    path: str = ""

    def manifest(self) -> dict[str, Any]:
        """{section: {name: {value, source}}} for run.json."""
        return {sec: {k: {"value": v, "source": self.sources[f"{sec}.{k}"]}
                      for k, v in getattr(self, sec).items()} for sec in ("params", "run")}


def valid_source(source: Any) -> bool:
    if not isinstance(source, str):
        return False
    s = source.strip()
    if s.startswith("assumption:"):
        return len(s[len("assumption:"):].strip()) > 0
    if s.startswith("reference:"):     # another paper or library (the extensions, e.g. SAC)
        return len(s[len("reference:"):].strip()) > 0
    return s.startswith(("Table 1", "Section", "Eq.", "Algorithm 1"))


def hyperparams_dir() -> Path:
    return Path(os.environ.get("DRL_HYPERPARAMS_DIR", DEFAULT_DIR))


# libyaml's safe loader where PyYAML has it: the same documents, read about ten times faster (a
# report reads the hyperparameter files hundreds of times, once per run it judges).
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def read_yaml(path: str | os.PathLike) -> Any:
    """A YAML file's document, read safely (no tags that build Python objects)."""
    with open(path) as f:
        return yaml.load(f, Loader=_SAFE_LOADER)


def load_file(path: str | os.PathLike) -> HParams:
    path = Path(path)
    doc = read_yaml(path)
    if not isinstance(doc, dict):
        raise HyperparamError(f"{path}: not a mapping")
    for key in ("algorithm", "task_family", "params", "run"):
        if key not in doc:
            raise HyperparamError(f"{path}: missing top-level key {key!r}")
    values: dict[str, dict[str, Any]] = {"params": {}, "run": {}}
    sources: dict[str, str] = {}
    for sec in ("params", "run"):
        for name, entry in (doc[sec] or {}).items():
            if not isinstance(entry, dict) or "value" not in entry or "source" not in entry:
                raise HyperparamError(f"{path}: {sec}.{name} must be {{value: ..., source: ...}}")
            if not valid_source(entry["source"]):
                raise HyperparamError(f"{path}: {sec}.{name} has no valid source "
                                      f"(Table 1 / Section / Eq. / 'assumption: reason'): {entry['source']!r}")
            values[sec][name] = entry["value"]
            sources[f"{sec}.{name}"] = entry["source"].strip()
    for name in REQUIRED_RUN:
        if name not in values["run"]:
            raise HyperparamError(f"{path}: run.{name} is required")
    return HParams(doc["algorithm"], doc["task_family"], values["params"], values["run"],
                   sources, str(path))


def load(task_family: str, algorithm: str, directory: str | os.PathLike | None = None) -> HParams:
    """Load and validate `<dir>/<task_family>/<algorithm>.yaml`."""
    d = Path(directory) if directory is not None else hyperparams_dir()
    hp = load_file(d / task_family / f"{algorithm}.yaml")
    if hp.algorithm != algorithm or hp.task_family != task_family:
        raise HyperparamError(f"{hp.path}: declares {hp.algorithm}/{hp.task_family}, "
                              f"expected {algorithm}/{task_family}")
    return hp
