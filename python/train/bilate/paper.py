"""The paper's numbers (Sasagawa et al. 2020, Table III), for the report to print beside ours."""

from __future__ import annotations

METHOD_ORDER: tuple[str, ...] = ("sm-wo-force", "ss-4ch", "sm-4ch")
"""Table III's column order."""

TABLE_III: dict[str, dict[str, int]] = {
    "salad1": {"sm-wo-force": 5, "ss-4ch": 3, "sm-4ch": 5},
    "salad2": {"sm-wo-force": 5, "ss-4ch": 3, "sm-4ch": 5},
    "pasta": {"sm-wo-force": 3, "ss-4ch": 5, "sm-4ch": 5},
    "orange": {"sm-wo-force": 3, "ss-4ch": 3, "sm-4ch": 4},
    "pingpong": {"sm-wo-force": 3, "ss-4ch": 3, "sm-4ch": 5},
    "rubberball": {"sm-wo-force": 2, "ss-4ch": 2, "sm-4ch": 5},
    "towel": {"sm-wo-force": 4, "ss-4ch": 2, "sm-4ch": 5},
    "spongecake": {"sm-wo-force": 4, "ss-4ch": 5, "sm-4ch": 5},
    "spoon-long-pingpong": {"sm-wo-force": 4, "ss-4ch": 3, "sm-4ch": 5},
    "spoon-long-rubberball": {"sm-wo-force": 3, "ss-4ch": 2, "sm-4ch": 5},
    "plate-high-pingpong": {"sm-wo-force": 0, "ss-4ch": 0, "sm-4ch": 5},
    "plate-high-rubberball": {"sm-wo-force": 0, "ss-4ch": 0, "sm-4ch": 5},
}
"""Successes out of 5 per condition (scenario name) and method."""

TRIALS_PER_CONDITION = 5


def paper_total(method: str) -> float:
    """The paper's total success rate of `method` (0.600, 0.517, 0.983)."""
    ok = sum(row[method] for row in TABLE_III.values())
    return ok / (TRIALS_PER_CONDITION * len(TABLE_III))
