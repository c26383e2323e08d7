"""`bilate.cues.phase_cues`: the events before each operator phase switch, measured on a
recorded 4ch demonstration."""

from __future__ import annotations

from pathlib import Path

import bilate_sim

from bilate.cues import phase_cues
from bilate.repo import repo_root

SCENARIOS = repo_root() / "scenarios"


def test_every_operator_switch_is_measured_and_the_felt_food_shows_before_the_lift(
    tmp_path: Path,
) -> None:
    summary = bilate_sim.run_trial(
        str(SCENARIOS / "salad1.toml"), "teleop-4ch", seed=1, out=str(tmp_path / "salad1-1.mcap")
    )
    assert summary["success"]
    cues = phase_cues(tmp_path)
    # Every switch of the operator's plan after the first 400 ms, once each.
    assert set(cues) == {"descend", "scoop", "lift", "transport", "lower", "unload", "retreat"}
    assert all(c["switches"] == 1 for c in cues.values())
    assert all(len(c["tau_n_m"]) == 3 and len(c["dtheta_rad_s"]) == 3 for c in cues.values())
    # The operator lifts when the load its hand holds up rises 0.2 N (docs/sim.md): at the
    # spoon, ~0.15 m from joint 2, that is 0.03 N m; the window also holds the cradle raise.
    assert cues["lift"]["tau_n_m"][1] > 0.02, cues["lift"]
