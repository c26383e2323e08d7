"""`bilate eval` of the paper's 60 trials (12 conditions x 5 seeds), native backend (the
default) vs torch, side by side in one run: PAIRS alternating runs of each (A B A B ...), wall
time of the whole `evaluate` call (model loading, 60 batched trials, writing results), and the
verdicts of the two backends compared.

    .venv/bin/python bench/eval_backends.py MODEL_DIR [PAIRS]
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

from bilate.evaluate import EvalConfig, evaluate
from bilate.results import EvalResult


def main() -> None:
    model = Path(sys.argv[1])
    pairs = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    walls: dict[str, list[float]] = {"native": [], "torch": []}
    last: dict[str, EvalResult] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(pairs):
            for backend in ("native", "torch"):
                out = Path(tmp) / f"{backend}-{k}"
                t = time.perf_counter()
                last[backend] = evaluate(
                    EvalConfig(model, out, backend=backend), progress=False
                )
                walls[backend].append(time.perf_counter() - t)
    for backend, w in walls.items():
        ok = last[backend].total.successes
        runs = ", ".join(f"{x:.2f}" for x in w)
        print(
            f"{backend:6s} median {statistics.median(w):6.2f} s  ({runs})  successes {ok}/60"
        )
    ratio = statistics.median(walls["native"]) / statistics.median(walls["torch"])
    print(f"native / torch wall: {ratio:.2f}")
    verdicts = {b: [v for r in res.rows for v in r.verdicts] for b, res in last.items()}
    same_hash = sum(a.hash == b.hash for a, b in zip(*verdicts.values(), strict=True))
    same_verdict = sum(
        (a.success, a.reason) == (b.success, b.reason)
        for a, b in zip(*verdicts.values(), strict=True)
    )
    print(
        f"trials with the same trajectory: {same_hash}/60, the same verdict: {same_verdict}/60"
    )


if __name__ == "__main__":
    main()
