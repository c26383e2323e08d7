"""Type stubs of bilate_sim, the PyO3 bindings of bilate's simulated world."""

from collections.abc import Sequence
from os import PathLike
from typing import Protocol, TypedDict

__version__: str

class TrialResult(TypedDict):
    success: bool
    reason: str | None
    time_s: float
    peak_food_force_n: float
    peak_spoon_plate_n: float
    hash: str
    samples: int
    rejected_commands: int
    partner_transport_s: float

class SlavePolicy(Protocol):
    def act(self, slave: list[float]) -> Sequence[float]: ...

class BatchSlavePolicy(Protocol):
    """One policy for a whole batch: `reset(n)` (optional) before the first period, then
    `act_batch` once per policy period with the n slave 9-vectors (an ended trial repeats
    its last state; its answer is ignored) returning n commands of 6 or 9 numbers."""

    def act_batch(self, slaves: list[list[float]]) -> Sequence[Sequence[float]]: ...

def run_trial(
    scenario: str,
    drive: str,
    seed: int = 0,
    out: str | PathLike[str] | None = None,
    policy: SlavePolicy | None = None,
    law: str = "sm-4ch",
    period_s: float = 0.02,
    latency_s: float = 0.02,
    beta: float = 0.5,
) -> TrialResult: ...
def run_batch(
    scenario: str | PathLike[str] | Sequence[str | PathLike[str]],
    drive: str,
    seeds: Sequence[int],
    out_dir: str | PathLike[str] | None = None,
    policy: BatchSlavePolicy | Sequence[SlavePolicy | NativePolicy] | None = None,
    law: str = "sm-4ch",
    period_s: float = 0.02,
    latency_s: float = 0.02,
    beta: float = 0.5,
    threads: int = 0,
) -> list[TrialResult]:
    """len(seeds) trials stepped together (scenario: one file, or one per seed); with
    drive autonomous/shared-4ch one batch policy or one policy per trial; `threads` (0: all
    cores) run the trials between policy calls. Results are in seed order."""
def check_scenario(scenario: str) -> str: ...

class NativePolicy:
    """The native Rust LSTM over a model folder (same files as the torch policy)."""

    def __init__(self, model_dir: str | PathLike[str]) -> None: ...
    @property
    def method(self) -> str: ...
    def reset(self) -> None: ...
    def act(self, slave: Sequence[float]) -> list[float]: ...
