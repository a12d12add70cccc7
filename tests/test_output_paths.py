"""Output paths refused before anything runs (issue 30 item 5): a report file or a results folder under a regular file,
or a folder given where a file is expected, is one line naming the option, exit 2, nothing run."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.test_rig_description import _cli

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = str(ROOT / "scenarios" / "default.toml")
SHORT = ["--set", "duration='1 s'", "--set", "settle_time='0 s'"]


@pytest.mark.parametrize(
    "argv, option, cause",
    [
        (["run", SCENARIO, "--junit", "{file}/x.xml"], "--junit", "is a file, not a folder"),
        (["run", SCENARIO, "--junit", "{dir}"], "--junit", "is a folder, expected a file"),
        (["compare", SCENARIO, "--controllers", "closed", "--out", "{file}/cmp"], "--out", "is a file, not a folder"),
    ],
    ids=["junit under a file", "junit a folder", "compare under a file"],
)
def test_an_output_path_that_cannot_be_written_is_refused_before_the_run(tmp_path, argv, option, cause):
    regular = tmp_path / "afile"
    regular.write_text("x")
    argv = [a.format(file=regular, dir=tmp_path) for a in argv]
    code, out, err = _cli(*argv, "--out" if argv[0] == "run" else "--workers", str(tmp_path / "run") if argv[0] == "run" else "1", *SHORT)
    assert code == 2 and err.count("\n") == 1 and f"{option} " in err and cause in err, err
    assert not (tmp_path / "run").exists()


def test_twin_compare_reports_a_failing_column_and_exits_0(tmp_path, monkeypatch):
    """Issue 30 item 7: compare reports, it does not judge (docs/reliability.md and docs/controllers.md say so)."""
    import json

    (tmp_path / "law.py").write_text(
        "from twin.control import Controller\nclass Law(Controller):\n    def update(self, t, xs, xd, ps):\n        raise RuntimeError('no')\n"
    )
    monkeypatch.chdir(tmp_path)
    code, _, err = _cli("compare", SCENARIO, "--controllers", "closed,python:law.py:Law", "--out", str(tmp_path / "cmp"), "--workers", "1", *SHORT)
    assert code == 0, err
    rows = {r["controller"]: r for r in json.loads((tmp_path / "cmp" / "compare.json").read_text())}
    assert rows["closed"]["status"] == "completed" and rows["python:law.py:Law"]["status"] == "controller_error"
