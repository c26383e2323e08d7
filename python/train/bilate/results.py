"""Typed closed-loop results: a trial's verdict, a condition's k of n, an evaluation's table.

`bilate.evaluate` makes them, `bilate.report` and `bilate.diagnostics` read and build them.
On disk (`results.json` of `bilate eval`, the `replay-*.json` diagnostics) they are plain JSON
with the keys below; `to_json` writes and `from_json` reads exactly those keys, so files
written before these classes existed read back unchanged:

    evaluation  {"model", "method", "conditions", "trials_per_condition", "seed", "backend",
                 "timing", "rows": [condition, ...], "total": total}
    condition   {"group", "condition", "successes", "trials", "reasons": {reason: count},
                 "verdicts": [trial, ...]}
    total       {"successes", "trials", "rate"}
    trial       {"seed", "success", "reason", "time_s", "peak_food_force_n",
                 "peak_spoon_plate_n", "hash", "samples", "rejected_commands",
                 "partner_transport_s", ...}: the seed, then the judge's figures
                 (`bilate_sim.TrialResult`), then any other keys (a replay's "demo")
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

_JUDGE_FIGURES: tuple[str, ...] = (
    "peak_food_force_n",
    "peak_spoon_plate_n",
    "hash",
    "samples",
    "rejected_commands",
    "partner_transport_s",
)
"""The judge's figures beside the verdict, in the order `bilate_sim` gives them."""


@dataclass(frozen=True)
class TrialResult:
    """One closed-loop trial: its seed and the judge's verdict (`bilate_sim.TrialResult`)."""

    seed: int
    """Seed of the trial (the partner's and the world's randomness)."""
    success: bool
    """The judge's verdict: the food reached the plate."""
    reason: str | None
    """Why it failed (the judge's reason name, e.g. "drop"); None on success."""
    time_s: float
    """Simulated time at which the judge decided [s]."""
    peak_food_force_n: float | None = None
    """Largest force on the food during the trial [N]; None if the file did not say."""
    peak_spoon_plate_n: float | None = None
    """Largest spoon-plate contact force [N]; None if the file did not say."""
    hash: str | None = None
    """Hash of the trial's sample stream (16 hex digits): equal hashes, equal runs."""
    samples: int | None = None
    """1 kHz samples stepped."""
    rejected_commands: int | None = None
    """Policy commands the slave's command gate rejected."""
    partner_transport_s: float | None = None
    """Time the partner spent transporting [s]."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Any other keys of the record, kept in order (a replay's "demo" file name)."""

    @classmethod
    def from_judge(cls, seed: int, verdict: Mapping[str, Any], **extra: Any) -> TrialResult:
        """From a `bilate_sim.run_trial` / `run_batch` result and the trial's seed; `extra`
        keys (e.g. `demo=`) come before the seed on disk, as the diagnostics write them."""
        return cls.from_json({**extra, "seed": seed, **verdict})

    def to_json(self) -> dict[str, Any]:
        """The on-disk record (figures that were absent stay absent)."""
        out: dict[str, Any] = dict(self.extra)
        out.update(seed=self.seed, success=self.success, reason=self.reason, time_s=self.time_s)
        for key in _JUDGE_FIGURES:
            value = getattr(self, key)
            if value is not None:
                out[key] = value
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> TrialResult:
        """Inverse of `to_json`."""
        core = ("seed", "success", "reason", "time_s", *_JUDGE_FIGURES)
        return cls(
            seed=data["seed"],
            success=data["success"],
            reason=data["reason"],
            time_s=data["time_s"],
            **{k: data[k] for k in _JUDGE_FIGURES if k in data},
            extra={k: v for k, v in data.items() if k not in core},
        )


@dataclass(frozen=True)
class Total:
    """Successes out of trials over several conditions."""

    successes: int
    """Trials the judge called a success."""
    trials: int
    """Trials run."""
    rate: float
    """successes / trials (0 when no trial ran)."""

    @classmethod
    def of(cls, rows: Sequence[ConditionResult]) -> Total:
        """The sum over `rows`."""
        ok = sum(r.successes for r in rows)
        n = sum(r.trials for r in rows)
        return cls(successes=ok, trials=n, rate=ok / n if n else 0.0)

    def to_json(self) -> dict[str, Any]:
        """The on-disk record."""
        return {"successes": self.successes, "trials": self.trials, "rate": self.rate}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Total:
        """Inverse of `to_json`."""
        return cls(successes=data["successes"], trials=data["trials"], rate=data["rate"])


