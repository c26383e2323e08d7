"""The experiment's figures (PNG, matplotlib's Agg backend): joint-1 traces like the paper's
(θ, θ̇, τ over time, training data against autonomous runs), the push-back trial, the learned
model's prediction against the demonstration, and the success totals against the paper."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bilate.mcap_trial import Trial

ROWS = (("θ₁ [rad]", 0), ("θ̇₁ [rad/s]", 3), ("τ₁ [N m]", 6))
"""(label, column) of the three joint-1 panels."""


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _time_s(trial: Trial) -> np.ndarray:
    return (trial.t_ns - trial.t_ns[0]) / 1e9


def joint1(
    path: Path, columns: Sequence[tuple[str, Sequence[tuple[str, Trial]]]], title: str
) -> Path:
    """A 3 x len(columns) grid: θ₁, θ̇₁, τ₁ (slave response) over time, one line per
    (label, trial) of each column."""
    plt = _plt()
    fig, axes = plt.subplots(3, len(columns), figsize=(5.5 * len(columns), 7.5), squeeze=False)
    for c, (heading, series) in enumerate(columns):
        for label, trial in series:
            t = _time_s(trial)
            for r, (_, col) in enumerate(ROWS):
                axes[r][c].plot(t, trial.slave[:, col], label=label, lw=1.0)
        axes[0][c].set_title(heading)
        for r, (ylabel, _) in enumerate(ROWS):
            axes[r][c].set_ylabel(ylabel)
            axes[r][c].grid(alpha=0.3)
        axes[-1][c].set_xlabel("time [s]")
        axes[0][c].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def prediction(
    path: Path,
    demo: Trial,
    teacher_forced: np.ndarray,
    closed_loop: Trial,
    command: np.ndarray,
    title: str,
) -> Path:
    """Joints 1-3 θ: the demonstration's master, the model's teacher-forced prediction of it
    (input = the recorded slave), and in closed loop the policy's command and the slave."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    td = _time_s(demo)
    tp = 0.02 * (np.arange(len(teacher_forced)) + 1)
    tc = _time_s(closed_loop)
    tcmd = 0.02 * (np.arange(len(command)) + 1)
    for j, ax in enumerate(axes):
        ax.plot(td, demo.master[:, j], label="demonstration: master", lw=1.2, color="k")
        ax.plot(tp, teacher_forced[:, j], "--", label="model, teacher-forced", lw=1.0)
        ax.plot(tc, closed_loop.slave[:, j], label="closed loop: slave", lw=1.0)
        ax.step(tcmd, command[:, j], where="post", label="closed loop: command", lw=0.8)
        ax.set_ylabel(f"θ{j + 1} [rad]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def totals(path: Path, measured: dict[str, float], paper: dict[str, float]) -> Path:
    """Total success rate per method: this simulation beside the paper's Table III."""
    plt = _plt()
    names = list(measured)
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(1.6 * len(names) + 2, 4))
    ax.bar(x - 0.2, [100 * measured[n] for n in names], 0.4, label="this simulation")
    ax.bar(x + 0.2, [100 * paper.get(n, np.nan) for n in names], 0.4, label="paper")
    ax.set_xticks(x, names, rotation=20, ha="right")
    ax.set_ylabel("success [%]")
    ax.set_ylim(0, 105)
    ax.legend()
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
