"""Write the run times that the README and the docs state from ``benchmarks/commands.json``.

    python benchmarks/stated_times.py           # rewrite the stated times in place
    python benchmarks/stated_times.py --check   # exit 1 if a page disagrees with the recording

Where a page states a time, the recording decides it:

- in prose, between markers: ``(about <!-- time:strategies -->9.9 s<!-- /time -->)``;
- on a command line in a fenced code block, the ``~TIME`` in its comment, when the line (before
  the comment) is exactly a command that ``benchmarks/commands.py`` measures
  (``biped-balance strategies --out strategies-output   # ... (~9.9 s)``);
- once per page that states a time, where the times come from:
  ``Run times: <!-- times -->measured by ... <!-- /times -->``.

Times are rounded to two significant figures, in seconds under 90 s and in minutes from there
(:func:`biped_balance.cli.run_times.format_seconds`).  ``--check`` also fails on a time left
unmarked: one on a command line that is not a measured command, or in the prose of the pages in
:data:`PROSE` after ``~``, ``about``, ``take(s)`` or alone in parentheses.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from biped_balance.cli.run_times import CACHES, format_seconds
from biped_balance.io.files import atomic_write_text

ROOT = Path(__file__).resolve().parent.parent
RECORDING = ROOT / "benchmarks" / "commands.json"
PROSE = ("README.md", "docs/cli.md", "docs/getting-started.md", "docs/stepping.md", "docs/robustness.md")
"""Pages whose prose is checked for unmarked times (the others state measured results of studies)."""

NUMBER = r"\d+(?:\.\d+)?"
TIME = rf"{NUMBER}(?:\s?[-–]\s?{NUMBER})?\s?(?:s|sec|seconds?|min|minutes?|h|hours?)\b"
"""A stated duration: ``35 s``, ``2-3 min``, ``1.5 minutes`` (not ``N·s``, ``ms``, ``1e7``)."""
# (a marker quoted in a code span, `<!-- time:NAME -->`, is text, not a marker)
MARKED = re.compile(r"(?<!`)<!-- time:(?P<name>[\w-]+) -->(?P<text>.*?)<!-- /time -->")
PROVENANCE = re.compile(r"(?<!`)<!-- times -->(?P<text>.*?)<!-- /times -->")
TILDE = re.compile(rf"(?:~\s?|\babout )(?P<time>{TIME})")
UNMARKED_PROSE = re.compile(rf"(?:~\s?|\babout |\btakes? )(?:{TIME})|\((?:{TIME})\)")
FENCE = re.compile(r"^\s*(```|~~~)")
COMMAND_LINE = re.compile(r"^\s*(?:\$\s*)?(?:biped-balance|python|python3|sphinx-build|\.venv/bin/\S+)\b")


@dataclass(frozen=True)
class Problem:
    """One disagreement: the page, its line (1-based) and what is wrong."""

    page: str
    line: int
    message: str

    def __str__(self) -> str:
        return f"{self.page}:{self.line}: {self.message}"


def pages(root: Path = ROOT) -> list[Path]:
    """The README and every Markdown page of the docs."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def load(path: Path = RECORDING) -> dict[str, dict[str, Any]]:
    """The recorded commands (name -> entry) of ``path``."""
    data = json.loads(path.read_text(encoding="utf-8"))
    commands: dict[str, dict[str, Any]] = data["commands"]
    return commands


def lines_of(commands: dict[str, dict[str, Any]]) -> dict[str, str]:
    """Every measured command line (and the lines it stands for) -> the command's name."""
    out = {}
    for name, entry in commands.items():
        for line in (entry["command"], *entry.get("also", ())):
            out[" ".join(line.split())] = name
    return out


def provenance(names: dict[str, dict[str, Any]]) -> str:
    """Where the entries ``names`` (name -> entry) were measured, in one phrase: machine, date(s), load, caches."""
    ctx = [e["context"] for e in names.values()]
    machines = sorted({f"{c['machine']}, {c['cores']} cores" for c in ctx})
    dates = sorted({c["date"][:10] for c in ctx})
    loads = [c["load_max"] for c in ctx]
    low, high = f"{min(loads):.2g}", f"{max(loads):.2g}"
    return (
        f"measured by `benchmarks/commands.py` on {' and '.join(machines)}, "
        f"{dates[0] if len(dates) == 1 else f'{dates[0]} to {dates[-1]}'}, "
        f"load average {low if low == high else f'{low}-{high}'}, {_caches(names)}"
    )


def _caches(entries: dict[str, dict[str, Any]]) -> str:
    """The cache state of ``entries`` (name -> entry): the most common one, the others by name."""
    groups: dict[str, list[str]] = {}
    for name, entry in entries.items():
        groups.setdefault(entry["context"]["caches"], []).append(name)
    ranked = sorted(groups, key=lambda kind: -len(groups[kind]))
    phrase = CACHES.get(ranked[0], ranked[0])
    others = [f"{CACHES.get(kind, kind)} for {', '.join(groups[kind])}" for kind in ranked[1:]]
    return phrase if not others else f"{phrase} ({'; '.join(others)})"


