"""`bilate collect`: demonstrations kept only when they succeed, with a summary of why the
others were discarded."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from bilate.collect import CollectConfig, CollectError, collect


def test_collect_keeps_successful_4ch_demonstrations(tmp_path: Path):
    out = tmp_path / "demos"
    s = collect(
        CollectConfig(method="4ch", out=out, foods=("salad1",), trials_per_food=2), progress=False
    )
    files = sorted(p.name for p in out.glob("*.mcap"))
    assert files == ["salad1-00000.mcap", "salad1-00001.mcap"]
    assert s["kept"] == 2 and s["foods"]["salad1"]["kept"] == 2
    assert json.loads((out / "collect.json").read_text())["kept"] == 2
    assert not (out / ".partial").exists()


def test_collect_counts_discarded_trials_and_their_reasons(tmp_path: Path):
    # Position-symmetric demonstrations of the light salad mostly fail (docs/sim.md).
    out = tmp_path / "possym"
    s = collect(
        CollectConfig(
            method="possym", out=out, foods=("salad1",), trials_per_food=1, max_attempts_per_food=3
        ),
        progress=False,
    )
    f = s["foods"]["salad1"]
    assert f["kept"] + f["discarded"] <= 3
    assert sum(f["reasons"].values()) == f["discarded"]
    assert len(list(out.glob("*.mcap"))) == f["kept"]


def test_keep_failures_keeps_every_attempt_and_still_counts_the_failures(tmp_path: Path):
    # DAgger labels: failed attempts are kept too, exactly trials_per_food per food.
    out = tmp_path / "all"
    s = collect(
        CollectConfig(
            method="possym", out=out, foods=("salad1",), trials_per_food=3, keep_failures=True
        ),
        progress=False,
    )
    f = s["foods"]["salad1"]
    files = sorted(p.name for p in out.glob("*.mcap"))
    assert files == [f"salad1-{k:05d}.mcap" for k in range(3)]
    assert f["kept"] == 3 and f["discarded"] == 0 and s["discarded"] == 0
    assert f["failed"] == sum(f["reasons"].values())
    assert s["success_rate"] == pytest.approx((3 - f["failed"]) / 3)


def test_bad_collect_input_is_refused(tmp_path: Path):
    with pytest.raises(CollectError, match="cheesecake"):
        CollectConfig(method="4ch", out=tmp_path, foods=("cheesecake",))
    with pytest.raises(CollectError, match="method"):
        CollectConfig(method="5ch", out=tmp_path)
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "bilate.cli",
            "collect",
            "--method",
            "4ch",
            "--foods",
            "nope",
            "--out",
            str(tmp_path / "x"),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "nope" in done.stderr
