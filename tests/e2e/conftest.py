"""Shared fixtures of the cross-language end-to-end tests: the `bilated` binary and
recorded trials made with it."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"


def bilated() -> Path:
    """The bilated binary built by `make build` (override with $BILATED)."""
    path = Path(os.environ.get("BILATED", ROOT / "target" / "debug" / "bilated"))
    if not path.exists():
        pytest.fail(f"{path} missing: build it first (make build)")
    return path


def run_sim(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    """Runs `bilated sim ARGS --json`."""
    return subprocess.run(
        [str(bilated()), "sim", *args, "--json"],
        capture_output=True,
        text=True,
        check=check,
        timeout=600,
    )


def record(
    tmp: Path, scenario: str, seed: int, name: str | None = None
) -> tuple[Path, dict]:
    """Records one teleop-4ch trial; returns its file and JSON summary."""
    out = tmp / (name or f"{Path(scenario).stem}-{seed}.mcap")
    done = run_sim(
        "--scenario",
        str(SCENARIOS / scenario),
        "--method",
        "teleop-4ch",
        "--seed",
        str(seed),
        "--out",
        str(out),
    )
    return out, json.loads(done.stdout)


@pytest.fixture(scope="session")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """One recorded 7 s demonstration (salad1, seed 3)."""
    return record(tmp_path_factory.mktemp("rec"), "salad1.toml", 3)
