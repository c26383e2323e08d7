"""Diagnostics that separate the control structure from the learned model (issue 7):

1. `replay_same`: each demonstration's recorded master replayed as the slave's command, on
   the same scenario and seed (same partner, same food), with the policy's timing (a frame
   every 20 ms, applied 20 ms later and held) or, with `stride_ms=1`, every 1 ms frame of
   the master applied 1 ms later (what teleoperation itself did), or with `hold_mean` each
   20 ms frame the master's mean over the 20 ms it is held (the target of the `hold`
   remedies; issue 14, rung 2). It validates the pipeline:
   what the recorded commands achieve when nothing is learned.
2. `replay_cross`: a demonstration's master replayed on each evaluation condition and seed
   (another partner, possibly another food or geometry): what the control structure alone
   tolerates when the command does not react at all.
3. `open_loop_error`: the learned model teacher-forced on demonstrations (its input the
   recorded slave), against the recorded master 20 ms later — accuracy without feedback.

The learned policies themselves are judged by `bilate.evaluate`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bilate.mcap_trial import read_trial
from bilate.methods import REPLAY_LAW, input_dim, input_from_state, residual_base, target_is_slave
from bilate.results import ConditionResult, Total, TrialResult
from bilate.timing import STEPS_PER_PERIOD


class MasterReplay:
    """A 'policy' that ignores its input and returns the recorded master 20 ms ahead: its
    sample at that time, or with `hold_mean` its mean over the `stride` samples from there
    (the command held until the next frame)."""

    def __init__(
        self,
        master: np.ndarray,
        dims: int,
        stride: int = STEPS_PER_PERIOD,
        hold_mean: bool = False,
    ) -> None:
        if hold_mean:
            n = -(-len(master) // stride)
            windows = [master[k * stride : (k + 1) * stride] for k in range(n)]
            self.frames = np.stack([w.mean(axis=0) for w in windows])
        else:
            self.frames = master[::stride].copy()
        if dims == 6:
            self.frames[:, 6:] = 0.0
        self.k = 0

    def reset(self) -> None:
        self.k = 0

    def act(self, slave: Sequence[float]) -> list[float]:
        self.k += 1
        return [float(v) for v in self.frames[min(self.k, len(self.frames) - 1)]]


def demo_seed(path: Path) -> tuple[str, int]:
    """(food, seed) of a demonstration file named FOOD-SEED.mcap by `bilate collect`."""
    food, seed = path.stem.rsplit("-", 1)
    return food, int(seed)


def _run(
    bilate_sim,
    scenario: Path,
    seed: int,
    master: np.ndarray,
    law: str,
    stride_ms: int,
    hold_mean: bool = False,
) -> dict:
    dims = input_dim(law)
    return bilate_sim.run_trial(
        str(scenario),
        "autonomous",
        seed=seed,
        policy=MasterReplay(master, dims, stride_ms, hold_mean),
        law=law,
        period_s=stride_ms * 1e-3,
        latency_s=stride_ms * 1e-3,
    )


def replay_same(
    demos: Path,
    collection: str,
    scenarios: Path,
    stride_ms: int = STEPS_PER_PERIOD,
    hold_mean: bool = False,
) -> dict:
    """Diagnostic 1 over every demonstration of `demos`: successes per food."""
    import bilate_sim

    law = REPLAY_LAW[collection]
    per_food: dict[str, list[TrialResult]] = {}
    for path in sorted(Path(demos).glob("*.mcap")):
        food, seed = demo_seed(path)
        master = read_trial(path).master
        r = _run(bilate_sim, scenarios / f"{food}.toml", seed, master, law, stride_ms, hold_mean)
        per_food.setdefault(food, []).append(TrialResult.from_judge(seed, r, demo=path.name))
    rows = [ConditionResult.of(food, food, vs) for food, vs in per_food.items()]
    return {
        "collection": collection,
        "law": law,
        "stride_ms": stride_ms,
        "hold_mean": hold_mean,
        **_rows(rows),
    }


def replay_cross(
    demos: Path,
    collection: str,
    conditions: Sequence[tuple[str, Path]],
    trials: int,
    seed: int,
) -> dict:
    """Diagnostic 2 on the evaluation conditions: condition i, trial k (seed + 100 i + k,
    as `bilate.evaluate`) replays demonstration (trials i + k) mod n of `demos`."""
    import bilate_sim

    law = REPLAY_LAW[collection]
    files = sorted(Path(demos).glob("*.mcap"))
    masters: dict[int, np.ndarray] = {}
    rows = []
    for i, (group, scenario) in enumerate(conditions):
        verdicts = []
        for k in range(trials):
            j = (trials * i + k) % len(files)
            if j not in masters:
                masters[j] = read_trial(files[j]).master
            s = seed + 100 * i + k
            r = _run(bilate_sim, scenario, s, masters[j], law, STEPS_PER_PERIOD)
            verdicts.append(TrialResult.from_judge(s, r, demo=files[j].name))
        rows.append(ConditionResult.of(group, Path(scenario).stem, verdicts))
    return {
        "collection": collection,
        "law": law,
        "stride_ms": STEPS_PER_PERIOD,
        **_rows(rows),
    }


START_STEPS = 3
"""Steps at a trial's start whose error `open_loop_error` reports apart (60 ms: the first
commands, made from the LSTM's initial state before it has seen much of the trial)."""


