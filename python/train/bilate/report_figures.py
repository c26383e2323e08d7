"""The runs behind the experiment's figures, and the figures (`bilate.figures`).

Runs (lock-step, recorded to OUT/figures/runs/*.mcap, seeds fixed here and in the report):

- the training data: the first 4ch demonstration of salad 1;
- SM-w/o-Force and SM-4CH (the paper's models) with a faster and a slower partner than in
  training (`partner-fast-salad1`, `partner-slow-salad1`, the held-out seed);
- a push-back trial (`pushback-salad1`) of the three paper models and the SM-4CH remedies;
- the prediction figure: SM-4CH models on the scenario and seed of that demonstration (same
  partner, same food), teacher-forced and in closed loop, with the time the closed loop
  leaves the demonstration (first |θ - θ_demo| > 0.05 rad on any joint).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from bilate import figures
from bilate.collect import default_scenarios
from bilate.diagnostics import demo_seed
from bilate.mcap_trial import Trial, read_trial
from bilate.methods import LABELS
from bilate.timing import STEPS_PER_PERIOD, ZohAdapter

DIVERGE_RAD = 0.05
"""Closed loop counts as having left the demonstration beyond this joint-angle gap [rad]."""


class _Recording:
    """Wraps a policy, keeping every command it returns."""

    def __init__(self, policy) -> None:
        self.policy = policy
        self.commands: list[list[float]] = []

    def reset(self) -> None:
        self.policy.reset()
        self.commands = []

    def act(self, slave):
        c = [float(v) for v in self.policy.act(slave)]
        self.commands.append(c)
        return c


def _autonomous(model: Path, scenario: Path, seed: int, out: Path) -> tuple[Trial, dict, list]:
    import bilate_sim

    from bilate.policy import make_policy

    policy = _Recording(make_policy(model, "native"))
    drive = ZohAdapter(policy)
    r = bilate_sim.run_trial(
        str(scenario),
        "autonomous",
        seed=seed,
        policy=drive,
        law=policy.policy.method,
        out=str(out),
        period_s=drive.period_s,
        latency_s=drive.latency_s,
    )
    return read_trial(out), r, policy.commands


def divergence_s(run: Trial, demo: Trial) -> float | None:
    """First time the closed-loop slave's θ is DIVERGE_RAD from the demonstration's."""
    n = min(run.n_samples, demo.n_samples)
    gap = np.abs(run.slave[:n, :3] - demo.slave[:n, :3]).max(axis=1)
    idx = np.flatnonzero(gap > DIVERGE_RAD)
    return None if idx.size == 0 else float(idx[0]) * 1e-3


def make_figures(out: Path, models: dict[str, Path], heldout_seed: int) -> dict:
    """Runs and draws everything; returns what the report cites (files, verdicts, times)."""
    from bilate.policy import make_policy

    fig_dir = out / "figures"
    shutil.rmtree(fig_dir, ignore_errors=True)  # redrawn whole on every report
    runs = fig_dir / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    scenarios = default_scenarios()
    demos = sorted((out / "demos-4ch").glob("salad1-*.mcap"))
    info: dict = {"files": {}, "runs": {}}
    if not demos:
        return info
    demo_path = demos[0]
    demo = read_trial(demo_path)
    food, demo_seed_ = demo_seed(demo_path)
    training = ("training data (4ch demonstration)", demo)

    columns = []
    for partner in ("fast", "slow"):
        series = [training]
        for m in ("sm-wo-force", "sm-4ch"):
            if m not in models:
                continue
            name = f"{m}-partner-{partner}"
            run, r, _ = _autonomous(
                models[m],
                scenarios / f"partner-{partner}-salad1.toml",
                heldout_seed,
                runs / f"{name}.mcap",
            )
            info["runs"][name] = {k: r[k] for k in ("success", "reason", "time_s")}
            series.append((f"{LABELS[m]}: {'ok' if r['success'] else r['reason']}", run))
        columns.append((f"partner {partner}er than in training", series))
    info["files"]["joint1_speed"] = figures.joint1(
        fig_dir / "joint1-partner-speed.png",
        columns,
        "Joint 1, training data vs autonomous (salad 1, partner speed changed)",
    ).name

    series = [training]
    for name, model in models.items():
        if not (name in LABELS or name.startswith("sm-4ch+")):
            continue
        run, r, _ = _autonomous(
            model, scenarios / "pushback-salad1.toml", heldout_seed, runs / f"{name}-pushback.mcap"
        )
        info["runs"][f"{name}-pushback"] = {k: r[k] for k in ("success", "reason", "time_s")}
        label = LABELS.get(name, name)
        series.append((f"{label}: {'ok' if r['success'] else r['reason']}", run))
    info["files"]["pushback"] = figures.joint1(
        fig_dir / "joint1-pushback.png",
        [("push-back (salad 1)", series)],
        "Joint 1 in a push-back trial: all methods",
    ).name

    info["prediction"] = {}
    for name in [n for n in models if n == "sm-4ch" or n.startswith("sm-4ch+")]:
        policy = make_policy(models[name], "native")
        n = (demo.n_samples - 1) // STEPS_PER_PERIOD
        tf = np.array([policy.act(demo.slave[STEPS_PER_PERIOD * k]) for k in range(n)])
        run, r, commands = _autonomous(
            models[name], scenarios / f"{food}.toml", demo_seed_, runs / f"{name}-as-demo.mcap"
        )
        file = figures.prediction(
            fig_dir / f"prediction-{name}.png",
            demo,
            tf,
            run,
            np.array(commands),
            f"{name}: prediction vs demonstration {demo_path.name} (same partner)",
        )
        info["files"][f"prediction-{name}"] = file.name
        info["prediction"][name] = {
            "demo": demo_path.name,
            "success": r["success"],
            "reason": r["reason"],
            "time_s": r["time_s"],
            "diverged_at_s": divergence_s(run, demo),
        }
    return info


def draw_totals(out: Path, measured: dict[str, float], paper: dict[str, float]) -> str:
    """The totals bar chart; returns its file name."""
    return figures.totals(out / "figures" / "totals.png", measured, paper).name
