"""The Python half of the Rust policy host's torch backend (`policy_host/src/torch_backend.rs`).

`bilate-policy-host` embeds CPython, imports this module from the venv's `bilate` and calls
`load(folder)` once; everything after that is the host calling the returned callables at the
policy's rate. The conversion numpy ↔ Python floats stays here, where it is cheapest: the host
passes a tuple (or a list) of 9 floats and gets a list of 9 back.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
import torch

from bilate.policy import Policy


def load(
    folder: str,
) -> tuple[
    str,
    Callable[[Sequence[float]], list[float]],
    Callable[[], None],
    Callable[[Sequence[Sequence[float]]], list[int]],
]:
    """Loads the model folder; returns (method, act, reset, time_act).

    `act(xs)` is one policy step on the slave state `xs` (9 floats) returning the command
    (9 floats); `reset()` starts a new episode; `time_act(xss)` steps through `xss` and returns
    the nanoseconds of each `Policy.act` call alone (`time.perf_counter_ns`), for `bench`.
    Torch runs on one thread: one step at a time, more threads only add latency.
    """
    torch.set_num_threads(1)
    policy = Policy.load(folder)
    asarray, f64 = np.asarray, np.float64

    def act(xs: Sequence[float]) -> list[float]:
        return policy.act(asarray(xs, dtype=f64)).tolist()

    def time_act(xss: Sequence[Sequence[float]]) -> list[int]:
        out, clock = [], time.perf_counter_ns
        for xs in xss:
            x = asarray(xs, dtype=f64)
            start = clock()
            policy.act(x)
            out.append(clock() - start)
        return out

    return policy.method, act, policy.reset, time_act
