"""The policy host: subscribes to bilated's `state` frames over iceoryx2 shared memory and
answers each with a `command` frame from a trained policy. A process of its own, so it can
never block the daemon's 1 kHz loop; the daemon's watchdog holds the slave when answers
stop. The LSTM state is carried across frames and reset when the episode changes.

`bilate policy serve` runs the Rust host `bilate-policy-host` (crate `policy_host`, built by
`make policy-host`): `exec_rust_host` replaces this process with it (same pid, same flags),
torch embedded through PyO3 or the native Rust LSTM (DESIGN §5). `serve` below is the
Python host, kept as the fallback without the Rust build (`bilate policy serve --host
python`): the same protocol with the `iceoryx2` Python package.

Backends: `torch` runs the exported model in torch (one thread); `native` runs the same files
in the Rust LSTM of `crates/policy` (the Python host reaches it through `bilate_sim`).

Either host first asks for SCHED_FIFO (`ServeConfig.sched_fifo_priority`, below the daemon's
loop and I/O thread): a client at normal priority was starved for 2.7 s on a loaded machine
and lost 568 frames. Where that is not permitted it prints one line and runs at normal
priority. The Rust host inherits the policy across `exec` (and its threads from it).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bilate.repo import repo_root


class ServeError(Exception):
    """Bad policy-host input (one line, exit code 2)."""


BACKENDS: tuple[str, ...] = ("torch", "native")
"""Inference backends of the host, the default first."""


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
    sched_fifo_priority: int = 70
    """SCHED_FIFO priority (1-99) the host asks for, below the daemon's loop (`rt.priority`,
    80) and its I/O thread (79); 0: stay at normal priority. Not permitted (no CAP_SYS_NICE,
    no RLIMIT_RTPRIO): one line on stderr, and the host runs at normal priority."""

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ServeError(f"backend must be torch or native, got '{self.backend}'")
        if not 0 <= self.sched_fifo_priority <= 99:
            raise ServeError(
                f"sched_fifo_priority must be 0 (off) or 1-99, got {self.sched_fifo_priority}"
            )
        if not self.prefix or any(c.isspace() for c in self.prefix):
            raise ServeError(f"prefix must be non-empty without spaces, got '{self.prefix}'")


HOST_BINARY = "bilate-policy-host"
"""The Rust policy host's executable (crate `policy_host`)."""


def find_rust_host() -> Path:
    """The Rust host: `$BILATE_POLICY_HOST`, else the newest of the repository's
    `target/{debug,release}/bilate-policy-host`, else `bilate-policy-host` on PATH."""
    env = os.environ.get("BILATE_POLICY_HOST")
    if env:
        path = Path(env)
        if not (path.is_file() and os.access(path, os.X_OK)):
            raise ServeError(
                f"BILATE_POLICY_HOST={env} is not an executable file: run `make policy-host`"
                " and point it at target/debug/bilate-policy-host, or use --host python"
            )
        return path
    built = [repo_root() / "target" / profile / HOST_BINARY for profile in ("debug", "release")]
    built = [p for p in built if p.is_file() and os.access(p, os.X_OK)]
    if built:
        return max(built, key=lambda p: p.stat().st_mtime)
    on_path = shutil.which(HOST_BINARY)
    if on_path:
        return Path(on_path)
    target = repo_root() / "target"
    raise ServeError(
        f"{HOST_BINARY} not found (no $BILATE_POLICY_HOST, no {target}/*/{HOST_BINARY},"
        " none on PATH): run `make policy-host`, or use --host python"
    )


def request_realtime(priority: int) -> str | None:
    """Puts this process's calling thread (and the threads and programs it starts later)
    under SCHED_FIFO at `priority`; 0 does nothing. Returns None when done (or not asked),
    else the one line it printed on stderr saying why not (no traceback)."""
    if priority == 0:
        return None
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:  # AttributeError: no SCHED_FIFO on this OS
        why = "not permitted" if isinstance(exc, PermissionError) else str(exc)
        line = (
            f"bilate policy serve: SCHED_FIFO priority {priority} {why}"
            f" ({type(exc).__name__}); the host runs at normal priority"
            " (grant CAP_SYS_NICE or raise RLIMIT_RTPRIO, or pass --sched-fifo-priority 0)"
        )
        print(line, file=sys.stderr, flush=True)
        return line
    return None


def exec_rust_host(config: ServeConfig) -> None:
    """Replaces this process with the Rust host serving `config` (never returns; same pid,
    so signals sent to this process reach the host). The host imports torch and `bilate`
    from this interpreter's venv (`--venv sys.prefix`). SCHED_FIFO is requested first
    (`request_realtime`): the policy survives `exec`."""
    host = find_rust_host()
    request_realtime(config.sched_fifo_priority)
    argv = [
        str(host),
        "serve",
        "--model",
        str(config.model),
        "--backend",
        config.backend,
        "--prefix",
        config.prefix,
        "--connect-timeout-s",
        repr(float(config.connect_timeout_s)),
        "--max-frames",
        str(config.max_frames),
    ]
    if sys.prefix != sys.base_prefix:
        argv += ["--venv", sys.prefix]
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(host, argv)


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


def _open_event(iox2, node, name: str, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return node.service_builder(iox2.ServiceName.new(name)).event().open()
        except iox2.EventOpenError as exc:
            if time.monotonic() > deadline:
                raise ServeError(f"event service {name} not found: is bilated running?") from exc
            time.sleep(0.02)


def serve(config: ServeConfig) -> dict:
    """The Python host (`--host python`): answers state frames until stopped; returns
    counters."""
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
    request_realtime(config.sched_fifo_priority)
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().signal_handling_mode(iox2.SignalHandlingMode.Disabled)
    node = node.create(iox2.ServiceType.Ipc)
    state_service = _open(iox2, node, config.prefix + "state", StateFrame, config.connect_timeout_s)
    subscriber = state_service.subscriber_builder().create()
    command_service = _open(
        iox2, node, config.prefix + "command", CommandFrame, config.connect_timeout_s
    )
    publisher = command_service.publisher_builder().create()
    # The `command` event: a notification after each command wakes the daemon's I/O thread
    # (`ipc.io_thread = true`; with the ports on the loop thread nobody listens, harmlessly).
    event = _open_event(iox2, node, config.prefix + "command", config.connect_timeout_s)
    notifier = event.notifier_builder().create()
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
        notifier.notify()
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