def _split_comment(line: str) -> tuple[str, str]:
    """A shell line's command and its ``#`` comment (the first ``#`` after whitespace)."""
    match = re.search(r"\s#", line)
    return (line, "") if match is None else (line[: match.start()], line[match.start() :])


def _code_lines(text: str) -> Iterator[tuple[int, bool]]:
    """Each line's index and whether it is inside a fenced code block."""
    inside = False
    for i, line in enumerate(text.split("\n")):
        if FENCE.match(line):
            inside = not inside
            yield i, False
            continue
        yield i, inside


def rewrite(text: str, page: str, commands: dict[str, dict[str, Any]]) -> tuple[str, list[Problem]]:
    """``text`` with every stated time from ``commands``, and what could not be made to agree.

    Parameters
    ----------
    text : str
        A Markdown page.
    page : str
        Its path, for the problems' messages.
    commands : dict
        The recording (name -> entry of ``commands.json``).

    Returns
    -------
    text : str
        The page with its marked times, its command lines' times and its provenance line rewritten.
    problems : list of Problem
        Unknown commands in markers, unmarked times, a missing or repeated provenance line.
    """
    known = lines_of(commands)
    rows = text.split("\n")
    problems: list[Problem] = []
    used: list[str] = []
    inside = dict(_code_lines(text))
    for i, row in enumerate(rows):
        if inside[i]:
            cmd, comment = _split_comment(row)
            name = known.get(" ".join(cmd.split()))
            times = list(TILDE.finditer(comment)) if name else []
            if name and len(times) > 1:
                problems.append(Problem(page, i + 1, f"more than one ~TIME on the line of {name!r}"))
            elif name and times:
                new = format_seconds(commands[name]["wall_s"])
                comment = comment[: times[0].start("time")] + new + comment[times[0].end("time") :]
                rows[i] = cmd + comment
                used.append(name)
            elif COMMAND_LINE.match(row) and (found := re.search(TIME, comment)):
                why = f"write it ~TIME on the line of {name!r}" if name else "not a measured command"
                problems.append(Problem(page, i + 1, f"unmarked time {found.group(0)!r} ({why})"))
            continue

        def marked(match: re.Match[str], line: int = i) -> str:
            name = match["name"]
            if name not in commands:
                problems.append(Problem(page, line + 1, f"time:{name}: no such command in the recording"))
                return match.group(0)
            used.append(name)
            return f"<!-- time:{name} -->{format_seconds(commands[name]['wall_s'])}<!-- /time -->"

        rows[i] = MARKED.sub(marked, row)
        if page in PROSE:
            bare = PROVENANCE.sub("", MARKED.sub("", rows[i]))
            for found in UNMARKED_PROSE.finditer(bare):
                problems.append(Problem(page, i + 1, f"unmarked time {found.group(0)!r}"))
    out = "\n".join(rows)
    spots = list(PROVENANCE.finditer(out))
    if used and len(spots) != 1:
        where = "no" if not spots else f"{len(spots)}"
        problems.append(Problem(page, 1, f"{where} provenance line (`<!-- times -->...<!-- /times -->`), one needed"))
    elif spots:
        phrase = provenance({n: commands[n] for n in dict.fromkeys(used)}) if used else None
        if phrase is None:
            line = out.count("\n", 0, spots[0].start()) + 1
            problems.append(Problem(page, line, "a provenance line on a page that states no measured time"))
        else:
            out = out[: spots[0].start("text")] + phrase + out[spots[0].end("text") :]
    return out, problems


def main(argv: list[str] | None = None) -> int:
    """Rewrite (or with ``--check`` compare) every page; return 0, or 1 on a disagreement."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 if a page disagrees")
    ap.add_argument("--recording", type=Path, default=RECORDING, help="default benchmarks/commands.json")
    args = ap.parse_args(argv)
    commands = load(args.recording)
    problems: list[Problem] = []
    stale: list[str] = []
    for path in pages():
        page = path.relative_to(ROOT).as_posix()
        text = path.read_text(encoding="utf-8")
        new, found = rewrite(text, page, commands)
        problems += found
        if new != text:
            stale.append(page)
            if not args.check:
                atomic_write_text(path, new)
    for problem in problems:
        print(problem, file=sys.stderr)
    if args.check:
        for page in stale:
            print(f"{page}: its stated times differ from {args.recording.name} (run benchmarks/stated_times.py)")
        return 1 if stale or problems else 0
    print(f"rewrote {', '.join(stale) or 'nothing'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
