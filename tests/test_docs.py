"""The README front page and the docs/ pages stay true to the code they document, and to each other."""

from __future__ import annotations

import argparse
import glob
import re
import shlex
from pathlib import Path

import pytest

from twin.cli import build_parser
from twin.rig.channels import CHANNEL_NAMES
from twin.rig.params import TABLE_MARKERS, TABLE_PAGE, parameter_table
from twin.scenario import Scenario
from twin.scenario.metric_names import METRIC_NAMES

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"
PAGES = (README, *sorted(DOCS.glob("*.md")))
FRONT_PAGE_MAX_BYTES = 15 * 1024
PROSE_LINE_MAX = 200

FENCE = re.compile(r"^\s*```")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
COMMENT = re.compile(r"<!--.*?-->", re.DOTALL)
SEPARATOR = re.compile(r"^\|[\s:|-]+\|$")


def _page(name: str) -> str:
    return (DOCS / name).read_text()


def _prose(text: str) -> list[str]:
    """The lines outside fenced code blocks and HTML comments (tables included)."""
    lines, in_code = [], False
    for line in COMMENT.sub("", text).splitlines():
        if FENCE.match(line):
            in_code = not in_code
        elif not in_code:
            lines.append(line)
    return lines


def _code_blocks(text: str, lang: str = "bash") -> list[str]:
    """The lines of every fenced code block opened with ``lang``."""
    lines, inside = [], False
    for line in text.splitlines():
        if FENCE.match(line):
            inside = not inside and line.strip() == f"```{lang}"
        elif inside:
            lines.append(line.strip())
    return lines


def _section(text: str, heading: str) -> str:
    """The text under ``heading`` (a whole heading line) up to the next heading of the same or a higher level."""
    level = len(heading) - len(heading.lstrip("#"))
    start = text.index(f"\n{heading}\n") + 1
    following = re.compile(rf"^#{{1,{level}}} ", re.MULTILINE)
    match = following.search(text, start + len(heading) + 1)
    return text[start : match.start() if match else len(text)]


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    """The anchors of ``path``'s headings; a repeated heading gets ``-1``, ``-2``, ... as on GitHub."""
    anchors, seen = set(), {}
    for line in _prose(path.read_text()):
        if re.match(r"^#{1,6} ", line):
            slug = _slug(line.lstrip("#"))
            count = seen.get(slug, 0)
            anchors.add(slug if count == 0 else f"{slug}-{count}")
            seen[slug] = count + 1
    return anchors


def _table_rows(text: str) -> list[list[str]]:
    """The cells of each body row of the tables in ``text`` (header and separator rows left out)."""
    lines = [line.strip() for line in text.splitlines() if line.startswith("|")]
    rows = []
    for k, line in enumerate(lines):
        header = k + 1 < len(lines) and SEPARATOR.match(lines[k + 1])
        if not header and not SEPARATOR.match(line):
            rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows


def _schema_variants(key: str) -> dict[str, dict]:
    """``type`` -> JSON-schema properties of each variant of the scenario's ``excitation`` or ``controller`` union."""
    schema = Scenario.model_json_schema()
    mapping = schema["properties"][key]["discriminator"]["mapping"]
    return {kind: schema["$defs"][ref.rsplit("/", 1)[-1]]["properties"] for kind, ref in mapping.items()}


