"""How large the events that end each of the operator's phases are in what the slave feels
(issue 14, rung 1): before each operator phase switch of a demonstration, the largest change
of the slave's θ̇ and τ in the 200 ms before the switch from their mean over the 200 ms
before that. A cue a policy can use is one well above the model's own error on the same
channel (`open_loop_error`), and present whatever the operator saw.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bilate.mcap_trial import read_trial
from bilate.show import read_world

WINDOW_MS = 200
"""Length of the window before the switch, and of the reference window before it [ms]."""


def operator_switches(path: Path, n_samples: int) -> list[tuple[str, int]]:
    """A demonstration's operator phase switches as (phase entered, 1 ms sample index),
    those in the first 2 windows (400 ms) or past the last sample left out."""
    out = []
    for phase in read_world(path).phases:
        i = round(phase.t_s * 1000.0)
        if phase.actor == "operator" and 2 * WINDOW_MS <= i < n_samples:
            out.append((phase.name, i))
    return out


def phase_cues(demos: Path, limit: int = 8) -> dict[str, dict]:
    """Per operator phase ("lift", ...): the number of switches measured and the median over
    demonstrations of the cue per joint, "dtheta_rad_s" and "tau_n_m" [3 each]; over up to
    `limit` demonstrations in name order. Switches in the first 400 ms are skipped."""
    cues: dict[str, list[np.ndarray]] = {}
    for path in sorted(Path(demos).glob("*.mcap"))[:limit]:
        slave = np.asarray(read_trial(path).slave, dtype=np.float64)
        for name, i in operator_switches(path, len(slave)):
            ref = slave[i - 2 * WINDOW_MS : i - WINDOW_MS].mean(axis=0)
            cue = np.abs(slave[i - WINDOW_MS : i + 1] - ref).max(axis=0)
            cues.setdefault(name, []).append(cue)
    out = {}
    for name, rows in cues.items():
        med = np.median(np.stack(rows), axis=0)
        out[name] = {
            "switches": len(rows),
            "dtheta_rad_s": med[3:6].tolist(),
            "tau_n_m": med[6:9].tolist(),
        }
    return out
