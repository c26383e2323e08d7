"""`bilate train` on the command line: help, success JSON, one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import write_trial

from bilate.cli import main
from bilate.export import load_model


@pytest.fixture(scope="module")
def demos(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("cli_demos")
    for r in range(3):
        write_trial(folder / f"trial_{r:03d}.mcap", r, samples=1000)
    return folder


def test_train_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["train", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for flag in ("--method", "--data", "--out", "--epochs", "--seed", "--device", "--target"):
        assert flag in out
    assert "sm-wo-force" in out and "torchrun" in out


def test_train_writes_a_model_and_prints_its_summary(
    demos: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "model"
    argv = ["train", "--method", "ss-4ch", "--data", str(demos), "--out", str(out)]
    argv += ["--epochs", "2", "--seed", "3", "--lr", "0.005", "--target", "residual"]
    rc = main([*argv, "--device", "cpu", "--no-progress"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["model"] == str(out) and summary["epochs"] == 2 and summary["seed"] == 3
    header = load_model(out).header
    assert (header.method, header.target, header.training["lr"]) == ("ss-4ch", "residual", 0.005)


@pytest.mark.parametrize(
    ("case", "says"),
    [
        ("missing-folder", "no such folder"),
        ("empty-folder", "no *.mcap files"),
        ("corrupt-mcap", "bad.mcap"),
        ("unknown-method", "invalid choice: 'sm-9ch'"),
        ("no-data-flag", "--data"),
        ("bad-epochs", "epochs must be an int >= 1"),
        ("output-exists", "not empty"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], demos: Path, case: str, says: str
) -> None:
    (tmp_path / "empty").mkdir()
    (tmp_path / "corrupt").mkdir()
    (tmp_path / "corrupt" / "bad.mcap").write_bytes(b"\x89MCAP0\r\n truncated")
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "model.json").write_text("{}")
    data, method, extra = str(demos), "sm-4ch", ["--epochs", "1"]
    out = tmp_path / "model"
    if case == "missing-folder":
        data = str(tmp_path / "nope")
    elif case == "empty-folder":
        data = str(tmp_path / "empty")
    elif case == "corrupt-mcap":
        data = str(tmp_path / "corrupt")
    elif case == "unknown-method":
        method = "sm-9ch"
    elif case == "bad-epochs":
        extra = ["--epochs", "0"]
    elif case == "output-exists":
        out = tmp_path / "taken"
    argv = ["train", "--method", method, "--out", str(out), "--no-progress", *extra]
    if case != "no-data-flag":
        argv += ["--data", data]
    rc = main(argv)
    captured = capsys.readouterr()
    assert rc == 2
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("bilate: error: "), captured.err
    assert says in lines[0]
    assert captured.out == ""
    assert not (tmp_path / "model").exists()  # nothing half-written


def test_console_process_has_no_traceback(tmp_path: Path) -> None:
    argv = ["train", "--method", "sm-4ch", "--data", str(tmp_path / "nope")]
    proc = subprocess.run(
        [sys.executable, "-m", "bilate.cli", *argv, "--out", str(tmp_path / "m")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [f"bilate: error: {tmp_path / 'nope'}: no such folder"]