def _subcommands(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()):
    """(command path, its parser) for every ``twin`` subcommand, nested ones included."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name), sub
                yield from _subcommands(sub, (*prefix, name))


# --- the front page -------------------------------------------------------------------------------------------


def test_readme_opens_with_the_two_commands():
    lines = [line for line in README.read_text().splitlines() if line.startswith("python3 -m venv")]
    assert lines[0].endswith("twin run scenarios/default.toml")
    assert lines[1].endswith("python -m pytest -q")
    assert _code_blocks(README.read_text())[:2] == lines[:2], "the two commands open the README's first code block"


def test_readme_is_a_front_page_of_at_most_15_kb():
    size = len(README.read_bytes())
    assert size <= FRONT_PAGE_MAX_BYTES, f"README.md is {size} bytes; move detail into a docs/ page"


def test_readme_links_every_docs_page():
    linked = {(README.parent / target.split("#")[0]).resolve() for target in LINK.findall(COMMENT.sub("", README.read_text()))}
    missing = [page.name for page in DOCS.glob("*.md") if page.resolve() not in linked]
    assert not missing, f"docs pages the README does not link: {missing}"


def test_cli_at_a_glance_names_every_command_and_the_docs_every_option():
    glance = _section(README.read_text(), "## Command line at a glance")
    everything = "\n".join(page.read_text() for page in PAGES)
    for path, sub in _subcommands(build_parser()):
        if not any(isinstance(a, argparse._SubParsersAction) for a in sub._actions):
            assert f"twin {' '.join(path)}" in glance, f"`twin {' '.join(path)}` is missing from the README's command line at a glance"
        for action in sub._actions:
            for option in action.option_strings:
                if option.startswith("--") and option != "--help":
                    assert re.search(rf"{re.escape(option)}(?![\w-])", everything), f"`twin {' '.join(path)} {option}` is documented nowhere"


def _documented_commands() -> list[tuple[str, str]]:
    """(page, command) for each ``twin`` command line of a code block (every shell and CI block, synopses left out:
    :mod:`tests.docs_commands`), and each inline one in the README's tour."""
    from tests.docs_commands import documented_commands, is_synopsis

    found = [
        (doc.where, re.sub(r"^([A-Z_][A-Z0-9_]*=\S+\s+)*", "", doc.text))
        for doc in documented_commands()
        if not is_synopsis(doc.text) and re.match(r"^([A-Z_][A-Z0-9_]*=\S+\s+)*twin ", doc.text)
    ]
    tour = _section(README.read_text(), "## A five-minute tour")
    found += [("README.md tour", span) for span in re.findall(r"`(twin [^`]+)`", " ".join(_prose(tour)))]
    return found


@pytest.mark.parametrize(("page", "command"), _documented_commands())
def test_documented_commands_parse_and_name_existing_files(page, command):
    argv = shlex.split(command, comments=True)[1:]
    try:
        build_parser().parse_args(argv)
    except SystemExit as err:
        pytest.fail(f"{page}: `{command}` does not parse (exit {err.code})")
    from tests.test_docs_commands import TABLE, Skip

    if isinstance(TABLE.get(command), Skip):
        return  # the reader's own files (tests/test_docs_commands.py says why each is not run)
    for arg in argv:
        if arg.endswith(".toml"):
            assert glob.glob(str(ROOT / arg)), f"{page}: `{command}` names {arg}, which does not exist"


# --- the docs pages -------------------------------------------------------------------------------------------


def test_parameter_table_in_its_docs_page_matches_the_defaults():
    assert TABLE_PAGE == DOCS / "thesis.md"
    text = TABLE_PAGE.read_text()
    start = text.index(TABLE_MARKERS[0]) + len(TABLE_MARKERS[0])
    end = text.index(TABLE_MARKERS[1])
    assert text[start:end].strip() == parameter_table().strip(), "regenerate with: python -m twin.rig.params --docs"


def test_record_format_table_is_the_registry():
    """docs/records.md's format table is :func:`twin.measured.formats.docs_table`, row for row."""
    from twin.measured.formats import docs_table

    assert docs_table() in (DOCS / "records.md").read_text()


def test_excitation_keys_in_the_scenario_page_are_the_models():
    """docs/scenarios.md's key table is :func:`twin.excitation.keys_table`: units and defaults cannot drift from the code."""
    from twin.excitation import KEYS_MARKERS, keys_table

    text = (DOCS / "scenarios.md").read_text()
    start, end = text.index(KEYS_MARKERS[0]) + len(KEYS_MARKERS[0]), text.index(KEYS_MARKERS[1])
    assert text[start:end].strip() == keys_table().strip()


def test_scenario_page_documents_every_top_level_key_and_excitation():
    page = _page("scenarios.md")
    for key in Scenario.model_fields:
        assert re.search(rf"(^|[\s`\[]){key}([\s`\].=]|$)", page, re.MULTILINE), f"scenario key {key!r} is missing from docs/scenarios.md"
    from twin.excitation import KEYS_MARKERS

    summary = _section(page, "## Excitations").split(KEYS_MARKERS[0])[0]  # the types' table (the keys' table: below)
    rows = {row[0].strip("`"): row[1] for row in _table_rows(summary)}
    variants = _schema_variants("excitation")
    assert set(rows) == set(variants), "the excitation table's types differ from the scenario schema's"
    for kind, props in variants.items():
        for key in set(props) - {"type", "ramp_time"}:
            assert re.search(rf"\b{key}\b", rows[kind]), f"excitation {kind!r}: key {key!r} is missing from its row"
    assert "`ramp_time`" in _section(page, "## Excitations")


