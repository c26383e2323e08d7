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

The plan (the models, the jobs and their dependencies) is `bilate.experiment_plan`; this
module checks the protocol against OUT and runs the jobs.

Jobs run in `jobs` worker processes (spawned; each single-threaded torch) as soon as the
jobs they read are done; results do not depend on `jobs` or on the order of completion.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shutil
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path

from bilate import __version__
from bilate.collect import TRAINED_FOODS, default_scenarios
from bilate.experiment_plan import ExperimentError, conditions, model_specs, plan
from bilate.jobs import Job, clear, done, mark_done, run_job
from bilate.protocol import Protocol, load_protocol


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


def cpu_model() -> str:
    """This machine's CPU model (Linux /proc/cpuinfo; else what `platform` knows)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def machine_record() -> dict:
    """The machine that trains: training results depend on how its CPU's kernels round
    (docs/portability.md), evaluation does not. `kernels` is the instruction set torch's CPU
    kernels use here ("AVX512", "AVX2", …): the model name alone does not tell two
    generations apart (this VM has been "AMD EPYC" with and without AVX-512)."""
    import torch

    return {
        "cpu": cpu_model(),
        "arch": platform.machine(),
        "cores": os.cpu_count() or 1,
        "kernels": torch.backends.cpu.get_cpu_capability(),
    }


def protocol_record(p: Protocol, scenarios: Path) -> dict:
    """What OUT/protocol.json holds: the protocol, its digest, versions, scenario hashes."""
    import bilate_sim
    import torch

    files = {f"{f}.toml" for f in TRAINED_FOODS}
    for _, _, spec in p.eval_sets():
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
        "machine": machine_record(),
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
        old_m, new_m = old.get("machine", {}), record["machine"]
        keys = [k for k in ("cpu", "kernels") if k in old_m and old_m[k] != new_m[k]]
        if keys:
            was = ", ".join(f"{old_m[k]}" for k in keys)
            print(
                f"experiment: {out} was begun on another CPU ({was}); stages trained here "
                "may round differently (docs/portability.md)",
                file=sys.stderr,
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
