"""The golden constants of tests/data/golden hold from Python too: `bilate_sim.run_batch` with
`NativePolicy` objects (what `bilate eval` runs, alone or in a batch, on any thread count)
gives the committed trial hashes, the native LSTM gives the committed output bits, and torch
agrees with those outputs to < 1e-5 — never bit for bit (its kernels round by CPU)."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import bilate_sim
import numpy as np
import pytest

from bilate.evaluate import EvalConfig, evaluate
from bilate.policy import make_policy
from bilate.repo import repo_root

ROOT = repo_root()
GOLDEN_DIR = ROOT / "tests/data/golden"
GOLDEN = json.loads((GOLDEN_DIR / "golden.json").read_text())
MODEL = GOLDEN_DIR / "model"


def _float(bits: str) -> float:
    return struct.unpack("<d", struct.pack("<Q", int(bits, 16)))[0]


@pytest.mark.parametrize("threads", [1, 2])
def test_native_autonomous_trials_give_the_golden_hashes_alone_or_in_a_batch(threads: int):
    cases = GOLDEN["autonomous_native"]
    scenarios = [str(ROOT / "scenarios" / f"{c['scenario']}.toml") for c in cases]
    seeds = [c["seed"] for c in cases]
    want = [c["hash"] for c in cases]
    policies = [bilate_sim.NativePolicy(str(MODEL)) for _ in cases]
    batch = bilate_sim.run_batch(scenarios, "autonomous", seeds, policy=policies, threads=threads)
    assert [r["hash"] for r in batch] == want
    assert [(r["success"], r["reason"]) for r in batch] == [
        (c["success"], c["reason"]) for c in cases
    ]
    alone = bilate_sim.run_batch(
        scenarios[1], "autonomous", [seeds[1]], policy=[make_policy(MODEL)], threads=threads
    )
    assert [r["hash"] for r in alone] == [want[1]], "alone = in a batch"


def test_the_native_lstm_gives_the_golden_bits_and_torch_agrees_to_1e_5():
    inputs = GOLDEN["model_outputs"]["inputs"]
    want = np.array([[_float(b) for b in row] for row in GOLDEN["model_outputs"]["outputs"]])
    native, torch_policy = make_policy(MODEL, "native"), make_policy(MODEL, "torch")
    got = np.array([native.act(x) for x in inputs])
    assert got.tobytes() == want.tobytes(), "bit for bit"
    via_torch = np.array([torch_policy.act(np.asarray(x)) for x in inputs])
    assert np.abs(via_torch - want).max() < 1e-5


def test_eval_of_the_golden_model_gives_the_golden_verdicts_for_any_batch(tmp_path: Path):
    """`bilate eval` (native by default) on the golden scenarios, seeds 1 + 100 i + k: the same
    verdicts for a batch of all 6 trials or one at a time; salad 1's (seeds 1, 2) are golden."""
    cases = GOLDEN["autonomous_native"]
    names = list(dict.fromkeys(c["scenario"] for c in cases))
    conditions = ",".join(str(ROOT / "scenarios" / f"{sc}.toml") for sc in names)
    runs = []
    for batch in (6, 1):
        out = tmp_path / f"b{batch}"
        config = EvalConfig(MODEL, out, conditions=conditions, trials=2, seed=1, batch=batch)
        res = evaluate(config, progress=False)
        assert res.backend == "native"
        runs.append([v for r in res.rows for v in r.verdicts])
    assert runs[0] == runs[1]
    first = [v.hash for v in runs[0][:2]]
    assert first == [c["hash"] for c in cases if c["scenario"] == names[0]]
