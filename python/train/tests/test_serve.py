"""`bilate policy serve` input checks (the end-to-end run is tests/e2e/test_policy_serve.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from bilate.serve import ServeConfig, ServeError


def test_bad_serve_configs_name_the_problem(tmp_path: Path):
    with pytest.raises(ServeError, match="backend"):
        ServeConfig(model=tmp_path, backend="onnx")
    with pytest.raises(ServeError, match="prefix"):
        ServeConfig(model=tmp_path, prefix="has space/")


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
            ],
            capture_output=True,
            text=True,
            check=False,
            timeout=120,
        )
        assert done.returncode == 2, done.stderr
        assert done.stderr.count("\n") == 1 and "none" in done.stderr
