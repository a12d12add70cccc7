"""``twin check-run`` on folders damaged after the run (issue 30 item 4): every file read back whole, a damaged one
named with what its reader said, a metrics.json that is no JSON object reported, never a traceback."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import twin
from tests.test_rig_description import _cli

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished 2 s run folder with every file (time series, MCAP log, Rerun recording)."""
    out = tmp_path_factory.mktemp("runs") / "run"
    twin.run_scenario(ROOT / "scenarios" / "default.toml", overrides=["duration='2 s'", "settle_time='1 s'"], out=out, record=True, plots=False)
    return out


def _copy(finished: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "run"
    shutil.copytree(finished, folder)
    return folder


def test_a_whole_folder_reads_back_complete(finished):
    code, out, err = _cli("check-run", str(finished))
    assert code == 0, err
    for name in ("timeseries.npz", "log.mcap", "recording.rrd"):
        assert f"{name}: complete" in out and "read back whole" in out


@pytest.mark.parametrize("name", ["timeseries.npz", "log.mcap", "recording.rrd"])
def test_a_file_cut_after_the_run_makes_the_folder_damaged(finished, tmp_path, name):
    folder = _copy(finished, tmp_path)
    path = folder / name
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    code, out, err = _cli("check-run", str(folder))
    assert code == 1 and "status damaged" in out and f"{name}: damaged:" in out, out + err
    assert "Traceback" not in err


@pytest.mark.parametrize("text", ["[1, 2]", "null", '"x"', "{not json", "\xff\xfe"], ids=["a list", "null", "a string", "broken", "not utf-8"])
def test_a_metrics_json_that_is_no_object_is_reported_not_a_traceback(finished, tmp_path, text):
    folder = _copy(finished, tmp_path)
    (folder / "metrics.json").write_bytes(text.encode("latin-1"))
    code, out, err = _cli("check-run", str(folder))
    assert code == 1 and "status damaged" in out and "metrics.json:" in out, out + err
    assert "Traceback" not in err
