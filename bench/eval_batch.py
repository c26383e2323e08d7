"""Evaluation of the paper's 60 trials (12 conditions × 5 seeds) of one model, side by side
in one run: one trial at a time (a `run_trial` call each, torch stepped per trial) against
one `run_batch` call (a batched torch step per 20 ms for all 60; the world stepped on 1 and
on all cores), and the native LSTM per trial inside the batch. Checks the runs are equal.
    .venv/bin/python bench/eval_batch.py MODEL_DIR
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import bilate_sim
import torch
from bilate.evaluate import PAPER_CONDITIONS
from bilate.export import load_model, read_header
from bilate.policy import BatchPolicy, Policy
from bilate.timing import ZohAdapter

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def main() -> None:
    model = Path(sys.argv[1])
    torch.set_num_threads(1)
    law = read_header(model).method
    loaded = load_model(model)
    trials = [
        (str(SCENARIOS / f"{stem}.toml"), 1000 + 100 * i + k)
        for i, (_, stem) in enumerate(PAPER_CONDITIONS)
        for k in range(5)
    ]
    paths, seeds = [p for p, _ in trials], [s for _, s in trials]

    def one_by_one() -> list[dict]:
        return [
            bilate_sim.run_trial(
                p, "autonomous", seed=s, law=law, policy=ZohAdapter(Policy(loaded))
            )
            for p, s in trials
        ]

    def batch(threads: int) -> list[dict]:
        policy = BatchPolicy(loaded)
        return bilate_sim.run_batch(
            paths, "autonomous", seeds, law=law, policy=policy, threads=threads
        )

    def native_batch() -> list[dict]:
        policies = [bilate_sim.NativePolicy(str(model)) for _ in trials]
        return bilate_sim.run_batch(
            paths, "autonomous", seeds, law=law, policy=policies
        )

    runs = {}
    for name, fn in (
        ("torch, one trial at a time", one_by_one),
        ("torch, one batch, 1 thread", lambda: batch(1)),
        ("torch, one batch, all cores", lambda: batch(0)),
        ("native, one batch, all cores", native_batch),
    ):
        t = time.perf_counter()
        runs[name] = fn()
        print(f"{name:30s} {time.perf_counter() - t:6.2f} s", flush=True)
    ref = [r["hash"] for r in runs["torch, one trial at a time"]]
    for name, res in runs.items():
        same = sum(a == r["hash"] for a, r in zip(ref, res, strict=True))
        ok = sum(r["success"] for r in res)
        print(f"{name:30s} runs equal to one-at-a-time: {same}/60, successes {ok}/60")


if __name__ == "__main__":
    main()
