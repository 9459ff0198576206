"""Which engine can carry which scene. Entries are import paths, loaded lazily, so that e.g. the
reference engine works without pybullet installed. Register a new engine by adding its lines."""
from __future__ import annotations

import importlib

from .base import Engine, SignalStore

# (engine, scene) -> "module:Class"
ENGINES: dict[tuple[str, str], str] = {
    ("pybullet", "cart_table"): "sim_server.scenes.cart_table_pybullet:PybulletCartTable",
    ("reference", "cart_table"): "sim_server.scenes.cart_table_reference:ReferenceCartTable",
    ("pybullet", "biped"): "sim_server.scenes.biped_pybullet:PybulletBiped",
}


def engine_names() -> list[str]:
    return sorted({e for e, _ in ENGINES})


def scene_names(engine: str | None = None) -> list[str]:
    return sorted({s for e, s in ENGINES if engine is None or e == engine})


def create_engine(engine: str, scene: str, signals: SignalStore | None = None) -> Engine:
    """Build ``engine`` holding ``scene``; ValueError names what exists if the pair is unknown."""
    key = (engine, scene)
    if key not in ENGINES:
        raise ValueError(
            f"engine {engine!r} cannot load scene {scene!r}; available: "
            + ", ".join(f"{e}/{s}" for e, s in sorted(ENGINES))
        )
    module_name, class_name = ENGINES[key].split(":")
    cls = getattr(importlib.import_module(module_name), class_name)
    return cls(signals=signals)
