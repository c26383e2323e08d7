"""The `bilate` CLI: JSON on success, one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from bilate import __version__
from bilate.cli import main


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"bilate {__version__}"


def test_dataset_info_prints_shapes_as_json(
    three_trials: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["dataset-info", str(three_trials), "--method", "sm-wo-force", "--val-fraction", "0"])
    assert rc == 0
    info = json.loads(capsys.readouterr().out)
    assert info["train"]["x"] == [60, 349, 6]
    assert info["val"]["sequences"] == 0
    assert len(info["normalization"]["input"]["offset"]) == 6


@pytest.mark.parametrize(
    "argv",
    [
        ["dataset-info", "{empty}", "--method", "sm-4ch"],  # no *.mcap
        ["dataset-info", "{corrupt}", "--method", "sm-4ch"],  # corrupt MCAP
        ["dataset-info", "{empty}", "--method", "sm-9ch"],  # unknown method
        ["no-such-command"],
        [],
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    (tmp_path / "empty").mkdir()
    (tmp_path / "corrupt").mkdir()
    (tmp_path / "corrupt" / "x.mcap").write_bytes(b"\x89MCAP0\r\ngarbage")
    argv = [a.format(empty=tmp_path / "empty", corrupt=tmp_path / "corrupt") for a in argv]
    rc = main(argv)
    captured = capsys.readouterr()
    assert rc == 2
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("bilate: error: ")
    assert captured.out == ""
    if len(argv) > 1 and argv[1].endswith("corrupt"):
        assert "x.mcap" in lines[0]


def test_console_process_exit_code_and_no_traceback(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "bilate.cli", "dataset-info", str(tmp_path), "--method", "ss-4ch"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [f"bilate: error: {tmp_path}: no *.mcap files"]
    assert "Traceback" not in proc.stderr
