"""Typed numbers in the docs: every measured number the README and docs/ publish sits in a block
generated from the ledger (``studies/docs.py``), or in a block visibly marked as having no data
behind it; the checker lists every other numeral and fails on any that is not a reference
(Figure 9, Eq. (5), issue 26, seed 3, a date, a version) or in the reviewed allow-list
(issue 26, item 4).

    <!-- no-data -->
    *No data in the ledger:* measured on a machine that is gone ...
    <!-- /no-data -->

The allow-list, ``docs/numerals.txt``, holds values quoted from the paper or fixed by the code
(Table 1's hyperparameters, the 10 ms step, a threshold a rule states), one per line with why.
Its ``unconverted:`` lines name documents not yet converted, each with the number of unlisted
numerals it may hold at most: that number only goes down, and a document leaves the list when
it reaches 0.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

GENERATED = re.compile(r"<!-- ledger: [^>]*? -->\n.*?<!-- /ledger -->", re.S)
# Blocks `make test` writes from its own measurement, with the machine (bench/suite_durations.py).
MEASURED = re.compile(r"<!-- (suite-time|suite-durations) -->\n.*?<!-- /\1 -->", re.S)
VERSION = re.compile(r"\b\d+\.\d+\.\d+\b")
CITATION = re.compile(r"et al\.,? \d{4}|Applied Sciences \d+\(\d+\), \d+, \d{4}")
NO_DATA = re.compile(r"<!-- no-data -->\n(?P<body>.*?)<!-- /no-data -->", re.S)
# A fenced block: with a language (```sh, ```python) it is code, whose comments are prose; with
# none it is a program's output pasted in, whose numbers are measured like any other.
FENCE = re.compile(r"^ *```(?P<lang>[\w+-]*)\n(?P<body>.*?)^ *```", re.S | re.M)
COMMENT = re.compile(r"(?:^|\s)#.*$")
INDENTED_CODE = re.compile(r"(?:^\n)(?:(?: {4}|\t).*\n)+", re.M)   # after a blank line
INLINE_CODE = re.compile(r"`[^`\n]*(?:\n[^`\n]*)?`")   # may wrap one line
LINK_TARGET = re.compile(r"\]\([^)]*\)|https?://\S+|<!--.*?-->", re.S)
HEX = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,40}\b")
DATE_TIME = re.compile(r"\b\d{4}-\d{2}-\d{2}\b|\b\d{1,2}:\d{2}(?::\d{2})?\b")
NUMERAL = re.compile(r"(?<![\w.])\d+(?:[.,]\d+)*(?:e[−-]?\d+)?")
UNIT = re.compile(r"\s?(-?[A-Za-zµ°%]+)")   # what follows a numeral: "3 s", "15°", "2-core"
# A numeral that names a thing rather than measures one: what it follows, and what it may be
# chained with (Figures 9–11, Eqs. (5) and (6), seeds 1, 2 and 3).
NAMING_WORDS = (r"[Ff]igures?|Figs?\.|episode|SHA-|Eqs?\.|Equations?|Tables?|Sections?|Algorithms?|issues?|items?|[Ii]ssues?"
                r"|pieces?|seeds?|Tasks?|tasks?|Stop|stop|protocol-?|Python|TensorFlow|TF|V-REP|"
                r"CoppeliaSim|Bullet|pybullet|MuJoCo|SB3|Stable-Baselines3|numpy|torch|Ray|"
                r"gymnasium|Gymnasium|glibc|Debian|Ubuntu|family|model|stepping|Zen|Pendulum-v")
CHAIN = r"(?:\s*\(?\d+(?:\.\d+)*[a-z]?\)?(?:\s*(?:–|-|,|and|or|to)\s*)?)+"
NAMING = re.compile(rf"(?:{NAMING_WORDS})-?\s*{CHAIN}")
LIST_MARKER = re.compile(r"^\s*\d+\.\s", re.M)
HEADING = re.compile(r"^#+ .*$", re.M)
ALLOW_FILE = "docs/numerals.txt"


@dataclass(frozen=True)
class Numeral:
    path: str
    line: int
    value: str
    unit: str        # the word right after it, if any ("s", "°", "-core")
    context: str

    def allowed(self, allow: set[str]) -> bool:
        """In the allow-list as a bare value, or with its unit ("3 s" is listed as "3s")."""
        return self.value in allow or (bool(self.unit) and self.value + self.unit in allow)


def _blank(text: str, pattern: re.Pattern) -> str:
    """Each match replaced by as many spaces and newlines (line numbers stay right)."""
    return pattern.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)


def _blank_code(text: str) -> str:
    """Code blanked as ``_blank`` does, but not what a reader reads as prose or as measured:
    the comments of a fenced code block, and the whole of a fenced block of output."""
    def code(m: re.Match) -> str:
        if not m["lang"]:
            return m.group(0)
        lines = []
        for line in m.group(0).split("\n"):
            comment = COMMENT.search(line)
            keep = comment.start() if comment else len(line)
            lines.append(re.sub(r"[^\n]", " ", line[:keep]) + line[keep:])
        return "\n".join(lines)

    fenced = FENCE.sub(code, text)
    # the fence lines themselves never hold a number a reader is told
    return re.sub(r"^ *```.*$", lambda m: " " * len(m.group(0)), fenced, flags=re.M)


def no_data_problems(text: str) -> list[str]:
    """A no-data block that does not say so where a reader sees it."""
    return [f"a no-data block not opened by visible 'No data' text: {m['body'][:60]!r}"
            for m in NO_DATA.finditer(text)
            if "no data" not in m["body"].lstrip().split("\n", 1)[0].lower()]


def numerals(path: Path, rel: str) -> list[Numeral]:
    """Every numeral of the document outside generated and no-data blocks, code, links,
    headings, list markers, references, dates and commit hashes."""
    text = path.read_text()
    stripped = text
    for pattern in (GENERATED, MEASURED, NO_DATA):
        stripped = _blank(stripped, pattern)
    stripped = _blank_code(stripped)
    for pattern in (VERSION, CITATION, INDENTED_CODE, INLINE_CODE, LINK_TARGET, HEADING, HEX,
                    DATE_TIME, NAMING, LIST_MARKER):
        stripped = _blank(stripped, pattern)
    lines = text.split("\n")
    out = []
    for m in NUMERAL.finditer(stripped):
        line = stripped.count("\n", 0, m.start()) + 1
        unit = UNIT.match(stripped, m.end())
        out.append(Numeral(rel, line, m.group(0), unit.group(1) if unit else "",
                           lines[line - 1].strip()[:120]))
    return out


def read_allow(repo: Path) -> tuple[set[str], dict[str, int]]:
    """(allowed values, unconverted document -> its most unlisted numerals)."""
    allowed: set[str] = set()
    unconverted: dict[str, int] = {}
    path = repo / ALLOW_FILE
    for raw in path.read_text().splitlines() if path.exists() else []:
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        line = line.replace(" ", "") if not line.startswith("unconverted:") else line
        if line.startswith("unconverted:"):
            doc, count = line[len("unconverted:"):].split()
            unconverted[doc] = int(count)
        else:
            allowed.add(line)
    return allowed, unconverted


def check(repo: Path, documents: list[Path]) -> tuple[list[str], list[str]]:
    """(problems, notes): a problem fails the docs check; a note says an unconverted document's
    count went down (lower it in docs/numerals.txt)."""
    allowed, unconverted = read_allow(repo)
    problems, notes = [], []
    for path in documents:
        rel = str(path.relative_to(repo))
        problems += [f"{rel}: {p}" for p in no_data_problems(path.read_text())]
        unlisted = [n for n in numerals(path, rel) if not n.allowed(allowed)]
        if rel in unconverted:
            if len(unlisted) > unconverted[rel]:
                problems.append(f"{rel}: {len(unlisted)} typed numerals outside generated and "
                                f"no-data blocks, more than the {unconverted[rel]} it had "
                                f"(docs/numerals.txt): a new number belongs in a generated block")
            elif len(unlisted) < unconverted[rel]:
                notes.append(f"{rel}: {len(unlisted)} typed numerals, fewer than the "
                             f"{unconverted[rel]} of docs/numerals.txt: lower it there")
            continue
        problems += [f"{n.path}:{n.line}: typed number {n.value!r} outside a generated or "
                     f"no-data block: {n.context}" for n in unlisted]
    return problems, notes
