"""Demonstrations: teleoperated trials of the simulated operator and partner, one MCAP per
trial, only successful ones kept (DESIGN §5, paper §IV-A: 20 trials per trained food)."""

from __future__ import annotations

import json
import shutil
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

from bilate.repo import repo_root

TRAINED_FOODS = ("salad1", "salad2", "pasta", "orange")
DRIVES = {"4ch": "teleop-4ch", "possym": "teleop-possym", "shared": "shared-4ch"}


class CollectError(Exception):
    """Bad collection input (one line, exit code 2)."""


def default_scenarios() -> Path:
    """The repository's `scenarios/` folder."""
    return repo_root() / "scenarios"


@dataclass
class CollectConfig:
    """What to collect."""

    method: str
    """Bilateral control during collection: `4ch` (SM-4CH, SS-4CH), `possym`
    (SM-w/o-Force), or `shared` (beyond the paper, DAgger-style: 4ch with the slave's
    command mixed from the operator's master, share `beta`, and the SM-4CH `model`'s)."""
    out: Path
    """Folder for the kept trials (created; must not already hold trials)."""
    foods: tuple[str, ...] = TRAINED_FOODS
    """Foods (scenario file stems in `scenarios`); by default the paper's four trained foods
    (on the command line a comma-separated list, or `trained` for those four)."""
    trials_per_food: int = 20
    """Successful trials to keep per food (paper: 20)."""
    max_attempts_per_food: int = 200
    """Stop trying a food after this many attempts (possym succeeds rarely)."""
    seed: int = 0
    """First seed; food i uses seeds `seed + 1000 i + k`."""
    scenarios: Path = field(default_factory=default_scenarios)
    """Folder of scenario files."""
    model: Path | None = None
    """The SM-4CH model folder whose policy shares the slave's command (method `shared`)."""
    beta: float = 0.5
    """The operator's share of the slave's command (method `shared`), in [0, 1]."""
    keep_failures: bool = False
    """Keep every attempt, failed ones too (DAgger: the operator's master labels every state
    the policy leads the slave into, including those of trials that fail). Each food then
    gets exactly `trials_per_food` attempts; the summary still counts the successes."""

    def __post_init__(self) -> None:
        if self.method not in DRIVES:
            raise CollectError(f"method must be 4ch, possym or shared, got '{self.method}'")
        if (self.method == "shared") != (self.model is not None):
            raise CollectError("a model is needed with method shared, and only with it")
        if not 0.0 <= self.beta <= 1.0:
            raise CollectError(f"beta must be in [0, 1], got {self.beta}")
        if self.trials_per_food < 1:
            raise CollectError(f"trials-per-food must be at least 1, got {self.trials_per_food}")
        if self.max_attempts_per_food < self.trials_per_food:
            raise CollectError("max-attempts-per-food must be at least trials-per-food")
        for food in self.foods:
            if not (self.scenarios / f"{food}.toml").is_file():
                raise CollectError(f"no scenario for food '{food}' in {self.scenarios}")


def collect(config: CollectConfig, progress: bool = True) -> dict:
    """Runs the demonstrations; returns (and writes to OUT/collect.json) the summary."""
    import bilate_sim
    from tqdm import tqdm

    out = Path(config.out)
    if out.exists() and any(out.glob("*.mcap")):
        raise CollectError(f"{out}: already holds trials; choose an empty folder")
    partial = out / ".partial"
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    drive = DRIVES[config.method]
    policy = None
    if config.model is not None:
        from bilate.export import read_header
        from bilate.policy import make_policy
        from bilate.timing import ZohAdapter

        if read_header(config.model).method != "sm-4ch":
            raise CollectError(f"{config.model}: shared control needs an sm-4ch model")
        # The native backend: the collected trials do not depend on the CPU.
        policy = ZohAdapter(make_policy(config.model, "native"))
    summary: dict = {"config": {k: str(v) for k, v in asdict(config).items()}, "foods": {}}
    total = len(config.foods) * config.trials_per_food
    bar = tqdm(total=total, desc=f"collect {config.method}", unit="trial", disable=not progress)
    for i, food in enumerate(config.foods):
        scenario = str(config.scenarios / f"{food}.toml")
        kept, discarded, reasons = [], 0, Counter()
        for k in range(config.max_attempts_per_food):
            if len(kept) == config.trials_per_food:
                break
            seed = config.seed + 1000 * i + k
            file = partial / f"{food}-{seed:05d}.mcap"
            if policy is None:
                result = bilate_sim.run_trial(scenario, drive, seed=seed, out=str(file))
            else:
                result = bilate_sim.run_trial(
                    scenario, drive, seed=seed, out=str(file), policy=policy, beta=config.beta
                )
            if result["success"] or config.keep_failures:
                file.rename(out / file.name)
                kept.append(seed)
                bar.update(1)
            if not result["success"]:
                if not config.keep_failures:
                    file.unlink()
                discarded += 1
                reasons[result["reason"]] += 1
            bar.set_postfix(food=food, kept=len(kept), discarded=discarded)
        summary["foods"][food] = {
            "kept": len(kept),
            "discarded": 0 if config.keep_failures else discarded,
            "failed": discarded,
            "reasons": dict(reasons),
            "seeds": kept,
        }
    bar.close()
    shutil.rmtree(partial, ignore_errors=True)
    kept_total = sum(f["kept"] for f in summary["foods"].values())
    tried = sum(f["kept"] + f["discarded"] for f in summary["foods"].values())
    failed = sum(f["failed"] for f in summary["foods"].values())
    summary["kept"] = kept_total
    summary["discarded"] = tried - kept_total
    summary["success_rate"] = (tried - failed) / tried if tried else 0.0
    (out / "collect.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
