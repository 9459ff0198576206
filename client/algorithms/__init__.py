"""The paper's six DRL algorithms (Section 3.2), one module each, all of the same shape, and the
extensions beyond the paper (SAC), of the same shape, labelled as such wherever they appear.

`ALGORITHMS[name]` is the agent class; `make_agent(name, ...)` imports it. Every agent:
`__init__(obs_dim, act_dim, act_low, act_high, hp, seed)`, `act(obs, explore=True)`,
`observe(obs, act, reward, next_obs, terminated, truncated)`, `end_episode()`, `save(dir)` /
`restore(dir)` (also `state_dict()` / `load_state_dict()`). TensorFlow sessions use one thread
unless `DRL_TF_THREADS` says otherwise (see `common.py`).
"""
from __future__ import annotations

import importlib

# The one list of algorithms: name -> (module, class, label in figures and reports).
_TABLE = {"pg": ("pg", "PG", "PG"), "ac_mc": ("ac_mc", "ACMC", "MC-based AC"),
          "ac_td": ("ac_td", "ACTD", "TD-based AC"), "ppo": ("ppo", "PPO", "PPO"),
          "ddpg": ("ddpg", "DDPG", "DDPG"), "mbmpc": ("mbmpc", "MBMPC", "Model-based MPC"),
          "sac": ("sac", "SAC", "SAC (extension)")}
_MODULES = {name: (module, cls) for name, (module, cls, _) in _TABLE.items()}
ALGORITHM_NAMES = tuple(_TABLE)               # everything `client.train --algo` accepts
EXTENSIONS = ("sac",)                         # not in the paper: never in its figures
PAPER_ALGORITHMS = tuple(a for a in ALGORITHM_NAMES if a not in EXTENSIONS)
ALGORITHM_LABELS = {name: label for name, (_, _, label) in _TABLE.items()}


def get_agent_class(name: str):
    module, cls = _MODULES[name]
    return getattr(importlib.import_module(f"{__name__}.{module}"), cls)


class _Registry(dict):
    """name -> class, imported on first access (TensorFlow loads only when needed)."""

    def __missing__(self, name: str):
        if name not in _MODULES:
            raise KeyError(f"unknown algorithm {name!r}; choose from {', '.join(_MODULES)}")
        self[name] = get_agent_class(name)
        return self[name]

    def __contains__(self, name) -> bool:
        return name in _MODULES

    def keys(self):
        return _MODULES.keys()


ALGORITHMS = _Registry()


def make_agent(name: str, obs_dim: int, act_dim: int, act_low, act_high, hp: dict, seed: int,
               scene: dict | None = None):
    """``scene``: the env's scene parameters (``env.params``), for agents that model the task."""
    return ALGORITHMS[name](obs_dim, act_dim, act_low, act_high, hp, seed, scene)
