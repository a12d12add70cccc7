"""The ``twin`` command lines the README and the docs/ pages show in their code blocks, found as a reader finds them.

:func:`documented_commands` reads every fenced block of README.md and docs/*.md: a shell block line by line (a
``\\`` continues a line, ``&&`` chains commands, ``# ...`` is a comment, ``$ `` a prompt), a YAML block as the
``run:`` and ``script:`` steps of a CI job. A command is a line that starts with ``twin``, ``python -m twin`` or
``python -m twin.client`` (after ``NAME=value`` environment settings), or a ``python FILE.py &`` helper beside
one. A *synopsis* (``[--out DIR]``, ``SCENARIO...``, ``A|B``, a placeholder in capitals) shows a command's form,
not a command: :func:`is_synopsis` tells them apart, and ``tests/test_docs.py`` checks the synopses' options.
The README's *command line at a glance* is a listing of synopses with their descriptions and is not read here.
"""

from __future__ import annotations

import re
import shlex
import textwrap
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))
GLANCE = "## Command line at a glance"

FENCE = re.compile(r"^\s*```(\S*)")
COMMAND = re.compile(r"^(?:[A-Z_][A-Z0-9_]*=\S+\s+)*(?:twin\s|python -m twin(?:\.client)?\s)")
HELPER = re.compile(r"^python\s+\S+\.py\b.*&$")
PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*(=[A-Z][A-Z0-9_]*)?(\.\.\.)?(\.[a-z]+)?$")


@dataclass(frozen=True)
class Documented:
    """A command line as a page shows it (``text``: comment dropped, spaces normalised) and where (``page:line``)."""

    text: str
    where: str


def _blocks(path: Path):
    """(language, first line number, lines) of each fenced code block of ``path``, the README's glance left out."""
    lines = path.read_text().splitlines()
    skip = None
    if path.name == "README.md":
        start = lines.index(GLANCE)
        end = next((k for k in range(start + 1, len(lines)) if lines[k].startswith("## ")), len(lines))
        skip = range(start, end)
    k = 0
    while k < len(lines):
        match = FENCE.match(lines[k])
        if not match:
            k += 1
            continue
        end = next(j for j in range(k + 1, len(lines)) if FENCE.match(lines[j]))
        if skip is None or k not in skip:
            yield match.group(1), k + 2, lines[k + 1 : end]
        k = end + 1


def _yaml_steps(lines: list[str]) -> list[str]:
    """The shell lines of a CI file's ``run:`` and ``script:`` steps."""
    import yaml

    found: list[str] = []

    def walk(node, key=None):
        if isinstance(node, dict):
            for name, value in node.items():
                walk(value, name)
        elif isinstance(node, list):
            for item in node:
                walk(item, key)
        elif isinstance(node, str) and key in ("run", "script"):
            found.extend(node.splitlines())

    walk(yaml.safe_load(textwrap.dedent("\n".join(lines))))
    return found


def _shell_lines(lines: list[str]) -> list[tuple[int, str]]:
    """(offset, line) of a shell block's logical lines: continuations joined, prompts and comments dropped."""
    out, held, first = [], "", 0
    for k, raw in enumerate(lines):
        line = raw.strip()
        if not held:
            first = k
        if line.endswith("\\"):
            held += line[:-1] + " "
            continue
        out.append((first, held + line))
        held = ""
    return [(k, line.removeprefix("$ ")) for k, line in out if line and not line.startswith("#")]


def _uncommented(text: str) -> str:
    """``text`` up to its shell comment (a ``#`` at a word's start, outside quotes)."""
    quote = None
    for k, char in enumerate(text):
        if quote:
            quote = None if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char == "#" and (k == 0 or text[k - 1].isspace()):
            return text[:k]
    return text


def _commands(line: str) -> list[str]:
    """The commands of one shell line (``&&`` parts), each without its comment, runs of spaces made one."""
    found = []
    for part in line.split("&&"):
        text = " ".join(_uncommented(part).split())
        if COMMAND.match(text + " ") or HELPER.match(text):
            shlex.split(text)  # a command a shell can read
            found.append(text)
    return found


def documented_commands() -> list[Documented]:
    """Every command line of the pages' code blocks, in page order (a synopsis too: :func:`is_synopsis`)."""
    found = []
    for page in PAGES:
        name = page.relative_to(ROOT).as_posix()
        for lang, start, lines in _blocks(page):
            if lang in ("yaml", "yml"):
                for line in _yaml_steps(lines):
                    found += [Documented(text, f"{name}:{start} (CI step)") for text in _commands(line)]
            elif lang in ("", "bash", "sh", "shell", "console"):
                for k, line in _shell_lines(lines):
                    found += [Documented(text, f"{name}:{start + k}") for text in _commands(line)]
    return found


def is_synopsis(text: str) -> bool:
    """Whether ``text`` shows a command's form rather than a command: optional parts, alternatives, placeholders."""
    words = shlex.split(text)
    return any(w.startswith("[") or w.endswith("]") or w == "..." or "|" in w or PLACEHOLDER.match(w) for w in words[1:])
