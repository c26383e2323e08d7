"""Paper-size CPU training throughput (issue 6 benchmark; not a test).

    .venv/bin/python bench/train_throughput.py [--epochs 2] [--threads 0] [--device cpu]

Synthetic tensors of the paper's data shape: 80 trials x 20 phase offsets = 1600 sequences x
349 steps x 9 dims (a 7 s trial at 20 ms), the paper's model (2 LSTM layers x 50 + linear),
MSE, Adam, batch 100, through the training code's own epoch loop (`bilate.train.train_epoch`,
masked loss, index batches). One warm-up epoch, then `--epochs` timed epochs.

Reported: seconds per epoch over the 20-offset set, and the extrapolation to "1000 passes"
as issue 6 defines it: 1000 passes over the 80 trials' 350-step sequences where every
phase-offset copy counts as a pass, i.e. 1000 / 20 = 50 epochs over the 20-offset set
(target <= 5 min). For reference also the literal 1000 epochs over the 20-offset set.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import torch
from bilate.models import LstmModel, ModelConfig
from bilate.train import train_epoch

TRIALS = 80
PHASES = 20
STEPS = 349
DIMS = 9
BATCH = 100
PASSES = 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--epochs", type=int, default=2, help="timed epochs (after 1 warm-up)"
    )
    parser.add_argument(
        "--threads", type=int, default=0, help="torch CPU threads (0: torch's default)"
    )
    parser.add_argument("--device", default="cpu", help="cpu or cuda")
    args = parser.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    device = torch.device(args.device)

    torch.manual_seed(0)
    n = TRIALS * PHASES
    x = torch.rand(n, STEPS, DIMS, device=device) * 2 - 1
    y = torch.rand(n, STEPS, DIMS, device=device) * 2 - 1
    mask = torch.ones(n, STEPS, 1, device=device)
    lengths = torch.full((n,), STEPS, dtype=torch.long)
    model = LstmModel(ModelConfig()).to(device)
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-3)
    generator = torch.Generator().manual_seed(0)

    def epoch() -> float:
        order = torch.randperm(n, generator=generator)
        t0 = time.perf_counter()
        sums = train_epoch(model, optimiser, (x, y, mask), lengths, order, BATCH)
        float(sums[0])  # waits for the device
        return time.perf_counter() - t0

    epoch()  # warm-up
    times = [epoch() for _ in range(args.epochs)]
    per_epoch = min(times)
    epochs_for_passes = PASSES / PHASES
    result = {
        "device": str(device),
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "sequences": n,
        "steps": STEPS,
        "batch": BATCH,
        "optimiser_steps_per_epoch": -(-n // BATCH),
        "epoch_s": [round(t, 3) for t in times],
        "best_epoch_s": round(per_epoch, 3),
        "epochs_for_1000_passes": epochs_for_passes,
        "time_1000_passes_min": round(per_epoch * epochs_for_passes / 60, 2),
        "time_1000_epochs_of_20_offsets_min": round(per_epoch * PASSES / 60, 1),
        "target_min": 5.0,
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
