"""`bilate show`: what it reads of a recorded trial, the pictures it writes, its bad inputs."""

from __future__ import annotations

import json
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

import bilate_sim
import numpy as np
import pytest
from PIL import Image

from bilate import show_figures
from bilate.cli import main
from bilate.repo import repo_root
from bilate.show import Scene, read_world

SCENARIOS = repo_root() / "scenarios"
PHASES_4CH = [
    "operator:descend",
    "operator:scoop",
    "partner:approach",
    "partner:push",
    "partner:press",
    "operator:lift",
    "partner:transport",
    "operator:transport",
    "operator:lower",
    "partner:release",
    "operator:unload",
    "partner:retreat",
    "operator:retreat",
]
"""What operator and partner go through in a successful 4ch salad trial, in order: the
partner presses, and the operator lifts when it feels the food and the press on the spoon it
holds off the plate (docs/sim.md)."""


@pytest.fixture(scope="module")
def trial(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """A recorded 7 s salad1 trial under 4ch teleoperation (a success) and its summary."""
    path = tmp_path_factory.mktemp("show") / "salad1.mcap"
    summary = bilate_sim.run_trial(
        str(SCENARIOS / "salad1.toml"), "teleop-4ch", seed=1, out=str(path)
    )
    return path, summary


def _copy(trial: tuple[Path, dict], folder: Path) -> Path:
    """The trial file copied into its own folder (so each test sees what it writes)."""
    return Path(shutil.copy(trial[0], folder / "trial.mcap"))


def test_read_world_has_every_sample_phases_in_order_and_the_verdict(
    trial: tuple[Path, dict],
) -> None:
    path, summary = trial
    assert summary["success"]
    world = read_world(path)
    assert world.n_samples == 7000 == summary["samples"]
    assert world.t_s[0] == 0.0 and world.t_s[-1] == pytest.approx(6.999)
    assert set(world.bodies) == {"spoon", "fork", "food"}
    assert all(p.shape == (7000, 3) and np.isfinite(p).all() for p in world.bodies.values())
    assert {"food-spoon", "food-fork", "spoon-plate"} <= set(world.contacts)
    assert [f"{p.actor}:{p.name}" for p in world.phases] == PHASES_4CH
    assert all(a.t_s <= b.t_s for a, b in zip(world.phases, world.phases[1:], strict=False))
    assert world.verdict == "success" and world.failure_t_s is None
    assert world.metadata["scenario_name"] == "salad1" and world.scene.source == "scenario.toml"
    # Geometry derived from scenario.toml matches what the judge saw: the spoon starts over
    # plate A, the food ends over plate B's flat, and the food-spoon contact carries the
    # food all through the transport.
    scene = world.scene
    assert scene.arc_angle(world.bodies["spoon"][0]) == pytest.approx(scene.theta_a_rad, abs=0.01)
    bx, bz = scene.plate_xz(scene.theta_b_rad)
    food_end = world.bodies["food"][-1]
    assert np.hypot(food_end[0] - bx, food_end[2] - bz) < scene.plate_radius_m
    start = next(p.t_s for p in world.phases if p.name == "transport")
    stop = next(p.t_s for p in world.phases if p.name == "lower")
    during = (world.t_s > start) & (world.t_s < stop)
    assert world.contacts["food-spoon"][during].min() > 0.0


def test_failed_trial_verdict_and_failure_time(tmp_path: Path) -> None:
    path = tmp_path / "pingpong.mcap"
    summary = bilate_sim.run_trial(
        str(SCENARIOS / "pingpong.toml"), "teleop-possym", seed=0, out=str(path)
    )
    world = read_world(path)
    assert not summary["success"]
    assert world.verdict == f"{summary['reason']} at {summary['time_s']:.3f} s"
    assert world.failure_t_s == pytest.approx(summary["time_s"], abs=1e-3)


def test_png_beside_the_trial_with_its_size_and_no_overwrite(
    trial: tuple[Path, dict], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _copy(trial, tmp_path)
    assert main(["show", str(path)]) == 0
    out = json.loads(capsys.readouterr().out)
    png = path.with_suffix(".png")
    assert out["out"] == str(png) and out["verdict"] == "success" and out["samples"] == 7000
    assert out["phases"] == PHASES_4CH
    with Image.open(png) as image:
        assert image.format == "PNG"
        w, h = show_figures.PNG_SIZE_IN
        assert image.size == (round(w * show_figures.PNG_DPI), round(h * show_figures.PNG_DPI))
    before = png.read_bytes()
    assert main(["show", str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and str(png) in err[0] and "--force" in err[0]
    assert png.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.mcap", "trial.png"]


def test_gif_has_the_frames_asked_for(
    trial: tuple[Path, dict], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _copy(trial, tmp_path)
    gif = tmp_path / "anim.gif"
    assert main(["show", str(path), "--out", str(gif), "--frames", "4"]) == 0
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.n_frames == 4
        w, h = show_figures.GIF_SIZE_IN
        assert image.size == (round(w * show_figures.GIF_DPI), round(h * show_figures.GIF_DPI))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim.gif", "trial.mcap"]


@pytest.mark.parametrize(
    ("case", "named"),
    [
        ("missing", "nope.mcap"),
        ("not-mcap", "notes.mcap"),
        ("truncated", "cut.mcap"),
        ("no-world", "joints-only.mcap"),
        ("extension", "trial.jpg"),
        ("frames-png", "trial.png"),
        ("frames-zero", "--frames 0"),
        ("no-folder", "no-such-dir"),
        ("directory", "adir"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    trial: tuple[Path, dict],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    trial_writer: Callable[..., Path],
    case: str,
    named: str,
) -> None:
    path = _copy(trial, tmp_path)
    argv = {
        "missing": [str(tmp_path / "nope.mcap")],
        "not-mcap": [str(tmp_path / "notes.mcap")],
        "truncated": [str(tmp_path / "cut.mcap")],
        "no-world": [str(tmp_path / "joints-only.mcap")],
        "extension": [str(path), "--out", str(tmp_path / "trial.jpg")],
        "frames-png": [str(path), "--frames", "5"],
        "frames-zero": [str(path), "--out", str(tmp_path / "a.gif"), "--frames", "0"],
        "no-folder": [str(path), "--out", str(tmp_path / "no-such-dir" / "a.png")],
        "directory": [str(tmp_path / "adir")],
    }[case]
    (tmp_path / "notes.mcap").write_text("not a recording\n")
    (tmp_path / "cut.mcap").write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    (tmp_path / "adir").mkdir()
    trial_writer(tmp_path / "joints-only.mcap", samples=20)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["show", *argv]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("bilate: error: ")
    assert named in lines[0] and captured.out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_gif_without_pillow_is_refused(
    trial: tuple[Path, dict],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    path = _copy(trial, tmp_path)
    monkeypatch.setitem(sys.modules, "PIL", None)  # `import PIL` raises ImportError
    assert main(["show", str(path), "--out", str(tmp_path / "a.gif")]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and "a.gif" in lines[0] and "pillow" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.mcap"]


def test_a_failure_while_drawing_leaves_no_file(
    trial: tuple[Path, dict], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _copy(trial, tmp_path)

    def half_then_fail(world: object, out: Path) -> Path:
        out.write_bytes(b"\x89PNG half")
        raise RuntimeError("disk full")

    monkeypatch.setattr(show_figures, "png", half_then_fail)
    with pytest.raises(RuntimeError, match="disk full"):
        main(["show", str(path)])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.mcap"]


def test_scene_from_scenario_and_its_defaults() -> None:
    raised = Scene.from_scenario({"world": {"plate_raise_m": 0.02, "table_y_m": -0.2}})
    assert raised.plate_top_y_m == pytest.approx(-0.2 + 0.012 + 0.02)
    assert "plate_distance_m" in raised.source  # the keys that took defaults are named
    bare = Scene.from_scenario({})
    assert bare.source == "defaults (no [world])"
    x, z = bare.plate_xz(bare.theta_b_rad)
    assert bare.arc_angle(np.array([x, 0.0, z])) == pytest.approx(bare.theta_b_rad)
    assert bare.arc_s(np.array([x, 0.0, z])) == pytest.approx(bare.arc_b_m)
