"""``python -m reproduction COMMAND``: one dispatcher for the figure targets and every study, and
the Makefile calls it for each of them."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from reproduction import __main__ as dispatcher
from reproduction.studies import figure_targets

REPO = Path(__file__).resolve().parent.parent


def test_help_lists_every_command():
    out = subprocess.run([sys.executable, "-m", "reproduction", "--help"], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0
    for name in [*dispatcher.STUDIES, *figure_targets.TARGETS]:
        assert name in out.stdout


def test_a_study_gets_its_own_arguments(capsys):
    assert dispatcher.main(["engine-gap", "--engines", "pybullet"]) == 2   # its own check
    assert "--engines takes two engines" in capsys.readouterr().err


def test_every_make_target_goes_through_the_dispatcher():
    text = (REPO / "Makefile").read_text() + (REPO / "reproduction" / "makefile.mk").read_text()
    commands = re.findall(r"-m reproduction(\S*) (\S+)", text)
    assert commands and all(suffix == "" for suffix, _ in commands), commands
    named = {c for _, c in commands} - {"$@"}
    assert named <= set(dispatcher.STUDIES), named - set(dispatcher.STUDIES)


# The command-line convention every study follows (reproduction/studies/protocol.py). The demo
# (one episode on screen), the video (one film), docs (the ledger into the docs) and the scene
# facts (seconds of physics, no runs) run no grid and read their own arguments.
GRID_STUDIES = sorted(set(dispatcher.STUDIES) - {"demo", "video", "docs", "scene-facts"})


@pytest.mark.parametrize("name", GRID_STUDIES)
def test_every_study_takes_the_common_options(name, capsys):
    with pytest.raises(SystemExit) as stop:
        dispatcher.main([name, "--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    for option in ("--scale", "--out", "--jobs"):
        assert option in text, (name, option)


def test_bad_common_options_are_refused_in_one_line(capsys, tmp_path):
    assert dispatcher.main(["engine-gap", "--jobs", "0", "--out", str(tmp_path)]) == 2
    assert "--jobs must be at least 1" in capsys.readouterr().err
    assert dispatcher.main(["fall-probability", "--from", "ledger", "--ledger",
                            str(tmp_path / "none"), "--scale", "smoke", "--out", str(tmp_path)]) == 2
    assert "there is no evidence ledger at" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())   # nothing written
