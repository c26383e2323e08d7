"""`bilate policy serve` input checks (the end-to-end run is tests/e2e/test_policy_serve.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from bilate import serve
from bilate.serve import ServeConfig, ServeError, request_realtime


def test_bad_serve_configs_name_the_problem(tmp_path: Path):
    with pytest.raises(ServeError, match="backend"):
        ServeConfig(model=tmp_path, backend="onnx")
    with pytest.raises(ServeError, match="prefix"):
        ServeConfig(model=tmp_path, prefix="has space/")
    with pytest.raises(ServeError, match="sched_fifo_priority"):
        ServeConfig(model=tmp_path, sched_fifo_priority=100)


def test_a_missing_model_is_one_line_and_exit_2(tmp_path: Path):
    for backend in ("torch", "native"):
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "bilate.cli",
                "policy",
                "serve",
                "--model",
                str(tmp_path / "none"),
                "--backend",
                backend,
                # This test is about the model's line: no scheduling line where FIFO is refused.
                "--sched-fifo-priority",
                "0",
            ],
            capture_output=True,
            text=True,
            check=False,
            timeout=120,
        )
        assert done.returncode == 2, done.stderr
        assert done.stderr.count("\n") == 1 and "none" in done.stderr


def test_refused_sched_fifo_is_one_line_without_traceback(monkeypatch, capsys):
    def refuse(_pid, _policy, _param):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(serve.os, "sched_setscheduler", refuse)
    line = request_realtime(70)
    err = capsys.readouterr().err
    assert err == line + "\n"
    assert "SCHED_FIFO priority 70 not permitted" in line and "Traceback" not in err


def test_priority_zero_asks_for_nothing(monkeypatch, capsys):
    def forbidden(*_args):
        raise AssertionError("sched_setscheduler called for priority 0")

    monkeypatch.setattr(serve.os, "sched_setscheduler", forbidden)
    assert request_realtime(0) is None
    assert capsys.readouterr().err == ""


def test_sched_fifo_is_applied_where_permitted_else_said():
    # In a child process: the test runner must not run real-time itself.
    code = (
        "import os\n"
        "from bilate.serve import request_realtime\n"
        "line = request_realtime(3)\n"
        "print(line is None, os.sched_getscheduler(0) == os.SCHED_FIFO,"
        " os.sched_getparam(0).sched_priority)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    applied, fifo, priority = done.stdout.split()
    if applied == "True":
        assert (fifo, priority, done.stderr) == ("True", "3", "")
    else:
        assert fifo == "False" and done.stderr.count("\n") == 1
        assert "SCHED_FIFO priority 3" in done.stderr
