"""One autonomous trial of a model as text: the verdict, the phase events and, every STEP_S,
the spoon, food and fork positions with the contact forces above 5 mN — the model-driven
twin of the teleoperation trace (`cargo run --release -p sim_touch --example trial_trace`),
to name why a closed-loop trial fails. The trial is the one `bilate eval` runs (native
backend, 20 ms hold and latency) for that scenario and seed.

    .venv/bin/python python/train/examples/model_trace.py MODEL_DIR SCENARIO.toml SEED \
        [FROM_S TO_S STEP_S]

e.g. `... out/experiment-quick/models/sm-4ch+hold-noise scenarios/orange.toml 3004 2.5 7 0.25`.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import bilate_sim
import numpy as np

from bilate.show import read_world


def main(argv: list[str]) -> int:
    if len(argv) not in (3, 6):
        print("usage: model_trace.py MODEL_DIR SCENARIO.toml SEED [FROM_S TO_S STEP_S]")
        return 2
    model, scenario = Path(argv[0]), Path(argv[1])
    for path in (model / "model.json", scenario):
        if not path.is_file():
            print(f"model_trace: {path}: no such file", file=sys.stderr)
            return 2
    seed = int(argv[2])
    t0, t1, dt = (float(x) for x in argv[3:6]) if len(argv) == 6 else (0.0, 7.0, 0.1)
    policy = bilate_sim.NativePolicy(str(model))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "trial.mcap"
        r = bilate_sim.run_trial(
            str(scenario), "autonomous", seed=seed, out=str(out), policy=policy, law=policy.method
        )
        world = read_world(out)
    print(f"{r['reason'] or 'success'} at {r['time_s']:.3f} s")
    for p in world.phases:
        print(f"  [{p.t_s:.3f}] {p.actor}:{p.name}")
    for t in np.arange(t0, t1, dt):
        i = min(round(t * 1000), world.n_samples - 1)
        bodies = " ".join(
            f"{k}=({world.bodies[k][i][0]:+.3f},{world.bodies[k][i][1]:+.3f},"
            f"{world.bodies[k][i][2]:+.3f})"
            for k in ("spoon", "food", "fork")
        )
        forces = " ".join(
            f"{k}={v[i]:.2f}" for k, v in sorted(world.contacts.items()) if v[i] > 0.005
        )
        print(f"t={t:.2f} {bodies} {forces}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
