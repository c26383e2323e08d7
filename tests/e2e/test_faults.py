"""Faults of the policy host, with the real processes (issue 8): `bilated run` (autonomous,
simulated devices) driven by `bilate policy serve`, which is frozen with SIGSTOP for 200 ms,
then killed with SIGKILL mid-transport and replaced by a new host. Bad model files are
refused by the host before it connects.

Asserted from the daemon's recording (sample time, not wall time):
- the slave holds within the hold timeout each time the answers stop (the `hold` event comes
  60-62 ms after the state the last accepted command answered), and resumes when they come
  back: policy → hold → policy → hold → policy, no safe stop (its timeout is set to 20 s so
  the reconnect, which loads torch, stays within hold);
- the hold after SIGSTOP ends once the host runs again (bounded below by the stop, above
  generously: a loaded 2-core machine may be slow to reschedule the host);
- no torque spike: every motor torque of both devices, over the whole run, is within the
  saturation limit;
- the loop never missed a sample: one per 1 ms, all recorded.
"""

from __future__ import annotations

import itertools
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import safetensors.torch
from fault_rig import (
    MS,
    TAU_MAX_N_M,
    daemon_config,
    finish_daemon,
    read_topics,
    segments,
    start_daemon,
    start_host,
    still_model,
    unique_prefix,
)

DURATION_S = 14.0


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return still_model(tmp_path_factory.mktemp("still") / "model")


def _hold_latencies_ms(msgs: dict[str, list[dict]]) -> list[float]:
    """For each `hold:` stale event, how long after the state answered by the last command
    received before it the hold began [ms]."""
    state_time = {s["seq"]: s["time_ns"] for s in msgs["/frames/state"]}
    out = []
    for e in msgs["/events"]:
        if e["kind"] == "stale" and e["detail"].startswith("hold:"):
            earlier = [
                c["seq"] for c in msgs["/frames/command"] if c["time_ns"] < e["t_ns"]
            ]
            if earlier:
                out.append((e["t_ns"] - state_time[max(earlier)]) / MS)
    return out