def copy_prediction(method: str, slave: np.ndarray, horizon_s: float = 0.02) -> np.ndarray:
    """The predictor that has learned nothing: "copy the slave", extrapolated by its own
    velocity over the horizon — (θs + horizon·θ̇s, θ̇s, ∓τs) as `residual_base` signs τ
    (SM: -τs, the master's reaction under 4ch; SS: τs) — on slave states [..., 9]."""
    x = input_from_state(method, slave)
    pred = residual_base(method, x).astype(np.float64)
    pred[..., 0:3] += horizon_s * x[..., 3:6]
    return pred


def open_loop_error(model: Path, demos: Path, limit: int = 8) -> dict:
    """Diagnostic 3: RMS error of the teacher-forced prediction against the recorded master
    20 ms later, per channel group (θ rad, θ̇ rad/s, τ N m), over up to `limit` demonstrations
    (the model's validation trials first); beside it, under "copy", the same figures of
    `copy_prediction` on the same steps (a model worth having beats it); under "cues", the
    size of the events before each operator phase switch in the same demonstrations
    (`bilate.cues.phase_cues`), to read against these errors; under "transitions", per
    operator phase, the model's and the copy's error on the steps whose input lies within
    `cues.WINDOW_MS` of that phase's switches (the same switches the cues measure): where a
    policy must change what it does, and where a copy is worst; under "start", the model's
    and the copy's error on each trial's first `START_STEPS` steps, where a policy commands
    from its initial state (cold: zeros, or learned; issue 14, rung 4), per channel group."""
    import json

    from bilate.cues import WINDOW_MS, operator_switches, phase_cues
    from bilate.dataset_config import DatasetConfig
    from bilate.export import read_header
    from bilate.policy import make_policy
    from bilate.sequencing import split_trials

    policy = make_policy(model, "native")  # the same figures on every machine
    dims = read_header(model).config.output_dim
    config = json.loads((Path(model) / "train_config.json").read_text())["dataset"]
    config["val_trials"] = tuple(config.get("val_trials") or ())
    names = sorted(p.name for p in Path(demos).glob("*.mcap"))
    val = split_trials(names, DatasetConfig(**config))
    files = sorted(Path(demos).glob("*.mcap"), key=lambda p: (p.name not in val, p.name))
    errs, copy_errs = [], []
    near: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {}
    start: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
    for path in files[:limit]:
        trial = read_trial(path)
        target = trial.slave if target_is_slave(policy.method) else trial.master
        policy.reset()
        n = (trial.n_samples - 1) // STEPS_PER_PERIOD
        pred = np.array([policy.act(trial.slave[STEPS_PER_PERIOD * k]) for k in range(n)])
        truth = target[STEPS_PER_PERIOD : STEPS_PER_PERIOD * (n + 1) : STEPS_PER_PERIOD]
        errs.append((pred[:, :dims] - truth[:, :dims]) ** 2)
        inputs = trial.slave[0 : STEPS_PER_PERIOD * n : STEPS_PER_PERIOD]
        copy = copy_prediction(policy.method, inputs)
        copy_errs.append((copy[:, :dims] - truth[:, :dims]) ** 2)
        start[0].append(errs[-1][:START_STEPS])
        start[1].append(copy_errs[-1][:START_STEPS])
        input_ms = STEPS_PER_PERIOD * np.arange(n)  # 1 ms samples
        for name, at in operator_switches(path, trial.n_samples):
            steps = np.abs(input_ms - at) <= WINDOW_MS
            if not steps.any():
                continue
            model_sq, copy_sq = near.setdefault(name, ([], []))
            model_sq.append(errs[-1][steps])
            copy_sq.append(copy_errs[-1][steps])

    def groups(sq: list[np.ndarray]) -> dict:
        rms = np.sqrt(np.concatenate(sq).mean(axis=0))
        out = {"theta_rad": rms[0:3].tolist(), "dtheta_rad_s": rms[3:6].tolist()}
        if dims == 9:
            out["tau_n_m"] = rms[6:9].tolist()
        return out

    return {
        "trials": len(errs),
        **groups(errs),
        "copy": groups(copy_errs),
        "cues": phase_cues(demos, limit),
        "transitions": {
            name: {"switches": len(m), "model": groups(m), "copy": groups(c)}
            for name, (m, c) in near.items()
        },
        "start": {"steps": START_STEPS, "model": groups(start[0]), "copy": groups(start[1])},
    }


def _rows(rows: list[ConditionResult]) -> dict:
    """The "rows" and "total" of a replay diagnostic's JSON (`bilate.results` records)."""
    return {"rows": [r.to_json() for r in rows], "total": Total.of(rows).to_json()}
