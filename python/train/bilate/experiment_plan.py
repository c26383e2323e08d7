"""The experiment's plan (`bilate.experiment`): the models a protocol trains (`model_specs`)
and every job of a run, dependencies first (`plan`) — collection, training, evaluation,
diagnostics — as `bilate.jobs.Job`s that `bilate.experiment.run_jobs` executes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from bilate.evaluate import PAPER_CONDITIONS
from bilate.jobs import Job
from bilate.methods import DATA_FOR, METHODS
from bilate.protocol import (
    HOLD_MEAN_REMEDIES,
    LEARNED_INIT_REMEDIES,
    REMEDIES,
    EvalSpec,
    Protocol,
)
from bilate.timing import PERIOD_S

DAGGER_SEED_OFFSET = 100_000
"""Shared-control (dagger) collection seeds: disjoint from the demonstrations' and evaluation's."""


class ExperimentError(Exception):
    """Bad experiment input (protocol, output folder): one line, exit code 2."""


@dataclass(frozen=True)
class ModelSpec:
    """One trained model of the experiment."""

    name: str
    """Folder name: METHOD, or METHOD+REMEDY."""
    method: str
    remedy: str | None
    """None for the paper-faithful model."""
    target: str
    input_noise: float
    data: str = ""
    """The demonstration set (folder demos-DATA): DATA_FOR[method] unless a remedy adds."""
    epochs: int | None = None
    """Epochs when not the protocol's (dagger rounds: `dagger_epochs`; long: `long_epochs`)."""
    patience: int | None = None
    """Validation stopping when not the protocol's (dagger rounds: `dagger_patience`; long:
    `long_patience`)."""
    lr: float | None = None
    """Adam learning rate when not the protocol's (the long remedy: `long_lr`)."""
    init: str | None = None
    """The model (a name of this experiment) whose weights and normalisation training starts
    from; None: fresh weights."""
    target_mean_s: float = 0.0
    """The target averaged over this long (the hold remedies: one period); 0: the paper's."""
    seed: int | None = None
    """The training seed when not the protocol's `train.seed` (`seed_specs`)."""
    base: str | None = None
    """For another seed's model, the name of the model it repeats (`seed_specs`)."""
    initial_state: str = "zero"
    """The LSTM's initial state: "zero" (the paper) or "learned" (`LEARNED_INIT_REMEDIES`)."""


def model_specs(p: Protocol) -> list[ModelSpec]:
    """The paper's three models, then each remedy of the protocol for each method. The
    dagger remedy (SM-4CH only) gives one model per round r = 1..len(dagger_betas): round r
    fine-tunes round r - 1's model (round 0: the paper's SM-4CH) for `dagger_epochs` on the
    4ch demonstrations plus the shared-control trials of rounds 1..r."""
    specs = [ModelSpec(m, m, None, "absolute", 0.0, DATA_FOR[m]) for m in METHODS]
    t = p.train
    for remedy in t.remedies:
        target, noisy = REMEDIES[remedy]
        if remedy == "dagger":
            previous = "sm-4ch"
            for r in range(1, len(t.dagger_betas) + 1):
                name = f"sm-4ch+dagger{r}"
                specs.append(
                    ModelSpec(
                        name,
                        "sm-4ch",
                        remedy,
                        target,
                        0.0,
                        f"4ch+dagger{r}",
                        epochs=t.dagger_epochs,
                        patience=t.dagger_patience,
                        init=previous,
                    )
                )
                previous = name
            continue
        long = remedy == "long"
        for m in METHODS:
            noise = t.input_noise if noisy else 0.0
            mean_s = PERIOD_S if remedy in HOLD_MEAN_REMEDIES else 0.0
            specs.append(
                ModelSpec(
                    f"{m}+{remedy}",
                    m,
                    remedy,
                    target,
                    noise,
                    DATA_FOR[m],
                    epochs=t.long_epochs if long else None,
                    patience=t.long_patience if long else None,
                    lr=t.long_lr if long else None,
                    target_mean_s=mean_s,
                    initial_state="learned" if remedy in LEARNED_INIT_REMEDIES else "zero",
                )
            )
    return specs


def seed_name(name: str, seed: int) -> str:
    """The folder name of model `name` trained with another seed."""
    return f"{name}-seed{seed}"


