"""The policy host end to end: `bilated run` (autonomous, the serving world) with
`bilate policy serve` attached answers every state frame; killing the host sends the
daemon to hold while its loop goes on."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from bilate.recording import MessageDecoder
from conftest import ROOT, bilated
from fault_rig import start_host, trained_model
from mcap.reader import make_reader


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return trained_model(tmp_path_factory.mktemp("serve"))


def _config(tmp: Path, prefix: str) -> Path:
    cfg = tmp / "bilated.toml"
    cfg.write_text(
        f'[loop]\nmode = "autonomous"\nmethod = "sm-4ch"\n\n[ipc]\nprefix = "{prefix}"\n\n'
        "[rt]\nsched_fifo = false\nlock_memory = false\n\n"
        f'[recording]\nstart = true\ndir = "{tmp / "rec"}"\n\n'
        '[backend]\nkind = "sim-touch"\n\n'
        f'[backend.sim_touch]\nscenario = "{ROOT / "scenarios/salad1.toml"}"\nseed = 1\n'
    )
    return cfg


def _sources(tmp: Path) -> list[str]:
    files = sorted((tmp / "rec").glob("*.mcap"))
    out = []
    for f in files:
        with f.open("rb") as fh:
            decoder = MessageDecoder()
            for schema, channel, message in make_reader(fh).iter_messages(
                topics=["/slave/command"]
            ):
                assert channel.topic == "/slave/command"
                out.append(decoder.as_dict(schema, channel, message)["source"])
    return out


@pytest.mark.parametrize("backend", ["torch", "native"])
def test_the_policy_host_drives_the_daemon_and_its_death_means_hold(
    model: Path, tmp_path: Path, backend: str
):
    prefix = f"e2e-serve-{backend}-{os.getpid()}-{time.monotonic_ns() % 10**9}/"
    daemon = subprocess.Popen(
        [
            str(bilated()),
            "run",
            "--config",
            str(_config(tmp_path, prefix)),
            "--duration",
            "14",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Wait until the host has loaded its model and connected, let it drive for 2.5 s, kill it.
    host = start_host(model, prefix, backend)
    time.sleep(2.5)
    host.send_signal(signal.SIGKILL)
    host.wait(timeout=30)
    out, err = daemon.communicate(timeout=120)
    assert daemon.returncode == 0, err
    status = json.loads([line for line in out.splitlines() if line.startswith("{")][-1])
    sources = _sources(tmp_path)
    assert len(sources) >= 13900, f"the loop kept running: {len(sources)} samples"
    assert sources.count("policy") > 1500, "the host's commands drove the slave"
    first_policy = sources.index("policy")
    last_policy = len(sources) - 1 - sources[::-1].index("policy")
    after = sources[last_policy + 1 :]
    assert after and set(after) <= {"hold", "safe_stop"}, "after the host died: hold"
    assert "hold" in after
    assert first_policy < last_policy
    assert status["status"]["commands_accepted"] > 50
