"""Evaluation: lock-step autonomous trials of a trained policy on the paper's conditions
(Table III) or on condition files of one's own, with the policy's 20 ms period and latency
emulated; the judge's verdicts as JSON and a Markdown table in the paper's shape."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from bilate.collect import default_scenarios
from bilate.results import ConditionResult, EvalResult, Total, TrialResult
from bilate.timing import TIMINGS, adapter, periods

BACKENDS: tuple[str, ...] = ("native", "torch")
"""Policy implementations (`bilate.policy`), the default first: native's arithmetic does not
depend on the CPU, so neither do the verdicts; torch agrees with it to < 1e-5."""

#: The paper's 12 conditions (Table III): (group, scenario file stem).
PAPER_CONDITIONS: tuple[tuple[str, str], ...] = (
    ("Trained objects", "salad1"),
    ("Trained objects", "salad2"),
    ("Trained objects", "pasta"),
    ("Trained objects", "orange"),
    ("Untrained objects", "pingpong"),
    ("Untrained objects", "rubberball"),
    ("Untrained objects", "towel"),
    ("Untrained objects", "spongecake"),
    ("Spoon +2 cm, untrained", "spoon-long-pingpong"),
    ("Spoon +2 cm, untrained", "spoon-long-rubberball"),
    ("Plate +2 cm, untrained", "plate-high-pingpong"),
    ("Plate +2 cm, untrained", "plate-high-rubberball"),
)


class EvalError(Exception):
    """Bad evaluation input (one line, exit code 2)."""


@dataclass
class EvalConfig:
    """What to evaluate."""

    model: Path
    """Model folder (model.json + model.safetensors)."""
    out: Path
    """Folder for results.json and table.md."""
    conditions: str = "paper"
    """`paper` (the 12 conditions of Table III) or comma-separated scenario files."""
    trials: int = 5
    """Trials per condition (paper: 5)."""
    seed: int = 1000
    """First seed; condition i uses seeds `seed + seed_stride i + k` (disjoint from the
    collection's with the defaults)."""
    seed_stride: int = 100
    """Seeds from one condition's first to the next's; with `seed` 0 and 1000 the trained foods
    (`--conditions` salad1, salad2, pasta, orange) meet the partners of their demonstrations
    (`bilate collect`: food i, seeds 1000 i + k)."""
    scenarios: Path = field(default_factory=default_scenarios)
    """Folder of the paper's scenario files."""
    backend: str = "native"
    """"native" (the Rust LSTM, bilate_sim.NativePolicy: the same verdicts on every machine) or
    "torch" (bilate.policy.Policy: last bits depend on the CPU's kernels)."""
    timing: str = "zoh"
    """How commands reach the loop (`bilate.timing`): "zoh" (paper), "interp", "interleaved"."""
    batch: int = 60
    """Trials stepped together in one `bilate_sim.run_batch` call. The native backend's verdicts
    do not depend on it; torch's batched kernel rounds otherwise than a lone row."""

    def __post_init__(self) -> None:
        if self.trials < 1:
            raise EvalError(f"trials must be at least 1, got {self.trials}")
        if self.seed_stride < self.trials:
            raise EvalError(
                f"seed_stride must be at least trials ({self.trials}), got {self.seed_stride}:"
                " two conditions would share seeds"
            )
        if self.backend not in BACKENDS:
            raise EvalError(f"unknown backend '{self.backend}' (expected {' or '.join(BACKENDS)})")
        if self.batch < 1:
            raise EvalError(f"batch must be at least 1, got {self.batch}")
        if self.timing not in TIMINGS:
            raise EvalError(f"unknown timing '{self.timing}' (expected {', '.join(TIMINGS)})")

    def condition_list(self) -> list[tuple[str, Path]]:
        """(group, scenario file) of every condition."""
        if self.conditions == "paper":
            items = [(g, self.scenarios / f"{s}.toml") for g, s in PAPER_CONDITIONS]
        else:
            items = [(Path(p).stem, Path(p)) for p in self.conditions.split(",") if p]
        for _, path in items:
            if not path.is_file():
                raise EvalError(f"condition file {path} not found")
        return items


def policy_factory(model: Path, backend: str):
    """A function making a fresh policy of `model` (each with its own recurrent state).

    The model is loaded here once, so a folder the backend cannot run raises `ModelError`
    before any trial runs or any file is written."""
    if backend == "native":
        from bilate.policy import make_policy

        make_policy(model, "native")  # check it loads; each trial then loads its own copy
        return lambda: make_policy(model, "native")
    from bilate.export import load_model
    from bilate.policy import Policy

    loaded = load_model(model)  # the weights are shared; each Policy carries its own state
    return lambda: Policy(loaded)


def batch_policy(model: Path, backend: str, timing: str) -> Callable[[int], object]:
    """A function giving what `bilate_sim.run_batch` steps n trials with (model loaded once).

    The paper's timing on torch: one `BatchPolicy` (a batched LSTM call per 20 ms for all n
    trials; `run_batch` resets it to n episodes). Otherwise one policy per trial:
    `NativePolicy` objects (stepped in Rust) or the timing adapters of `bilate.timing` around
    fresh policies.
    """
    if timing == "zoh" and backend == "torch":
        from bilate.export import load_model
        from bilate.policy import BatchPolicy

        batch = BatchPolicy(load_model(model))
        return lambda n: batch
    make = policy_factory(model, backend)
    if timing == "zoh":
        return lambda n: [make() for _ in range(n)]
    return lambda n: [adapter(timing, make) for _ in range(n)]


def trial_seeds(config: EvalConfig, conditions: list) -> list[tuple[int, str, int]]:
    """(condition index, scenario file, seed) of every trial, condition by condition."""
    return [
        (i, str(path), config.seed + config.seed_stride * i + k)
        for i, (_, path) in enumerate(conditions)
        for k in range(config.trials)
    ]


def evaluate(config: EvalConfig, progress: bool = True) -> EvalResult:
    """Runs every trial of every condition; writes OUT/results.json and OUT/table.md."""
    import bilate_sim
    from tqdm import tqdm

    from bilate.export import read_header

    if config.backend == "torch":
        import torch

        torch.set_num_threads(1)  # small batched steps: threads only add latency
    conditions = config.condition_list()
    method = read_header(config.model).method
    trials = trial_seeds(config, conditions)
    # Loaded before anything is shown or run: a model the backend cannot run is one line.
    policies_for = batch_policy(config.model, config.backend, config.timing)
    bar = tqdm(total=len(trials), desc=f"eval {method}", unit="trial", disable=not progress)
    verdicts: list[list[TrialResult]] = [[] for _ in conditions]
    period_s, latency_s = periods(config.timing)
    for start in range(0, len(trials), config.batch):
        chunk = trials[start : start + config.batch]
        results = bilate_sim.run_batch(
            [path for _, path, _ in chunk],
            "autonomous",
            [seed for _, _, seed in chunk],
            policy=policies_for(len(chunk)),
            law=method,
            period_s=period_s,
            latency_s=latency_s,
        )
        for (i, _, seed), r in zip(chunk, results, strict=True):
            verdicts[i].append(TrialResult.from_judge(seed, r))
        bar.update(len(chunk))
    bar.close()
    rows = [
        ConditionResult.of(group, path.stem, vs)
        for (group, path), vs in zip(conditions, verdicts, strict=True)
    ]
    results = EvalResult(
        model=str(config.model),
        method=method,
        conditions=config.conditions,
        trials_per_condition=config.trials,
        seed=config.seed,
        backend=config.backend,
        timing=config.timing,
        rows=rows,
        total=Total.of(rows),
        seed_stride=config.seed_stride,
    )
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    results.write(out / "results.json")
    (out / "table.md").write_text(markdown_table(results))
    return results


def markdown_table(results: EvalResult) -> str:
    """Table III's shape: conditions as rows, `rate (k/n)`, totals, failure reasons."""
    lines = [f"| Condition | Object | {results.method} | failures |", "|---|---|---|---|"]
    for r in results.rows:
        rate = 100.0 * r.successes / r.trials
        why = ", ".join(f"{k} {v}" for k, v in sorted(r.reasons.items())) or "—"
        lines.append(
            f"| {r.group} | {r.condition} | {rate:.0f} ({r.successes}/{r.trials}) | {why} |"
        )
    t = results.total
    lines.append(f"| **Total** | | **{100 * t.rate:.1f} ({t.successes}/{t.trials})** | |")
    return "\n".join(lines) + "\n"
