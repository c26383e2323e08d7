"""The learning methods of the paper (Table III): their names, what each learns from and
predicts, and the arithmetic that follows from that. The one Python home of the method
vocabulary; the Rust side's is `bilateral::Method` (the same three names on command lines and
in model.json).

Methods (input → target, the target `horizon_s` after the input; slave θ1..3 [rad],
θ̇1..3 [rad/s], τres1..3 [N m] in the order of `bilate.frames`):

    sm-4ch       slave (θ, θ̇, τ)  9  →  master (θ, θ̇, τ)  9    demonstrations "4ch"
    ss-4ch       slave (θ, θ̇, τ)  9  →  slave  (θ, θ̇, τ)  9    demonstrations "4ch"
    sm-wo-force  slave (θ, θ̇)     6  →  master (θ, θ̇)     6    demonstrations "possym"

Residual base (DESIGN §5, a departure from the paper): a residual target is relative to
(θs, θ̇s, -τs) for sm-4ch (under 4ch θm ≈ θs and τm ≈ -τs), (θs, θ̇s, τs) for ss-4ch and
(θs, θ̇s) for sm-wo-force.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
import torch

from bilate.dataset_errors import DatasetConfigError

METHODS: tuple[str, ...] = ("sm-4ch", "ss-4ch", "sm-wo-force")
"""Learning methods of the paper (Table III), as written on command lines and in model.json;
also the name of the autonomous law `bilate_sim` runs a policy of that method under."""

LABELS: dict[str, str] = {
    "sm-wo-force": "SM-w/o-Force",
    "ss-4ch": "SS-4CH",
    "sm-4ch": "SM-4CH",
}
"""The paper's names of the methods (for tables and figures)."""

DATA_FOR: dict[str, str] = {"sm-4ch": "4ch", "ss-4ch": "4ch", "sm-wo-force": "possym"}
"""Method → the collection method (`bilate collect --method`) of its demonstrations (paper
§IV)."""

REPLAY_LAW: dict[str, str] = {"4ch": "sm-4ch", "possym": "sm-wo-force"}
"""Collection method → the autonomous law its recorded master is replayed under (the method
that learns from those demonstrations and predicts the master)."""

_ArrayT = TypeVar("_ArrayT", np.ndarray, torch.Tensor)


def parse_method(method: str, error: type[Exception] = DatasetConfigError) -> str:
    """`method` itself when it names one of `METHODS`; otherwise raises `error` with the
    message "unknown method 'x' (expected one of sm-4ch, ss-4ch, sm-wo-force)"."""
    if method not in METHODS:
        raise error(f"unknown method {method!r} (expected one of {', '.join(METHODS)})")
    return method


def input_dim(method: str) -> int:
    """Input (= target) dimension of a method: 9, or 6 for sm-wo-force."""
    return 6 if parse_method(method) == "sm-wo-force" else 9


def target_is_slave(method: str) -> bool:
    """Whether the method predicts the slave's own state (ss-4ch) rather than the master's."""
    return parse_method(method) == "ss-4ch"


def _residual_sign(method: str) -> np.ndarray:
    if method == "sm-4ch":
        return np.array([1.0] * 6 + [-1.0] * 3)
    return np.ones(input_dim(method))


def input_from_state(method: str, slave: _ArrayT) -> _ArrayT:
    """The model input from slave 9-vectors [..., 9] (θ, θ̇, τ): all 9, or θ, θ̇ for sm-wo-force."""
    return slave[..., : input_dim(method)]


def residual_base(method: str, x: _ArrayT) -> _ArrayT:
    """What a residual target is relative to, from raw (unnormalised) inputs [..., D].

    sm-4ch: (θs, θ̇s, -τs); ss-4ch: (θs, θ̇s, τs); sm-wo-force: (θs, θ̇s).
    The absolute prediction is `denormalised model output + residual_base(method, x)`.
    """
    sign = _residual_sign(method)
    if isinstance(x, torch.Tensor):
        return x * torch.as_tensor(sign, dtype=x.dtype, device=x.device)
    return x * sign
