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
    scenario: str,
    drive: str,
    seeds: Sequence[int],
    out_dir: str | PathLike[str] | None = None,
) -> list[TrialResult]: ...
def check_scenario(scenario: str) -> str: ...

class NativePolicy:
    """The native Rust LSTM over a model folder (same files as the torch policy)."""

    def __init__(self, model_dir: str | PathLike[str]) -> None: ...
    @property
    def method(self) -> str: ...
    def reset(self) -> None: ...
    def act(self, slave: Sequence[float]) -> list[float]: ...
