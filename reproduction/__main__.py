"""``python -m reproduction COMMAND ...``: every figure target and every study, by name.

    python -m reproduction figure-9 [--scale smoke] ...     # a figure: runs, figure, diff
    python -m reproduction verdict-map --scale smoke        # a study, with its own options
    python -m reproduction STUDY --help                     # a study's options

The Makefile calls this for every target. A study is a module of ``reproduction/studies/`` with
``main(argv) -> int`` (the exit code), listed in STUDIES (docs/reproduction.md).
"""
from __future__ import annotations

import sys
from types import ModuleType

from .studies import (ablation, crosscheck, demo, docs, engine_gap, fall_probability,
                      figure_targets, pendulum_check, publish, recheck, scene_facts, transfer,
                      verdict_map, video)

STUDIES: dict[str, ModuleType] = {
    "ablation": ablation,
    "crosscheck": crosscheck,
    "demo": demo,
    "docs": docs,
    "engine-gap": engine_gap,
    "fall-probability": fall_probability,
    "pendulum-check": pendulum_check,
    "publish": publish,
    "recheck": recheck,
    "scene-facts": scene_facts,
    "transfer": transfer,
    "verdict-map": verdict_map,
    "video": video,
}


def usage() -> str:
    return ("usage: python -m reproduction COMMAND [options]\n\n"
            f"figure targets: {', '.join(sorted(figure_targets.TARGETS))}\n"
            f"studies:        {', '.join(sorted(STUDIES))}\n\n"
            "python -m reproduction COMMAND --help lists a command's options.")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage(), file=sys.stdout if argv else sys.stderr)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command in STUDIES:
        return STUDIES[command].main(rest)
    # Everything else is a figure target (its parser names the valid ones when it is not).
    return figure_targets.main(argv)


if __name__ == "__main__":
    sys.exit(main())
