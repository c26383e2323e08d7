"""`bilate experiment`: the paper's comparative experiment end to end (DESIGN §8, issue 7).

Stages, in order (every piece is a `bilate.jobs.Job`, reused when already complete):

1. protocol     OUT/protocol.json: the protocol file resolved, with its digest, the code
                versions and the scenario files' hashes — written before anything is trained;
                a re-run into OUT with another protocol is refused.
2. collect      OUT/demos-4ch, OUT/demos-possym (`bilate collect`).
3. train        OUT/models/NAME: the paper's three models and, beyond the paper, each
                remedy of the protocol for each method (`bilate train`).
4. evaluate     OUT/eval/NAME-paper (the 12 conditions), OUT/eval/NAME-heldout, and for the
                SM-4CH models the timing variants (`bilate.timing`).
5. diagnostics  OUT/diagnostics/*.json: replayed demonstrations (same partner, 20 ms and 1 ms;
                other partners on the evaluation conditions), teacher-forced error per model.
6. report       OUT/figures/*.png, OUT/results.json, OUT/report.md (`bilate.report`).

Jobs run in `jobs` worker processes (spawned; each single-threaded torch) as soon as the
jobs they read are done; results do not depend on `jobs` or on the order of completion.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path

from bilate import __version__
from bilate.collect import TRAINED_FOODS, default_scenarios
from bilate.evaluate import PAPER_CONDITIONS
from bilate.jobs import Job, clear, done, mark_done, run_job
from bilate.methods import DATA_FOR, METHODS
from bilate.protocol import REMEDIES, EvalSpec, Protocol, load_protocol

DAGGER_SEED_OFFSET = 100_000
"""Shared-control (dagger) collection seeds: disjoint from the demonstrations' and evaluation's."""


class ExperimentError(Exception):
    """Bad experiment input (protocol, output folder): one line, exit code 2."""


@dataclass
class ExperimentConfig:
    """One experiment run."""

    protocol: str = "full"
    """"quick", "full" (files in protocols/) or the path of a protocol TOML file."""
    out: Path = Path("out/experiment")
    """The experiment folder (created; a re-run into it resumes)."""
    jobs: int = field(default_factory=lambda: max(1, min(2, os.cpu_count() or 1)))
    """Worker processes (default: up to 2, this machine's cores)."""
    fresh: bool = False
    """Remove `out` first instead of resuming it."""
    scenarios: Path = field(default_factory=default_scenarios)
    """Folder of the scenario files."""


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
    """Epochs when not the protocol's (dagger rounds: `dagger_epochs`)."""
    patience: int | None = None
    """Validation stopping when not the protocol's (dagger rounds: `dagger_patience`)."""
    init: str | None = None
    """The model (a name of this experiment) whose weights and normalisation training starts
    from; None: fresh weights."""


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
        for m in METHODS:
            noise = t.input_noise if noisy else 0.0
            specs.append(ModelSpec(f"{m}+{remedy}", m, remedy, target, noise, DATA_FOR[m]))
    return specs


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


def _file_hash(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def code_digest() -> str:
    """A hash of the code that produces results: the bilate_sim extension module (the Rust
    world, controller and judge) and the bilate package's sources."""
    import bilate_sim

    h = hashlib.sha256(Path(bilate_sim.__file__).read_bytes())
    for f in sorted(Path(__file__).parent.glob("*.py")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def protocol_record(p: Protocol, scenarios: Path) -> dict:
    """What OUT/protocol.json holds: the protocol, its digest, versions, scenario hashes."""
    import bilate_sim
    import torch

    files = {f"{f}.toml" for f in TRAINED_FOODS}
    for spec in (p.eval, p.heldout):
        if spec is not None:
            files |= {Path(path).name for _, path in conditions(spec, scenarios)}
    return {
        "protocol": p.to_dict(),
        "digest": p.digest(),
        "versions": {
            "bilate": __version__,
            "bilate_sim": bilate_sim.__version__,
            "torch": torch.__version__.split("+")[0],
            "python": sys.version.split()[0],
        },
        "judge": "crates/sim_touch/src/judge.rs of bilate_sim " + bilate_sim.__version__,
        "code": code_digest(),
        "scenarios": {name: _file_hash(scenarios / name) for name in sorted(files)},
    }


def _check_protocol(out: Path, record: dict) -> None:
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"--out {out} exists and is not a folder")
    path = out / "protocol.json"
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except json.JSONDecodeError:
            raise ExperimentError(f"{path}: not valid JSON; use a new --out") from None
        if old.get("digest") != record["digest"] or old.get("scenarios") != record["scenarios"]:
            raise ExperimentError(
                f"{out} holds an experiment of another protocol "
                f"({old.get('protocol', {}).get('name', '?')}); use a new --out or --fresh"
            )
        if old.get("code") != record["code"]:
            raise ExperimentError(
                f"{out} was made by other code (bilate_sim or bilate changed since); its "
                "stages cannot be reused: use a new --out or --fresh"
            )
        return
    out.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(record, indent=2) + "\n")
    os.replace(tmp, path)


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
    for spec in model_specs(p):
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
                    "epochs": spec.epochs or p.train.epochs,
                    "patience": p.train.patience if spec.patience is None else spec.patience,
                    "lr": p.train.lr,
                    "seed": p.train.seed,
                    "val_fraction": p.train.val_fraction,
                    "data": str(out / f"demos-{spec.data}"),
                    "init": str(out / "models" / spec.init) if spec.init else "",
                },
                after=(data, *((f"train-{spec.init}",) if spec.init else ())),
                # The dagger chain (the paper's SM-4CH, then each round) is the longest path.
                priority=0 if spec.name == "sm-4ch" or spec.remedy == "dagger" else 1,
            )
        )
        # The native backend: verdicts that do not depend on the CPU (bilate.policy).
        evals = [("paper", p.eval, paper, "native", "zoh")]
        if heldout:
            evals.append(("heldout", p.heldout, heldout, "native", "zoh"))
        if spec.method == "sm-4ch":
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
                        "scenarios": sc,
                        "backend": backend,
                        "timing": timing,
                    },
                    after=(train_job,),
                )
            )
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
        for stride in (20, 1):
            jobs.append(
                Job(
                    f"replay-same-{collection}-{stride}ms",
                    "replay-same",
                    str(out / "diagnostics" / f"replay-same-{collection}-{stride}ms.json"),
                    {
                        "demos": demos,
                        "collection": collection,
                        "scenarios": sc,
                        "stride_ms": stride,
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


def _bar(total: int, progress: bool):
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc="experiment",
        unit="job",
        disable=not progress,
        file=sys.stderr,
        dynamic_ncols=True,
    )


def run_jobs(root: Path, jobs: list[Job], workers: int, progress: bool) -> dict[str, dict]:
    """Runs every job not already complete; returns every job's summary by name."""
    summaries: dict[str, dict] = {}
    todo: list[Job] = []
    for job in jobs:
        s = done(root, job)
        if s is None:
            todo.append(job)
        else:
            summaries[job.name] = s
    bar = _bar(len(jobs), progress)
    bar.update(len(summaries))
    if summaries:
        bar.write(
            f"experiment: reusing {len(summaries)} complete job(s) in {root}", file=sys.stderr
        )
    ctx = get_context("spawn")
    running: dict[Future, Job] = {}
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        while todo or running:
            ready = [j for j in todo if all(a in summaries for a in j.after)]
            ready.sort(key=lambda j: j.priority)  # stable: plan order within a priority
            for job in ready[: max(0, workers - len(running))]:
                todo.remove(job)
                clear(job)
                running[pool.submit(run_job, job)] = job
                bar.set_postfix_str(job.name)
            if not running:
                missing = sorted({a for j in todo for a in j.after} - set(summaries))
                raise ExperimentError(f"jobs wait on unknown jobs: {', '.join(missing)}")
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in finished:
                job = running.pop(fut)
                summary = fut.result()  # a failed job stops the experiment
                mark_done(root, job, summary)
                summaries[job.name] = summary
                bar.update(1)
    bar.close()
    return summaries


def run_experiment(config: ExperimentConfig, progress: bool = True) -> dict:
    """The whole experiment; returns results.json's content."""
    from bilate.report import write_report

    t0 = time.monotonic()
    protocol = load_protocol(config.protocol)
    out = Path(config.out)
    record = protocol_record(protocol, config.scenarios)
    if config.fresh and out.is_dir() and (out / "protocol.json").exists():
        shutil.rmtree(out)
    _check_protocol(out, record)
    jobs = plan(protocol, out, config.scenarios)
    summaries = run_jobs(out.resolve(), jobs, config.jobs, progress)
    results = write_report(out.resolve(), protocol, record, model_specs(protocol), summaries)
    timings = {"wall_s": round(time.monotonic() - t0, 1), "jobs": config.jobs}
    (out / "timings.json").write_text(json.dumps(timings, indent=2) + "\n")
    return results
