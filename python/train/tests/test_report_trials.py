"""The report's trial pictures pick the first success and the first failure in table order."""

from __future__ import annotations

from bilate.report_trials import pick


def _row(condition: str, verdicts: list) -> dict:
    return {"condition": condition, "verdicts": verdicts}


def test_first_success_and_first_failure_in_table_order() -> None:
    rows = [
        _row("salad1", [[1000, "collision"], [1001, "ok"], [1002, "ok"]]),
        _row("salad2", [[1100, "timeout"], [1101, "ok"]]),
    ]
    assert pick(rows) == {
        "success": ("salad1", 1001, "ok"),
        "failure": ("salad1", 1000, "collision"),
    }


def test_a_model_that_never_serves_has_only_a_failure() -> None:
    rows = [_row("pingpong", [[1400, "timeout"]]), _row("towel", [[1600, "dropped"]])]
    assert pick(rows) == {"failure": ("pingpong", 1400, "timeout")}


def test_no_trials_no_pictures() -> None:
    assert pick([]) == {}
