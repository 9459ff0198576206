"""Hyperparameter variants: a shipped hyperparameter file with some values changed, written to a
directory of its own that a run is pointed at (``RunSpec.hyperparams``).

The one implementation behind the ablations (``studies/ablation.py``) and the verdict map
(``studies/verdict_map.py``): which keys a variant may set, and how the file is rewritten.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from client import hparams

# Keys an agent reads but its shipped file leaves out: off unless a variant sets them.
OPTIONAL = {"ddpg": {"critic_l2", "target_smoothing", "preactivation_penalty"}, "sac": set()}


def shipped(family: str, algo: str) -> dict[str, Any]:
    """The shipped file's document (``hyperparams/<family>/<algo>.yaml``)."""
    return hparams.read_yaml(hparams.hyperparams_dir() / family / f"{algo}.yaml")


def takes(algo: str, key: str, known: set[str] | dict) -> bool:
    """Whether a variant of ``algo`` may set ``key``: ``known`` (the shipped keys) or optional."""
    return key in known or key in OPTIONAL.get(algo, set())


def allowed(algo: str, known: set[str] | dict) -> list[str]:
    """Every key a variant of ``algo`` may set, for an error message."""
    return sorted(set(known) | OPTIONAL.get(algo, set()))


def write(dest: Path, family: str, algo: str, values: dict[str, tuple[Any, str]]) -> Path:
    """``dest/<family>/<algo>.yaml``: the shipped file with each ``key: (value, source)`` set
    (its source says why), validated by loading it; returns ``dest``, the directory to give a
    run as its hyperparameters."""
    doc = shipped(family, algo)
    for key, (value, source) in values.items():
        doc["params"][key] = {"value": value, "source": source}
    dest = Path(dest)
    (dest / family).mkdir(parents=True, exist_ok=True)
    (dest / family / f"{algo}.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    hparams.load(family, algo, dest)          # valid, or fail before any run
    return dest