def seed_specs(p: Protocol) -> list[ModelSpec]:
    """The models of `train.seed_models` (empty: every model of `model_specs` but the dagger
    rounds, a chain of fine-tunings rather than one training), once per `train.extra_seeds`:
    the same data and settings, another seed."""
    chosen = set(p.train.seed_models)
    return [
        replace(spec, name=seed_name(spec.name, s), seed=s, base=spec.name)
        for s in p.train.extra_seeds
        for spec in model_specs(p)
        if spec.remedy != "dagger" and (not chosen or spec.name in chosen)
    ]


def check_model_names(p: Protocol) -> None:
    """The protocol's model lists name models it trains (ExperimentError naming the key);
    `train.seed_models` only models that one training makes (not a dagger round)."""
    specs = model_specs(p)
    every = [s.name for s in specs]
    single = [s.name for s in specs if s.remedy != "dagger"]
    lists = [("train.seed_models", p.train.seed_models, single)]
    lists += [(f"{label}.torch_models", es.torch_models, every) for label, _, es in p.eval_sets()]
    for key, models, allowed in lists:
        for m in models:
            if m not in allowed:
                raise ExperimentError(
                    f"{p.source}: {key}: no model '{m}' to use here (models: {', '.join(allowed)})"
                )


def conditions(spec: EvalSpec, scenarios: Path) -> list[tuple[str, str]]:
    """(group, scenario file) of an evaluation set, each file checked to exist."""
    if spec.conditions == "paper":
        items = [(g, str(scenarios / f"{s}.toml")) for g, s in PAPER_CONDITIONS]
    else:
        items = [(s, str(scenarios / f"{s}.toml")) for s in spec.conditions]
    for _, path in items:
        if not Path(path).is_file():
            raise ExperimentError(f"condition {Path(path).stem}: no scenario file {path}")
    return items


