"""``import mujoco``, or an error that says how to get it.

MuJoCo is an optional extra (``pip install -e '.[mujoco]'``): the default install and
``make figure-9`` never need it. Every module of ``sim_server`` that needs it gets it from
:func:`import_mujoco`, so ``sim-server --engine mujoco`` without it fails at start with one
sentence instead of a traceback.
"""
from __future__ import annotations

import logging
from types import ModuleType

log = logging.getLogger("sim_server")


class MujocoMissing(ValueError):
    """MuJoCo is not installed. A ValueError: the server reports it as a bad option."""


def import_mujoco() -> ModuleType:
    """The ``mujoco`` module, its warnings (e.g. an unstable simulation) sent to the server's
    log: by default MuJoCo appends them to ``MUJOCO_LOG.TXT`` in whatever directory it runs in."""
    try:
        import mujoco
    except ImportError as exc:
        raise MujocoMissing(
            "the mujoco engine needs the 'mujoco' package, which is not installed: "
            "pip install -e '.[mujoco]' (or pip install mujoco)") from exc
    mujoco.set_mju_user_warning(lambda message: log.warning("mujoco: %s", message))
    return mujoco
