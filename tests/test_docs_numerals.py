"""Typed numbers in the docs (issue 26, item 4; reproduction/studies/numerals.py): a measured
number outside a generated or a visibly marked no-data block fails the docs check, naming the
file, the line and the number; references, code and the reviewed allow-list do not."""
from __future__ import annotations

from pathlib import Path

from reproduction.studies import docs, numerals


def _repo(tmp_path: Path, text: str, allow: str = "") -> Path:
    (tmp_path / "docs").mkdir(parents=True)
    (tmp_path / "docs" / "a.md").write_text(text)
    (tmp_path / "docs" / "numerals.txt").write_text(allow)
    return tmp_path


def _check(repo: Path) -> tuple[list[str], list[str]]:
    return numerals.check(repo, [repo / "docs" / "a.md"])


def test_a_typed_measurement_is_named_with_its_line(tmp_path):
    repo = _repo(tmp_path, "# Results 9\n\nSee Figure 9 and Eq. (5) of issue 26, seeds 1–3.\n\n"
                           "The MPC stood up in 62 % of its episodes.\n")
    problems, _ = _check(repo)
    assert len(problems) == 1
    assert problems[0].startswith("docs/a.md:5: typed number '62'")


def test_blocks_code_and_the_allow_list_are_not_counted(tmp_path):
    text = ("<!-- ledger: ledger-runs -->\n| a | 17.5 |\n<!-- /ledger -->\n\n"
            "<!-- no-data -->\n*No data in the ledger:* it took 98 min.\n<!-- /no-data -->\n\n"
            "Run `make figure-9 JOBS=2` at commit 854ce05 on 2026-12-23 (Python 3.11):\n\n"
            "    python -m reproduction figure-13 --jobs 2\n\n"
            "A fall within 3 s; the step is 10 ms.\n")
    assert _check(_repo(tmp_path, text, "3 s\n10 ms\n")) == ([], [])


def test_an_allowed_value_counts_only_with_its_unit(tmp_path):
    problems, _ = _check(_repo(tmp_path, "A fall within 3 s, over 3 runs.\n", "3 s\n"))
    assert len(problems) == 1 and "'3'" in problems[0] and "3 runs" in problems[0]


def test_a_no_data_block_must_say_so_visibly(tmp_path):
    problems, _ = _check(_repo(tmp_path, "<!-- no-data -->\nIt took 98 min.\n<!-- /no-data -->\n"))
    assert len(problems) == 1 and "not opened by visible 'No data'" in problems[0]


def test_an_unconverted_document_may_only_lose_numbers(tmp_path):
    text = "It took 98 min and 12 s.\n"
    assert _check(_repo(tmp_path, text, "unconverted: docs/a.md 2\n")) == ([], [])
    problems, _ = _check(_repo(tmp_path / "more", text, "unconverted: docs/a.md 1\n"))
    assert len(problems) == 1 and "more than the 1 it had" in problems[0]
    problems, notes = _check(_repo(tmp_path / "fewer", text, "unconverted: docs/a.md 3\n"))
    assert not problems and "lower it there" in notes[0]


def test_a_picture_is_followed_to_the_tables_it_was_drawn_from(tmp_path):
    (tmp_path / "docs" / "img").mkdir(parents=True)
    png = tmp_path / "docs" / "img" / "figure-9.png"
    png.write_bytes(b"picture")
    from reproduction.core.ledger import file_sha256
    drawn = {"figure-9.png": {"sha256": file_sha256(png),
                              "tables": {"figure-9.csv": "abc", "figure-9-overlay.csv": "ghi"}}}
    (tmp_path / docs.PICTURES_FILE).write_text(__import__("json").dumps(drawn))
    assert docs.picture_problems(drawn, tmp_path) == []
    other = {"figure-9.csv": "def", "figure-9-overlay.csv": "ghi"}
    assert "figure-9.csv the ledger no longer gives" in docs.picture_problems(
        {"figure-9.png": dict(drawn["figure-9.png"], tables=other)}, tmp_path)[0]
    # the overlaid SB3 curves are data of the picture too: one more, or one fewer, is a change
    overlay = {"figure-9.csv": "abc", "figure-9-overlay.csv": "jkl"}
    assert "figure-9-overlay.csv" in docs.picture_problems(
        {"figure-9.png": dict(drawn["figure-9.png"], tables=overlay)}, tmp_path)[0]
    assert "figure-9-overlay.csv" in docs.picture_problems(
        {"figure-9.png": dict(drawn["figure-9.png"], tables={"figure-9.csv": "abc"})}, tmp_path)[0]
    png.write_bytes(b"another picture")
    assert "not the picture make docs drew" in docs.picture_problems(drawn, tmp_path)[0]


def test_a_fenced_block_of_output_counts_and_a_code_block_only_by_its_comments(tmp_path):
    text = ("```sh\nmake figure-9 JOBS=2   # about 12 min\n```\n\n"
            "```python\nfinal_score(scores, fraction=0.1)\n```\n\n"
            "```\npolicy   score\nLQR     1998.6\n```\n")
    problems, _ = _check(_repo(tmp_path, text))
    assert [p.split(": typed number ")[1].split()[0] for p in problems] == ["'12'", "'1998.6'"]
    assert problems[0].startswith("docs/a.md:2:") and problems[1].startswith("docs/a.md:11:")


def test_the_ledgers_list_of_no_data_blocks_names_each_block(tmp_path):
    repo = _repo(tmp_path, "# A\n\n<!-- no-data -->\n*No data in the ledger* (measured on a gone "
                           "machine): 62 %\n<!-- /no-data -->\n\ntext\n\n<!-- no-data -->\n"
                           "*No data in the ledger*: the old sweep\n<!-- /no-data -->\n")
    lines = docs._no_data(repo / "ledger", repo=repo)
    assert lines[0].startswith("2 blocks of the docs are marked *No data* (`docs/a.md` 2)")
    assert lines[-2:] == ["| `docs/a.md` | (measured on a gone machine): 62 % |",
                          "| `docs/a.md` | the old sweep |"]
    (repo / "docs" / "a.md").write_text("# A\n")
    assert docs._no_data(repo / "ledger", repo=repo)[0].startswith("Nothing")