def plan(p: Protocol, out: Path, scenarios: Path) -> list[Job]:
    """Every job of the experiment, dependencies first."""
    out = out.resolve()
    sc = str(scenarios.resolve())
    jobs: list[Job] = []
    for collection in ("4ch", "possym"):
        jobs.append(
            Job(
                f"collect-{collection}",
                "collect",
                str(out / f"demos-{collection}"),
                {
                    "method": collection,
                    "trials_per_food": p.collect.trials_per_food,
                    "max_attempts_per_food": p.collect.max_attempts_per_food,
                    "seed": p.collect.seed,
                    "scenarios": sc,
                },
            )
        )
    paper = conditions(p.eval, scenarios)
    heldout = conditions(p.heldout, scenarios) if p.heldout else []
    own = conditions(p.own, scenarios) if p.own else []
    sets = {"paper": paper, "heldout": heldout, "own": own}  # by results label
    if "dagger" in p.train.remedies:
        # DAgger (issue 14): round r's collection runs round r - 1's model with the operator
        # (share dagger_betas[r - 1]) and keeps every attempt; the merge is the demonstrations
        # plus rounds 1..r.
        previous = "sm-4ch"
        sources = [str(out / "demos-4ch")]
        for r, beta in enumerate(p.train.dagger_betas, start=1):
            jobs.append(
                Job(
                    f"collect-dagger{r}",
                    "collect",
                    str(out / f"demos-dagger{r}"),
                    {
                        "method": "shared",
                        "model": str(out / "models" / previous),
                        "beta": beta,
                        "trials_per_food": p.train.dagger_trials_per_food,
                        "max_attempts_per_food": p.train.dagger_trials_per_food,
                        "keep_failures": True,
                        "seed": p.collect.seed + DAGGER_SEED_OFFSET * r,
                        "scenarios": sc,
                    },
                    after=(f"train-{previous}",),
                    priority=0,
                )
            )
            sources.append(str(out / f"demos-dagger{r}"))
            jobs.append(
                Job(
                    f"collect-4ch+dagger{r}",
                    "merge",
                    str(out / f"demos-4ch+dagger{r}"),
                    {"sources": list(sources)},
                    after=("collect-4ch", *(f"collect-dagger{i}" for i in range(1, r + 1))),
                    priority=0,
                )
            )
            previous = f"sm-4ch+dagger{r}"
    check_model_names(p)
    for spec in model_specs(p) + seed_specs(p):
        data = f"collect-{spec.data}"
        model = str(out / "models" / spec.name)
        train_job = f"train-{spec.name}"
        jobs.append(
            Job(
                train_job,
                "train",
                model,
                {
                    "method": spec.method,
                    "target": spec.target,
                    "input_noise": spec.input_noise,
                    "target_mean_s": spec.target_mean_s,
                    "epochs": spec.epochs or p.train.epochs,
                    "patience": p.train.patience if spec.patience is None else spec.patience,
                    "lr": p.train.lr if spec.lr is None else spec.lr,
                    "seed": p.train.seed if spec.seed is None else spec.seed,
                    "val_fraction": p.train.val_fraction,
                    "data": str(out / f"demos-{spec.data}"),
                    "init": str(out / "models" / spec.init) if spec.init else "",
                }
                # Only where it departs from the paper, so the other jobs' arguments (and
                # what a run folder's reuse check compares) are as before.
                | ({"initial_state": spec.initial_state} if spec.initial_state != "zero" else {}),
                after=(data, *((f"train-{spec.init}",) if spec.init else ())),
                # The dagger chain (the paper's SM-4CH, then each round) is the longest path,
                # the long remedy's trainings the longest jobs: both start first. Other
                # seeds' models last: the protocol's own results come first.
                priority=0
                if spec.name == "sm-4ch" or spec.remedy in ("dagger", "long")
                else (1 if spec.base is None else 2),
            )
        )
        # The native backend: verdicts that do not depend on the CPU (bilate.policy).
        # own: issue 14, rung 4, the trained foods on their demonstrations' partners.
        evals = [(label, es, sets[label], "native", "zoh") for _, label, es in p.eval_sets()]
        evals += [
            (f"{label}-torch", es, sets[label], "torch", "zoh")
            for _, label, es in p.eval_sets()
            if spec.name in es.torch_models
        ]
        if spec.method == "sm-4ch" and spec.base is None:  # other seeds: no timing variants
            evals += [
                ("paper-interp", p.eval, paper, "native", "interp"),
                ("paper-interleaved", p.eval, paper, "native", "interleaved"),
            ]
        for label, es, conds, backend, timing in evals:
            jobs.append(
                Job(
                    f"eval-{spec.name}-{label}",
                    "eval",
                    str(out / "eval" / f"{spec.name}-{label}"),
                    {
                        "model": model,
                        "conditions": "paper"
                        if es.conditions == "paper"
                        else ",".join(path for _, path in conds),
                        "trials": es.trials,
                        "seed": es.seed,
                        "seed_stride": es.seed_stride,
                        "scenarios": sc,
                        "backend": backend,
                        "timing": timing,
                    },
                    after=(train_job,),
                )
            )
        if spec.base is not None:
            continue  # the teacher-forced diagnostics are the protocol seed's
        jobs.append(
            Job(
                f"open-loop-{spec.name}",
                "open-loop",
                str(out / "diagnostics" / f"open-loop-{spec.name}.json"),
                {"model": model, "demos": str(out / f"demos-{spec.data}")},
                after=(train_job,),
            )
        )
    for collection in ("4ch", "possym"):
        demos = str(out / f"demos-{collection}")
        for stride, hold_mean in ((20, False), (20, True), (1, False)):
            name = f"replay-same-{collection}-{stride}ms" + ("-mean" if hold_mean else "")
            jobs.append(
                Job(
                    name,
                    "replay-same",
                    str(out / "diagnostics" / f"{name}.json"),
                    {
                        "demos": demos,
                        "collection": collection,
                        "scenarios": sc,
                        "stride_ms": stride,
                        "hold_mean": hold_mean,
                    },
                    after=(f"collect-{collection}",),
                )
            )
        jobs.append(
            Job(
                f"replay-cross-{collection}",
                "replay-cross",
                str(out / "diagnostics" / f"replay-cross-{collection}.json"),
                {
                    "demos": demos,
                    "collection": collection,
                    "conditions": [list(c) for c in paper],
                    "trials": p.eval.trials,
                    "seed": p.eval.seed,
                },
                after=(f"collect-{collection}",),
            )
        )
    return jobs