def test_controller_page_documents_every_type_and_key():
    page = _page("controllers.md")
    table = {kind.strip("` ") for row in _table_rows(_section(page, "## Laws and keys")) for kind in row[0].split(",")}
    variants = _schema_variants("controller")
    assert table == set(variants), "the controller table's types differ from the scenario schema's"
    for kind, props in variants.items():
        for key in set(props) - {"type"}:
            assert f"`{key}`" in page, f"controller {kind!r}: key {key!r} is missing from docs/controllers.md"


def test_outputs_page_lists_every_metric_and_channel():
    page = _page("outputs.md")
    metrics, channels = _section(page, "## `metrics.json`"), _section(page, "## `timeseries.npz`")
    assert [m for m in METRIC_NAMES if f"`{m}`" not in metrics] == [], "metrics missing from docs/outputs.md"
    assert [c for c in CHANNEL_NAMES if f"`{c}`" not in channels] == [], "channels missing from docs/outputs.md"


# --- every page -----------------------------------------------------------------------------------------------


def _links() -> list[tuple[str, str]]:
    return [
        (page.relative_to(ROOT).as_posix(), target)
        for page in PAGES
        for line in _prose(page.read_text())
        for target in LINK.findall(re.sub(r"`[^`]*`", "", line))
    ]


@pytest.mark.parametrize(("page", "target"), _links())
def test_relative_links_resolve(page, target):
    if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # https:, mailto: ...
        return
    file, _, anchor = target.partition("#")
    path = (ROOT / page).parent / file if file else ROOT / page
    assert path.exists(), f"{page}: link to {target} points to no file"
    if anchor:
        assert path.suffix == ".md", f"{page}: anchor {target} into a file that is not markdown"
        assert anchor in _anchors(path), f"{page}: {path.name} has no heading for #{anchor}"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_long_prose_lines(page):
    long = [line[:60] for line in _prose(page.read_text()) if len(line) > PROSE_LINE_MAX and not line.lstrip().startswith("|")]
    assert not long, f"{page.name}: prose lines over {PROSE_LINE_MAX} characters (wrap at ~110): {long}"


def test_the_python_api_page_names_every_argument_of_run_scenario_and_every_attribute_of_run():
    """Issue 29: docs/python-api.md lagged the code; now it cannot: every parameter of ``twin.run_scenario`` is a row of
    its table, every public attribute of ``twin.Run`` a row of the Run table."""
    import dataclasses
    import inspect

    import twin
    from twin.files.run_record import Run

    page = (ROOT / "docs" / "python-api.md").read_text()
    for name in inspect.signature(twin.run_scenario).parameters:
        assert f"| `{name}` |" in page, f"docs/python-api.md: run_scenario's argument {name} has no row"
    for name in sorted({n for n in dir(Run) if not n.startswith("_")} | {f.name for f in dataclasses.fields(Run)}):
        assert re.search(rf"^\| [^|]*`{name}(\(\))?`", page, re.M), f"docs/python-api.md: Run.{name} has no row"


def test_every_out_default_is_documented_where_its_command_is():
    """Issue 28 item 9: where a command writes when ``--out`` is not given (its help's ``(default: ...)``) is said in the
    docs, on the page that documents the command (docs/cli.md lists them all too, or the command's own page)."""
    pages = {
        ("characterize",): "validation.md",
        ("calibrate",): "validation.md",
        ("validate",): "validation.md",
        ("replay",): "records.md",
        ("fit",): "records.md",
        ("design", "hinf"): "controllers.md",
        ("design", "smc"): "controllers.md",
        ("compare",): "controllers.md",
        ("sweep",): "sweeps.md",
        ("iterate",): "iterate.md",
        ("rig", "show"): "cli.md",
        ("linearize",): "cli.md",
        ("run",): "outputs.md",
        ("diff",): "cli.md",
        ("records", "map"): "records.md",
    }
    found = {}
    for path, sub in _subcommands(build_parser()):
        for action in sub._actions:
            if "--out" in action.option_strings:
                default = re.search(r"\(default: ([^);]*)", action.help or "")
                assert default, f"twin {' '.join(path)} --out: its help says no default"
                found[path] = default.group(1).split("<")[0].rstrip("-").replace("print it", "prints the map without `--out`")
    assert set(found) == set(pages), "a command with --out is missing from this test's table of pages"
    for path, default in found.items():
        assert default in _page(pages[path]), f"twin {' '.join(path)}: its --out default {default!r} is not in docs/{pages[path]}"
