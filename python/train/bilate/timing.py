"""How a 20 ms policy's commands reach the 1 kHz loop in lock-step trials (DESIGN §5).

`TIMINGS` names the variants `bilate eval` and `bilate experiment` compare:

    zoh          the paper's: one policy step every 20 ms on the state of that instant, its
                 output applied 20 ms later and held (zero-order hold) for 20 ms
    interp       beyond the paper: the same 20 ms steps and latency, the applied command
                 moving linearly from the previous output to the new one over the 20 ms
    interleaved  beyond the paper: 20 copies of the recurrent state, each stepped every 20 ms
                 but 1 ms apart (as the 20 phase-offset training sequences are), so a fresh
                 prediction arrives every 1 ms; applied 20 ms = the horizon after its input,
                 with no hold. The native LSTM makes this cheap (20 steps per 20 ms).

The adapters turn a `Policy`-like object (`reset()`, `act(slave9) -> 9 floats`) into what
`bilate_sim.run_trial` calls, and give the (period_s, latency_s) to run it with.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

TIMINGS: tuple[str, ...] = ("zoh", "interp", "interleaved")
"""Known timing variants."""

PERIOD_S = 0.02
"""The policy period and horizon of the paper [s]."""
LOOP_PERIOD_S = 0.001
"""The control loop's period [s]."""
STEPS_PER_PERIOD = round(PERIOD_S / LOOP_PERIOD_S)


class StepPolicy(Protocol):
    """A policy stepped once per 20 ms."""

    def reset(self) -> None: ...

    def act(self, slave: Any) -> Sequence[float]: ...


def _floats(x: Sequence[float]) -> list[float]:
    return [float(v) for v in x]


class ZohAdapter:
    """The paper's timing: `run_trial(period_s=0.02, latency_s=0.02)` calls it every 20 ms."""

    period_s = PERIOD_S
    latency_s = PERIOD_S

    def __init__(self, policy: StepPolicy) -> None:
        self.policy = policy

    def reset(self) -> None:
        self.policy.reset()

    def act(self, slave: list[float]) -> list[float]:
        return _floats(self.policy.act(slave))


class InterpAdapter:
    """Called every 1 ms (latency 20 ms): the policy steps on every 20th call; between, the
    output moves linearly from the previous step's to the newest."""

    period_s = LOOP_PERIOD_S
    latency_s = PERIOD_S

    def __init__(self, policy: StepPolicy) -> None:
        self.policy = policy
        self.k = 0
        self.prev: np.ndarray | None = None
        self.new: np.ndarray | None = None

    def reset(self) -> None:
        self.policy.reset()
        self.k = 0
        self.prev = self.new = None

    def act(self, slave: list[float]) -> list[float]:
        phase = self.k % STEPS_PER_PERIOD
        self.k += 1
        if phase == 0:
            out = np.asarray(self.policy.act(slave), dtype=np.float64)
            self.prev = out if self.new is None else self.new
            self.new = out
        assert self.prev is not None and self.new is not None
        a = phase / STEPS_PER_PERIOD
        return _floats((1.0 - a) * self.prev + a * self.new)


class InterleavedAdapter:
    """Called every 1 ms (latency 20 ms): call k steps copy k mod 20 of the policy, so each
    copy sees its own 20 ms-spaced sequence."""

    period_s = LOOP_PERIOD_S
    latency_s = PERIOD_S

    def __init__(self, make_policy: Callable[[], StepPolicy]) -> None:
        self.copies = [make_policy() for _ in range(STEPS_PER_PERIOD)]
        self.k = 0

    def reset(self) -> None:
        for p in self.copies:
            p.reset()
        self.k = 0

    def act(self, slave: list[float]) -> list[float]:
        policy = self.copies[self.k % STEPS_PER_PERIOD]
        self.k += 1
        return _floats(policy.act(slave))


def periods(timing: str) -> tuple[float, float]:
    """(period_s, latency_s) that `bilate_sim` runs the adapter of `timing` with."""
    kinds = {"zoh": ZohAdapter, "interp": InterpAdapter, "interleaved": InterleavedAdapter}
    if timing not in kinds:
        raise ValueError(f"unknown timing '{timing}' (expected one of {', '.join(TIMINGS)})")
    return kinds[timing].period_s, kinds[timing].latency_s


def adapter(timing: str, make_policy: Callable[[], StepPolicy]) -> Any:
    """The adapter of `timing` over a fresh policy (or 20, for interleaved)."""
    if timing == "zoh":
        return ZohAdapter(make_policy())
    if timing == "interp":
        return InterpAdapter(make_policy())
    if timing == "interleaved":
        return InterleavedAdapter(make_policy)
    raise ValueError(f"unknown timing '{timing}' (expected one of {', '.join(TIMINGS)})")
