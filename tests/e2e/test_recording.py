"""Recording: `bilated sim --out` files read with the `mcap` library (the same one Foxglove's
Python tools use), truncation and recovery with CRC validation, self-describing metadata,
and the dataset loader on recorded trials."""

from __future__ import annotations

import itertools
import json
import random
import subprocess
from pathlib import Path

from bilate.dataset import load_trials
from bilate.recording import MessageDecoder
from conftest import bilated, record, run_sim
from mcap.reader import make_reader


def _messages(path: Path, validate: bool = False) -> dict[str, list[tuple[int, dict]]]:
    out: dict[str, list[tuple[int, dict]]] = {}
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=validate)
        decoder = MessageDecoder()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append(
                (message.log_time, decoder.as_dict(schema, channel, message))
            )
            assert schema is not None
    return out


def test_a_recorded_trial_has_7000_ordered_samples_per_device_channel(recorded):
    path, summary = recorded
    assert summary["success"] and summary["samples"] == 7000
    msgs = _messages(path, validate=True)
    for topic in (
        "/slave/joints",
        "/master/joints",
        "/slave/torques",
        "/master/torques",
        "/slave/command",
        "/world",
    ):
        times = [t for t, _ in msgs[topic]]
        assert len(times) == 7000, topic
        assert all(b > a for a, b in itertools.pairwise(times)), (
            f"{topic} log times not monotonic"
        )
    first = msgs["/slave/joints"][0][1]["joints"]
    assert [j["name"] for j in first] == ["joint1", "joint2", "joint3"]
    assert set(first[0]) == {"name", "position", "velocity", "effort"}


def test_state_frames_and_joint_channels_agree_bit_for_bit(recorded, tmp_path: Path):
    # An autonomous replay of the demonstration has a state frame every 20 ms; the frame the
    # policy saw and the joints channel hold the same estimates, written by different
    # encoders, and must agree exactly.
    path, _ = recorded
    out = tmp_path / "auto.mcap"
    done = run_sim(
        "--scenario",
        str(Path(__file__).resolve().parents[2] / "scenarios/salad1.toml"),
        "--method",
        "autonomous",
        "--replay",
        str(path),
        "--seed",
        "3",
        "--out",
        str(out),
    )
    assert json.loads(done.stdout)["success"]
    msgs = _messages(out)
    joints = {t: m["joints"] for t, m in msgs["/slave/joints"]}
    frames = msgs["/frames/state"]
    assert len(frames) == 350
    # Every command takes effect 20 ms after its state: the last one falls after the trial.
    assert len(msgs["/frames/command"]) == 349
    for t, frame in frames:
        j = joints[frame["time_ns"]]
        assert frame["slave"][:3] == [x["position"] for x in j]
        assert frame["slave"][6:] == [x["effort"] for x in j]


def test_truncated_files_recover_into_valid_files(recorded, tmp_path: Path):
    path, _ = recorded
    data = path.read_bytes()
    rng = random.Random(20)
    kept = []
    for i, cut in enumerate(sorted(rng.randrange(64, len(data)) for _ in range(20))):
        cut_file = tmp_path / f"cut-{i}.mcap"
        cut_file.write_bytes(data[:cut])
        out = tmp_path / f"rec-{i}.mcap"
        done = subprocess.run(
            [str(bilated()), "recover", str(cut_file), str(out)],
            check=False,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert done.returncode == 0, done.stderr
        n = sum(len(v) for v in _messages(out, validate=True).values())
        kept.append(n)
    assert kept == sorted(kept), "later cuts keep at least as many messages"
    assert kept[-1] > 0


def test_the_file_metadata_reproduces_the_run(recorded, tmp_path: Path):
    path, summary = recorded
    with path.open("rb") as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a.data for a in reader.iter_attachments()}
    run = meta["bilate.run"]
    scenario = tmp_path / "scenario.toml"
    scenario.write_bytes(attachments["scenario.toml"])
    again = run_sim(
        "--scenario", str(scenario), "--method", run["method"], "--seed", run["seed"]
    )
    assert json.loads(again.stdout)["hash"] == summary["hash"]


def test_the_dataset_loader_reads_three_recorded_trials(tmp_path: Path):
    for seed in (1, 2, 3):
        record(tmp_path, "pasta.toml", seed)
    data = load_trials(tmp_path, "sm-4ch", val_fraction=0.0)
    x, y = data.train.x, data.train.y
    assert tuple(x.shape) == (60, 349, 9) and tuple(y.shape) == (60, 349, 9)
    assert float(x.min()) >= -1.0 - 1e-6 and float(x.max()) <= 1.0 + 1e-6
    assert float(x.min()) < -0.99 and float(x.max()) > 0.99
    wo = load_trials(tmp_path, "sm-wo-force", val_fraction=0.0)
    assert wo.train.x.shape[-1] == 6


def test_bad_scenarios_exit_2_with_one_line(tmp_path: Path):
    cases = {
        "unknown.toml": 'name = "x"\n[food]\nname = "pasta"\n[world]\nplate_rasie_m = 0.02\n',
        "negative.toml": 'name = "x"\n[food]\nname = "pasta"\nmass_kg = -0.1\n',
        "missing-food.toml": 'name = "x"\n[food]\nname = "cheesecake"\n',
    }
    expect = {
        "unknown.toml": "plate_rasie_m",
        "negative.toml": "food.mass_kg",
        "missing-food.toml": "cheesecake",
    }
    for name, text in cases.items():
        f = tmp_path / name
        f.write_text(text)
        done = run_sim("--scenario", str(f), "--method", "hold", check=False)
        assert done.returncode == 2, name
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and expect[name] in lines[0], done.stderr
