"""The experiment's unit of work: a `Job` (one collection, training, evaluation or diagnostic)
with a key, an output path and a JSON summary, run in a worker process and stamped when done.

A job is complete when `OUT/.stages/NAME.json` holds its key; a re-run with the same key
reuses it (its output is left alone), any other state (no stamp, a stamp of another key, a
half-written output) removes the output and runs it again. Jobs are plain data so they can
cross to a `spawn`ed worker; `run_job` dispatches on `kind`.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class Job:
    """One stage's piece of work."""

    name: str
    """Unique within the experiment: names the stamp file."""
    kind: str
    """"collect", "merge", "train", "eval", "replay-same", "replay-cross" or "open-loop"."""
    out: str
    """The output path (a folder, or a JSON file for diagnostics)."""
    args: dict[str, Any] = field(default_factory=dict)
    """JSON-able arguments of `kind`."""
    after: tuple[str, ...] = ()
    """Names of the jobs whose outputs this one reads."""
    priority: int = 1
    """Among ready jobs, lower first (0: the critical path, e.g. the dagger chain)."""

    def key(self) -> str:
        """A digest of everything that determines the output."""
        blob = json.dumps({"kind": self.kind, "out": self.out, "args": self.args}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def stamp_path(root: Path, job: Job) -> Path:
    return root / ".stages" / f"{job.name}.json"


def done(root: Path, job: Job) -> dict | None:
    """The stored summary of a complete job, or None."""
    path = stamp_path(root, job)
    try:
        stamp = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if stamp.get("key") != job.key() or not Path(job.out).exists():
        return None
    return stamp.get("summary")


def mark_done(root: Path, job: Job, summary: dict) -> None:
    """Writes the stamp atomically (rename)."""
    path = stamp_path(root, job)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp-{os.getpid()}")
    tmp.write_text(json.dumps({"key": job.key(), "summary": summary}, indent=2) + "\n")
    os.replace(tmp, path)


def clear(job: Job) -> None:
    """Removes a job's (possibly half-written) output before it runs."""
    out = Path(job.out)
    if out.is_dir():
        shutil.rmtree(out)
    elif out.exists():
        out.unlink()


def _write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp-{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)


def run_job(job: Job) -> dict:
    """Runs `job` in this process (a worker); returns its summary. Raises on failure."""
    import torch

    torch.set_num_threads(1)
    a = job.args
    out = Path(job.out)
    if job.kind == "collect":
        from bilate.collect import CollectConfig, collect

        s = collect(
            CollectConfig(
                method=a["method"],
                out=out,
                trials_per_food=a["trials_per_food"],
                max_attempts_per_food=a["max_attempts_per_food"],
                seed=a["seed"],
                scenarios=Path(a["scenarios"]),
                model=Path(a["model"]) if a.get("model") else None,
                beta=a.get("beta", 0.5),
                keep_failures=a.get("keep_failures", False),
            ),
            progress=False,
        )
        return {k: s[k] for k in ("kept", "discarded", "success_rate")} | {
            "foods": {
                f: {k: v[k] for k in ("kept", "discarded", "failed", "reasons")}
                for f, v in s["foods"].items()
            }
        }
    if job.kind == "merge":
        # One folder of relative links to every trial of the sources (names are unique:
        # FOOD-SEED, with disjoint seed ranges).
        out.mkdir(parents=True)
        n = 0
        for src in a["sources"]:
            for f in sorted(Path(src).glob("*.mcap")):
                (out / f.name).symlink_to(os.path.relpath(f, out))
                n += 1
        return {"trials": n}
    if job.kind == "train":
        from bilate.train import train
        from bilate.train_config import TrainConfig

        config = TrainConfig(
            method=a["method"],
            target=a["target"],
            epochs=a["epochs"],
            patience=a.get("patience", 0),
            lr=a.get("lr", 1e-3),
            seed=a["seed"],
            val_fraction=a["val_fraction"],
            input_noise=a["input_noise"],
            target_mean_s=a.get("target_mean_s", 0.0),
            initial_state=a.get("initial_state", "zero"),
            init=a.get("init", ""),
            device="cpu",
            threads=1,
        )
        result = train(a["data"], out, config, progress=False)
        keep = (
            "final_train_loss",
            "final_val_loss",
            "best_val_loss",
            "best_val_epoch",
            "epochs",
            "epochs_run",
        )
        return {k: result.summary[k] for k in keep if k in result.summary}
    if job.kind == "eval":
        from bilate.evaluate import EvalConfig, evaluate

        r = evaluate(
            EvalConfig(
                model=Path(a["model"]),
                out=out,
                conditions=a["conditions"],
                trials=a["trials"],
                seed=a["seed"],
                seed_stride=a["seed_stride"],
                scenarios=Path(a["scenarios"]),
                backend=a["backend"],
                timing=a["timing"],
            ),
            progress=False,
        )
        return {"total": r.total.to_json()}
    from bilate import diagnostics

    if job.kind == "replay-same":
        r = diagnostics.replay_same(
            Path(a["demos"]),
            a["collection"],
            Path(a["scenarios"]),
            stride_ms=a["stride_ms"],
            hold_mean=a.get("hold_mean", False),
        )
    elif job.kind == "replay-cross":
        conditions = [(g, Path(p)) for g, p in a["conditions"]]
        r = diagnostics.replay_cross(
            Path(a["demos"]), a["collection"], conditions, a["trials"], a["seed"]
        )
    elif job.kind == "open-loop":
        r = diagnostics.open_loop_error(Path(a["model"]), Path(a["demos"]))
    else:
        raise ValueError(f"unknown job kind '{job.kind}'")
    _write_json(out, r)
    return {"total": r["total"]} if "total" in r else r