def test_a_frozen_then_killed_policy_host_means_hold_then_resume_without_torque_spikes(
    model: Path, tmp_path: Path
):
    prefix = unique_prefix("faults")
    cfg = daemon_config(tmp_path, prefix, "[watchdog]\nsafe_stop_after_s = 20.0\n")
    daemon = start_daemon(cfg, DURATION_S)
    first = start_host(model, prefix)
    second = None
    try:
        time.sleep(2.0)
        first.send_signal(signal.SIGSTOP)
        time.sleep(0.2)
        first.send_signal(signal.SIGCONT)
        time.sleep(2.0)
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=30)
        time.sleep(0.5)
        second = start_host(model, prefix)
    finally:
        if first.poll() is None:
            first.kill()
    try:
        summary = finish_daemon(daemon)
    finally:
        if second is not None:
            second.send_signal(signal.SIGTERM)
            second.wait(timeout=30)
        if daemon.poll() is None:
            daemon.kill()
    status = summary["status"]
    msgs = read_topics(
        tmp_path,
        [
            "/slave/command",
            "/slave/torques",
            "/master/torques",
            "/frames/state",
            "/frames/command",
            "/events",
        ],
    )

    # Every period recorded, one sample per ms.
    n = int(DURATION_S * 1000)
    for topic in ("/slave/command", "/slave/torques", "/master/torques"):
        times = [m["t_ns"] for m in msgs[topic]]
        assert len(times) == n, topic
        assert all(b - a == MS for a, b in itertools.pairwise(times)), topic

    # No torque spike, in any period, on either device.
    worst = max(
        abs(t)
        for topic in ("/slave/torques", "/master/torques")
        for m in msgs[topic]
        for t in m["tau_motor"]
    )
    assert worst <= TAU_MAX_N_M, f"motor torque {worst} N m"

    # Policy, then hold (SIGSTOP), policy, hold (SIGKILL + reconnect), policy. A host that
    # stalls > 60 ms by itself on a loaded machine adds a short hold of its own: allowed, as
    # long as every hold ends in a resume; the two faults are the two longest holds.
    runs = segments([m["source"] for m in msgs["/slave/command"]])
    start = [s for s, _ in runs].index("policy")
    runs = runs[start:]
    assert {s for s, _ in runs} == {"policy", "hold"}, runs
    assert runs[0][0] == "policy" and runs[-1][0] == "policy", runs
    holds = [(i, length) for i, (s, length) in enumerate(runs) if s == "hold"]
    (i_frozen, frozen_hold_ms), (i_reconnect, reconnect_hold_ms) = sorted(
        sorted(holds, key=lambda h: -h[1])[:2]
    )
    # 200 ms frozen minus the 60 ms hold timeout ≈ 140 ms of hold; the upper bound only says
    # the host came back (rescheduling a stopped process can take a while on a busy VM).
    assert 100 <= frozen_hold_ms <= 3000, runs
    assert reconnect_hold_ms > frozen_hold_ms, (
        "the reconnect (a new process) takes longer"
    )
    assert (
        sum(n for s, n in runs[i_frozen + 1 : i_reconnect] if s == "policy") > 1000
    ), runs
    assert sum(n for s, n in runs[i_reconnect + 1 :] if s == "policy") > 500, runs
    assert status["stale_safe_stops"] == 0
    assert status["stale_holds"] == status["resumes"] == len(holds) >= 2
    # Each hold began within the timeout: 60 ms after the last answered state, on the next
    # 1 ms sample at the latest.
    latencies = _hold_latencies_ms(msgs)
    assert len(latencies) == len(holds) and all(60 < x <= 62 for x in latencies), (
        latencies
    )
    assert status["dropped_invalid"] == 0
    print(
        f"\nfaults: frozen-host hold {frozen_hold_ms} ms, reconnect hold {reconnect_hold_ms} ms,"
        f" holds {len(holds)}, hold latency {latencies} ms, worst motor torque {worst:.3f} N m"
    )


def _bad_models(root: Path, good: Path) -> dict[str, Path]:
    """A pickled payload, NaN weights and wrongly shaped weights, each in a model folder."""
    out = {}
    for kind in ("pickle", "nan", "shape"):
        folder = root / kind
        folder.mkdir()
        (folder / "model.json").write_bytes((good / "model.json").read_bytes())
        weights = safetensors.torch.load_file(str(good / "model.safetensors"))
        if kind == "pickle":
            (folder / "model.safetensors").write_bytes(
                pickle.dumps({"weights": "not these"})
            )
            continue
        if kind == "nan":
            weights["head.bias"][0] = float("nan")
        else:
            weights["head.weight"] = weights["head.weight"][:, :-1].contiguous()
        safetensors.torch.save_file(weights, str(folder / "model.safetensors"))
        out[kind] = folder
    out["pickle"] = root / "pickle"
    return out


def test_bad_model_files_are_refused_by_the_policy_host_before_it_connects(
    model: Path, tmp_path: Path
):
    bad = _bad_models(tmp_path, model)
    prefix = unique_prefix("badmodel")
    runs = {}
    for kind, folder in bad.items():
        for backend in ("torch", "native"):
            runs[(kind, backend)] = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "bilate.cli",
                    "policy",
                    "serve",
                    "--model",
                    str(folder),
                    "--prefix",
                    prefix,
                    "--backend",
                    backend,
                ],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
    expect = {"pickle": "pickle", "nan": "NaN", "shape": "head.weight"}
    for (kind, backend), p in runs.items():
        _, err = p.communicate(timeout=120)
        assert p.returncode == 2, (kind, backend, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1, (kind, backend, err)
        assert "model.safetensors" in lines[0] and expect[kind] in lines[0], lines[0]
        assert "bilate policy serve:" not in err, "it never connected"
