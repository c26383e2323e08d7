"""One policy step, torch (in Python) vs the native Rust LSTM (through bilate_sim), side by
side in one run on the same model folder: `Policy.act` on the written-out LSTM step (the
default, `bilate.lstm_step`), on `nn.LSTM` (`written_out=False`), and native.
    .venv/bin/python bench/policy_step.py MODEL_DIR [STEPS]
"""

from __future__ import annotations

import sys
import time

import bilate_sim
import numpy as np
import torch
from bilate.policy import Policy


def timed(act, x: list[float], steps: int) -> np.ndarray:
    out = np.empty(steps)
    for i in range(steps):
        t = time.perf_counter_ns()
        act(x)
        out[i] = (time.perf_counter_ns() - t) / 1000.0
    return out


def main() -> None:
    model, steps = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 5000
    torch.set_num_threads(1)
    torch_policy = Policy.load(model)
    nn_lstm = Policy.load(model, written_out=False)
    native = bilate_sim.NativePolicy(model)
    x = [0.1, 0.6, 0.3, 0.0, 0.0, 0.0, 0.01, 0.02, 0.0]
    arr = np.asarray(x)
    for name, act in (
        ("torch", lambda _: torch_policy.act(arr)),
        ("nn.LSTM", lambda _: nn_lstm.act(arr)),
        ("native", native.act),
    ):
        t = timed(act, x, steps)
        print(
            f"{name:7s} p50 {np.percentile(t, 50):8.1f} us  p99 {np.percentile(t, 99):8.1f} us"
        )


if __name__ == "__main__":
    main()
