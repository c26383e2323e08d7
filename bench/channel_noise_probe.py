"""A training probe (docs/experiment.md, fifteenth session): a `+hold-noise` model retrained with
input noise of its own size per channel (angles, velocities, torques; normalised units) instead of
one σ for all, on a finished quick run's demonstrations. Everything else is the quick protocol's
`+hold-noise` training (150 epochs, patience 25, lr 3e-3, batch 100, hold-mean target). With
0.2 0.2 0.2 it reproduces the run's own model (same best validation loss and epoch).

    .venv/bin/python bench/channel_noise_probe.py SIGMA_THETA SIGMA_DTHETA SIGMA_TAU OUT \\
        [METHOD [SEED [RUN]]]
    .venv/bin/bilate eval --model OUT --out OUT-paper

METHOD: sm-4ch (default), ss-4ch or sm-wo-force (its inputs have no torque); RUN: the quick
run's folder (default out/experiment-quick). A probe, not a remedy of the protocol: it
replaces `bilate.train.train_epoch`'s scalar σ with a per-channel one for this process only.
"""

from __future__ import annotations

import sys

import bilate.train as bt
import torch
from bilate.train_config import TrainConfig


class ChannelSigma:
    """Stands in for the scalar σ of `train_epoch`'s noise: `σ > 0` holds, `σ * eps` scales
    each input channel (the last axis) by its own σ."""

    def __init__(self, per_channel: list[float]) -> None:
        self.sigma = torch.tensor(per_channel, dtype=torch.float32)

    def __gt__(self, other: float) -> bool:
        return True

    def __mul__(self, eps: torch.Tensor) -> torch.Tensor:
        return eps * self.sigma


def main(argv: list[str]) -> int:
    if len(argv) < 4:
        print(
            "usage: channel_noise_probe.py SIGMA_THETA SIGMA_DTHETA SIGMA_TAU OUT"
            " [METHOD [SEED [RUN]]]",
            file=sys.stderr,
        )
        return 2
    s_theta, s_dtheta, s_tau = (float(a) for a in argv[:3])
    out = argv[3]
    method = argv[4] if len(argv) > 4 else "sm-4ch"
    seed = int(argv[5]) if len(argv) > 5 else 0
    run = argv[6] if len(argv) > 6 else "out/experiment-quick"
    demos = f"{run}/demos-possym" if method == "sm-wo-force" else f"{run}/demos-4ch"
    sigma = {
        9: ChannelSigma([s_theta] * 3 + [s_dtheta] * 3 + [s_tau] * 3),
        6: ChannelSigma([s_theta] * 3 + [s_dtheta] * 3),
    }
    original = bt.train_epoch

    def train_epoch(net, optimiser, tensors, lengths, order, per_step, noise=None):
        if noise is not None:
            noise = (sigma[tensors[0].shape[-1]], noise[1])
        return original(net, optimiser, tensors, lengths, order, per_step, noise)

    bt.train_epoch = train_epoch
    config = TrainConfig(
        method=method,
        epochs=150,
        patience=25,
        batch_size=100,
        lr=3e-3,
        seed=seed,
        device="cpu",
        val_fraction=0.2,
        target_mean_s=0.02,
        input_noise=0.2,  # switches the noise on; its size is `sigma`'s
    )
    bt.train(demos, out, config, progress=False, overwrite=True)
    print(f"trained {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
