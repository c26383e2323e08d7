"""The policy host: subscribes to bilated's `state` frames over iceoryx2 shared memory and
answers each with a `command` frame from a trained policy. A process of its own, so it can
never block the daemon's 1 kHz loop; the daemon's watchdog holds the slave when answers
stop. The LSTM state is carried across frames and reset when the episode changes.

Backends: `torch` runs the exported model in torch (one thread) in this process; `native`
runs the same files in the Rust LSTM of `crates/policy` through `bilate_sim`. Departure
from DESIGN §5: the host is a Python process using the `iceoryx2` package, not torch
embedded in a Rust host through PyO3 — the daemon meets it over shared memory either way.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class ServeError(Exception):
    """Bad policy-host input (one line, exit code 2)."""


@dataclass
class ServeConfig:
    """What to serve."""

    model: Path
    """Model folder (model.json + model.safetensors)."""
    prefix: str = "bilate/"
    """Service name prefix of the daemon (its `ipc.prefix`)."""
    backend: str = "torch"
    """Inference backend: `torch` (the exported model in torch) or `native` (the Rust LSTM
    of `crates/policy` through `bilate_sim.NativePolicy`, same files)."""
    connect_timeout_s: float = 10.0
    """How long to wait for the daemon's services to appear [s]."""
    max_frames: int = 0
    """Stop after answering this many frames (0: until SIGTERM/SIGINT)."""

    def __post_init__(self) -> None:
        if self.backend not in ("torch", "native"):
            raise ServeError(f"backend must be torch or native, got '{self.backend}'")
        if not self.prefix or any(c.isspace() for c in self.prefix):
            raise ServeError(f"prefix must be non-empty without spaces, got '{self.prefix}'")


def _open(iox2, node, name: str, payload: type, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            builder = node.service_builder(iox2.ServiceName.new(name))
            return builder.publish_subscribe(payload).open()
        except iox2.PublishSubscribeOpenError as exc:
            if time.monotonic() > deadline:
                raise ServeError(f"service {name} not found: is bilated running?") from exc
            time.sleep(0.02)


def serve(config: ServeConfig) -> dict:
    """Answers state frames until stopped; returns counters."""
    import iceoryx2 as iox2
    import torch

    from bilate.frames import CommandFrame, StateFrame
    from bilate.policy import Policy

    torch.set_num_threads(1)  # one step at a time: more threads only add latency
    if config.backend == "native":
        import bilate_sim

        try:
            policy = bilate_sim.NativePolicy(str(config.model))
        except ValueError as exc:
            raise ServeError(str(exc)) from exc
    else:
        policy = Policy.load(config.model)
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().signal_handling_mode(iox2.SignalHandlingMode.Disabled)
    node = node.create(iox2.ServiceType.Ipc)
    state_service = _open(iox2, node, config.prefix + "state", StateFrame, config.connect_timeout_s)
    subscriber = state_service.subscriber_builder().create()
    command_service = _open(
        iox2, node, config.prefix + "command", CommandFrame, config.connect_timeout_s
    )
    publisher = command_service.publisher_builder().create()
    stop = {"now": False}

    def _stop(_signum, _frame) -> None:
        stop["now"] = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    print(
        f"bilate policy serve: {policy.method} on {config.prefix}state", file=sys.stderr, flush=True
    )
    answered, resets, episode, worst_ms = 0, 0, None, 0.0
    while not stop["now"] and (config.max_frames == 0 or answered < config.max_frames):
        sample = subscriber.receive()
        if sample is None:
            time.sleep(0.0002)
            continue
        state = sample.payload().contents
        if state.episode != episode:
            policy.reset()
            resets += 1
            episode = state.episode
        start = time.perf_counter()
        slave = [float(x) for x in state.slave]
        cmd = policy.act(np.asarray(slave) if config.backend == "torch" else slave)
        worst_ms = max(worst_ms, 1000 * (time.perf_counter() - start))
        frame = CommandFrame.from_vector(
            [float(x) for x in cmd], seq=state.seq, time_ns=state.time_ns, episode=state.episode
        )
        publisher.send_copy(frame)
        answered += 1
    return {
        "answered": answered,
        "episodes": resets,
        "worst_step_ms": worst_ms,
        "method": policy.method,
    }


def main_json(config: ServeConfig) -> str:
    """Serve and return the final counters as one JSON line."""
    return json.dumps(serve(config))
