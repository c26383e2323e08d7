"""Writes the golden constants of this folder; run once, then they must hold on every machine.

    .venv/bin/python tests/data/golden/regenerate.py            # golden.json from the model here
    .venv/bin/python tests/data/golden/regenerate.py --model    # also retrain the shipped model

Rerun only after a deliberate change of the world, the humans, the laws or the native LSTM's
arithmetic, and say so in the commit: the tests that read golden.json
(`crates/daemon/tests/golden.rs`, `crates/policy/tests/golden.rs`,
`python/train/tests/test_golden.py`) exist to catch the changes nobody meant.

The model (`model/`) is a paper-size SM-4CH LSTM (2 x 50) trained by torch for 3 epochs on one
4ch demonstration of salad 1 and one of pasta: a real exported model, shipped as files, so its
weights are whatever torch computed on the machine that trained it, once. Everything in
golden.json is computed from those files with arithmetic that does not depend on the CPU:
`bilated sim` (the world), `bilate_sim.run_batch` with `NativePolicy` (world + native LSTM),
and the native LSTM's outputs on the first 50 20 ms slave states of the salad 1 demonstration.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SCENARIOS = ("salad1", "pasta", "plate-high-pingpong")
SEEDS = (1, 2)
STEPS = 50


def _trial(scenario: str, seed: int, r: dict) -> dict:
    return {
        "scenario": scenario,
        "seed": seed,
        "success": r["success"],
        "reason": r["reason"],
        "hash": r["hash"],
    }


def train_model(work: Path) -> None:
    from bilate.collect import CollectConfig, collect
    from bilate.train import train
    from bilate.train_config import TrainConfig

    demos = work / "demos"
    config = CollectConfig(
        method="4ch", out=demos, foods=("salad1", "pasta"), trials_per_food=1
    )
    collect(config, progress=False)
    cfg = TrainConfig(method="sm-4ch", epochs=3, val_fraction=0.0, seed=0)
    train(demos, work / "model", cfg, progress=False)
    shutil.rmtree(HERE / "model", ignore_errors=True)
    (HERE / "model").mkdir()
    shutil.copy(
        work / "model" / "model.safetensors", HERE / "model" / "model.safetensors"
    )
    header = json.loads((work / "model" / "model.json").read_text())
    header["training"]["data"] = "(a temporary folder of regenerate.py)"
    (HERE / "model" / "model.json").write_text(json.dumps(header, indent=2) + "\n")


def main() -> int:
    import bilate_sim
    from bilate.dataset import read_trial

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--model", action="store_true", help="retrain the shipped model too"
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if args.model:
            train_model(work)
        bilated = ROOT / "target/debug/bilated"
        teleop = []
        for sc in SCENARIOS:
            for seed in SEEDS:
                argv = [
                    str(bilated),
                    "sim",
                    "--scenario",
                    str(ROOT / f"scenarios/{sc}.toml"),
                ]
                argv += ["--method", "teleop-4ch", "--seed", str(seed), "--json"]
                r = json.loads(
                    subprocess.run(argv, check=True, capture_output=True).stdout
                )
                teleop.append(_trial(sc, seed, r))
        model = str(HERE / "model")
        cases = [(sc, seed) for sc in SCENARIOS for seed in SEEDS]
        results = bilate_sim.run_batch(
            [str(ROOT / f"scenarios/{sc}.toml") for sc, _ in cases],
            "autonomous",
            [seed for _, seed in cases],
            policy=[bilate_sim.NativePolicy(model) for _ in cases],
            law="sm-4ch",
        )
        autonomous = [
            _trial(sc, seed, r) for (sc, seed), r in zip(cases, results, strict=True)
        ]
        demo = work / "demo.mcap"
        bilate_sim.run_trial(
            str(ROOT / "scenarios/salad1.toml"), "teleop-4ch", seed=1, out=demo
        )
        slave = read_trial(demo).slave
        inputs = [[float(v) for v in slave[20 * k]] for k in range(STEPS)]
        policy = bilate_sim.NativePolicy(model)
        outputs = [[f"{_bits(v):016x}" for v in policy.act(x)] for x in inputs]
    golden = {
        "about": "written by regenerate.py; see its docstring",
        "teleop_4ch": teleop,
        "autonomous_native": autonomous,
        "model_outputs": {"inputs": inputs, "outputs": outputs},
    }
    (HERE / "golden.json").write_text(json.dumps(golden, indent=1) + "\n")
    print(f"wrote {HERE / 'golden.json'}")
    return 0


def _bits(v: float) -> int:
    import struct

    return struct.unpack("<Q", struct.pack("<d", v))[0]


if __name__ == "__main__":
    sys.exit(main())
