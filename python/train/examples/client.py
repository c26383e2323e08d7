"""Minimal policy client: answers every bilated state frame with a command.

Without --target it holds the slave where it is (θcmd = θs, θ̇cmd = 0, τcmd = 0); with
--target θ1,θ2,θ3 it commands that pose.
    .venv/bin/python python/train/examples/client.py [--prefix bilate/] [--target 0.2,0.7,0.4]
"""

from __future__ import annotations

import argparse
import time

import iceoryx2 as iox2

from bilate.frames import CommandFrame, StateFrame


def _wait_open(open_fn, timeout_s: float):
    """Call `open_fn` until the daemon has created the service, up to `timeout_s`."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return open_fn()
        except (iox2.PublishSubscribeOpenError, iox2.EventOpenError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.02)


def open_service(node: iox2.Node, name: str, payload: type, timeout_s: float = 10.0):
    """Open the publish-subscribe service of `payload` the daemon created."""
    service = node.service_builder
    return _wait_open(
        lambda: service(iox2.ServiceName.new(name)).publish_subscribe(payload).open(), timeout_s
    )


def open_event(node: iox2.Node, name: str, timeout_s: float = 10.0):
    """Open the event service of that name the daemon created."""
    service = node.service_builder
    return _wait_open(lambda: service(iox2.ServiceName.new(name)).event().open(), timeout_s)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prefix", default="bilate/")
    parser.add_argument("--target", type=lambda s: [float(x) for x in s.split(",")])
    args = parser.parse_args()
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().signal_handling_mode(iox2.SignalHandlingMode.Disabled)
    node = node.create(iox2.ServiceType.Ipc)
    state_service = open_service(node, args.prefix + "state", StateFrame)
    subscriber = state_service.subscriber_builder().create()
    publisher = open_service(node, args.prefix + "command", CommandFrame).publisher_builder()
    publisher = publisher.create()
    # One notification after each command wakes the daemon's I/O thread at once
    # (docs/ipc-contract.md); without it the command waits for the thread's next poll.
    notifier = open_event(node, args.prefix + "command").notifier_builder().create()
    print(f"client.py: connected to {args.prefix}state / {args.prefix}command", flush=True)
    while True:
        sample = subscriber.receive()
        if sample is None:
            time.sleep(0.0002)
            continue
        state = sample.payload().contents
        theta = args.target if args.target is not None else list(state.slave[:3])
        frame = CommandFrame.from_arrays(
            theta, [0.0] * 3, [0.0] * 3, seq=state.seq, time_ns=state.time_ns, episode=state.episode
        )
        publisher.send_copy(frame)
        notifier.notify()


if __name__ == "__main__":
    main()
