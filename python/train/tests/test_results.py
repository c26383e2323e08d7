"""`bilate.results`: a results.json as `bilate eval` wrote it before the typed results reads
back and writes out byte for byte; counts and totals follow from the verdicts."""

from __future__ import annotations

import json
from pathlib import Path

from bilate.results import ConditionResult, EvalResult, Total, TrialResult

JUDGE = {
    "success": False,
    "reason": "drop",
    "time_s": 3.141,
    "peak_food_force_n": 1.5,
    "peak_spoon_plate_n": 0.25,
    "hash": "00ff00ff00ff00ff",
    "samples": 3141,
    "rejected_commands": 0,
    "partner_transport_s": 2.0,
}


def _old_results() -> dict:
    """The dict `evaluate` wrote as JSON before `bilate.results` existed (same key order)."""
    ok = {**JUDGE, "success": True, "reason": None, "time_s": 7.0}
    verdicts = [{"seed": 1000, **ok}, {"seed": 1001, **JUDGE}]
    return {
        "model": "out/models/sm-4ch",
        "method": "sm-4ch",
        "conditions": "paper",
        "trials_per_condition": 2,
        "seed": 1000,
        "backend": "native",
        "timing": "zoh",
        "rows": [
            {
                "group": "Trained objects",
                "condition": "salad1",
                "successes": 1,
                "trials": 2,
                "reasons": {"drop": 1},
                "verdicts": verdicts,
            }
        ],
        "total": {"successes": 1, "trials": 2, "rate": 0.5},
    }


def test_an_old_results_json_reads_back_and_writes_out_byte_for_byte(tmp_path: Path):
    old = tmp_path / "old.json"
    old.write_text(json.dumps(_old_results(), indent=2) + "\n")
    result = EvalResult.load(old)
    assert result.rows[0].verdicts[1].reason == "drop" and result.total.rate == 0.5
    new = tmp_path / "new.json"
    result.write(new)
    assert new.read_bytes() == old.read_bytes()


def test_counts_and_totals_follow_from_the_verdicts():
    verdicts = [
        TrialResult.from_judge(1, {**JUDGE, "success": True, "reason": None}),
        TrialResult.from_judge(2, JUDGE),
        TrialResult.from_judge(3, {**JUDGE, "reason": "spill"}),
    ]
    row = ConditionResult.of("Trained objects", "salad1", verdicts)
    assert (row.successes, row.trials, row.reasons) == (1, 3, {"drop": 1, "spill": 1})
    total = Total.of([row, ConditionResult.of("g", "pasta", verdicts[:1])])
    assert (total.successes, total.trials, total.rate) == (2, 4, 0.5)
    assert Total.of([]).rate == 0.0, "no trials: rate 0, not a division by zero"


def test_a_replay_verdict_keeps_its_demo_first_and_absent_figures_stay_absent():
    replay = TrialResult.from_judge(7, JUDGE, demo="salad1-7.mcap")
    assert list(replay.to_json())[:2] == ["demo", "seed"], "as the diagnostics wrote it"
    sparse = {"seed": 1, "success": True, "reason": None, "time_s": 7.0}
    assert TrialResult.from_json(sparse).to_json() == sparse