@dataclass(frozen=True)
class ConditionResult:
    """The trials of one condition (a scenario file): k successes of n, and why the rest
    failed."""

    group: str
    """Table III's group ("Trained objects", ...) or, for files of one's own, the file stem."""
    condition: str
    """The scenario file's stem (e.g. "salad1")."""
    successes: int
    """Trials the judge called a success."""
    trials: int
    """Trials run."""
    reasons: dict[str, int]
    """Failure reason → count over the failed trials."""
    verdicts: list[TrialResult]
    """Every trial, in seed order."""

    @classmethod
    def of(cls, group: str, condition: str, verdicts: Sequence[TrialResult]) -> ConditionResult:
        """Counts successes and failure reasons of `verdicts`."""
        return cls(
            group=group,
            condition=condition,
            successes=sum(v.success for v in verdicts),
            trials=len(verdicts),
            reasons=dict(Counter(v.reason for v in verdicts if not v.success)),
            verdicts=list(verdicts),
        )

    def to_json(self) -> dict[str, Any]:
        """The on-disk record."""
        return {
            "group": self.group,
            "condition": self.condition,
            "successes": self.successes,
            "trials": self.trials,
            "reasons": dict(self.reasons),
            "verdicts": [v.to_json() for v in self.verdicts],
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> ConditionResult:
        """Inverse of `to_json`."""
        return cls(
            group=data["group"],
            condition=data["condition"],
            successes=data["successes"],
            trials=data["trials"],
            reasons=dict(data["reasons"]),
            verdicts=[TrialResult.from_json(v) for v in data["verdicts"]],
        )


@dataclass(frozen=True)
class EvalResult:
    """One `bilate eval` run: a model on a list of conditions (OUT/results.json)."""

    model: str
    """The model folder evaluated."""
    method: str
    """The model's method (`bilate.methods`), also the law the trials ran under."""
    conditions: str
    """`paper` or the comma-separated condition files, as configured."""
    trials_per_condition: int
    """Trials per condition."""
    seed: int
    """First seed; condition i used seeds `seed + seed_stride i + k`."""
    backend: str | None
    """Policy implementation ("native" or "torch"); None in a file that did not say."""
    timing: str | None
    """Command timing (`bilate.timing`); None in a file that did not say."""
    rows: list[ConditionResult]
    """One per condition, in the configured order."""
    total: Total
    """The sum over `rows`."""
    seed_stride: int = 100
    """Seeds between one condition's first and the next's (100; a file that did not say)."""

    def to_json(self) -> dict[str, Any]:
        """results.json's content."""
        out: dict[str, Any] = {
            "model": self.model,
            "method": self.method,
            "conditions": self.conditions,
            "trials_per_condition": self.trials_per_condition,
            "seed": self.seed,
        }
        if self.seed_stride != 100:  # files of the default stride stay as they were
            out["seed_stride"] = self.seed_stride
        for key in ("backend", "timing"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        out["rows"] = [r.to_json() for r in self.rows]
        out["total"] = self.total.to_json()
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> EvalResult:
        """Inverse of `to_json`."""
        return cls(
            model=data["model"],
            method=data["method"],
            conditions=data["conditions"],
            trials_per_condition=data["trials_per_condition"],
            seed=data["seed"],
            backend=data.get("backend"),
            timing=data.get("timing"),
            rows=[ConditionResult.from_json(r) for r in data["rows"]],
            total=Total.from_json(data["total"]),
            seed_stride=data.get("seed_stride", 100),
        )

    def write(self, path: Path) -> None:
        """Writes the JSON file `path` (indented, one trailing newline)."""
        Path(path).write_text(json.dumps(self.to_json(), indent=2) + "\n")

    @classmethod
    def load(cls, path: Path) -> EvalResult:
        """Reads a results.json written by `write` (or by `bilate eval` before it)."""
        return cls.from_json(json.loads(Path(path).read_text()))
