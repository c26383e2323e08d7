"""Shared pieces of the fault and soak tests: a policy model that is safe to serve, the
daemon and policy-host processes, and reading what the daemon recorded."""

from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch
from bilate.dataset import Normalizer
from bilate.export import ModelHeader, export_model
from bilate.models import LstmModel, ModelConfig
from bilate.recording import MessageDecoder
from conftest import bilated
from mcap.reader import make_reader

TAU_MAX_N_M = 0.45
"""The controller's torque saturation (bilateral::SafetyLimits default) [N m]."""
MS = 1_000_000


def still_model(folder: Path) -> Path:
    """An SM-4CH model that always predicts "stay where you are": residual target, zero
    head, zero-offset normalisation, so every command equals the slave's state (finite, in
    range, accepted by the daemon)."""
    torch.manual_seed(0)
    config = ModelConfig.for_method("sm-4ch", hidden_size=8)
    model = LstmModel(config).eval()
    with torch.no_grad():
        model.head.weight.zero_()
        model.head.bias.zero_()
    sample = np.random.default_rng(0).normal(size=(50, config.input_dim))
    symmetric = np.vstack([sample, -sample])  # mean exactly 0
    norm = Normalizer.fit(symmetric)
    header = ModelHeader(
        method="sm-4ch",
        target="residual",
        config=config,
        input_norm=norm,
        target_norm=norm,
        training={"test": "still"},
    )
    export_model(model, header, folder)
    return folder


def trained_model(root: Path) -> Path:
    """A paper-size SM-4CH model (root/model) trained for 2 epochs on one demonstration."""
    from bilate.collect import CollectConfig, collect
    from bilate.train import train
    from bilate.train_config import TrainConfig

    collect(
        CollectConfig(
            method="4ch", out=root / "demos", foods=("salad1",), trials_per_food=1
        ),
        progress=False,
    )
    train(
        root / "demos",
        root / "model",
        TrainConfig(method="sm-4ch", epochs=2, val_fraction=0.0),
        progress=False,
    )
    return root / "model"


def serve_argv(*args: str) -> list[str]:
    """The command line of `bilate policy serve ARGS` in this interpreter."""
    return [sys.executable, "-m", "bilate.cli", "policy", "serve", *args]


def unique_prefix(tag: str) -> str:
    return f"e2e-{tag}-{os.getpid()}-{time.monotonic_ns() % 10**9}/"


def daemon_config(tmp: Path, prefix: str, extra: str = "") -> Path:
    """Autonomous mode on the simulated devices, recording into tmp/rec."""
    cfg = tmp / "bilated.toml"
    cfg.write_text(
        f'[loop]\nmode = "autonomous"\nmethod = "sm-4ch"\n\n[ipc]\nprefix = "{prefix}"\n\n'
        "[rt]\nsched_fifo = false\nlock_memory = false\n\n"
        f'[recording]\nstart = true\ndir = "{tmp / "rec"}"\n\n{extra}'
    )
    return cfg


def start_daemon(config: Path, duration_s: float) -> subprocess.Popen:
    return subprocess.Popen(
        [str(bilated()), "run", "--config", str(config), "--duration", str(duration_s)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def start_host(model: Path, prefix: str, backend: str = "native") -> subprocess.Popen:
    """Starts `bilate policy serve` and waits (≤ 60 s) until it has connected."""
    host = subprocess.Popen(
        serve_argv("--model", str(model), "--prefix", prefix, "--backend", backend),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        ready, _, _ = select.select([host.stderr], [], [], 1.0)
        if ready and "bilate policy serve:" in host.stderr.readline():
            return host
        if host.poll() is not None:
            raise AssertionError(f"the policy host ended: {host.stderr.read()}")
    host.kill()
    raise AssertionError("the policy host never connected")


def finish_daemon(daemon: subprocess.Popen) -> dict:
    """Waits for the daemon's exit (0) and returns its JSON summary."""
    out, err = daemon.communicate(timeout=300)
    assert daemon.returncode == 0, err
    return json.loads([line for line in out.splitlines() if line.startswith("{")][-1])


def read_topics(tmp: Path, topics: list[str]) -> dict[str, list[dict]]:
    """The decoded messages of `topics` in every recording of tmp/rec, in log-time order."""
    out: dict[str, list[dict]] = {t: [] for t in topics}
    for f in sorted((tmp / "rec").glob("*.mcap")):
        with f.open("rb") as fh:
            decoder = MessageDecoder()
            for schema, channel, message in make_reader(fh).iter_messages(
                topics=topics
            ):
                out[channel.topic].append(decoder.as_dict(schema, channel, message))
    return out


def segments(sources: list[str]) -> list[tuple[str, int]]:
    """Runs of equal command sources: [(source, length in samples), ...]."""
    runs: list[tuple[str, int]] = []
    for s in sources:
        if runs and runs[-1][0] == s:
            runs[-1] = (s, runs[-1][1] + 1)
        else:
            runs.append((s, 1))
    return runs


def rss_kib(pid: int) -> int:
    """Resident set size of a process [KiB] (VmRSS)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError(f"no VmRSS for {pid}")
