"""The model folder a training run writes (`bilate.train`): the output check before the run,
the files (model, resolved config, history, loss plot) assembled in a hidden temporary folder
and renamed into place, and the training summary stored in model.json.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import torch

from bilate.dataset import TrialSet
from bilate.distributed import DistContext
from bilate.export import ModelHeader, export_model
from bilate.models import LstmModel
from bilate.train_config import TrainConfig, TrainError


def check_out(out: Path, overwrite: bool) -> None:
    """Refuses an `out` that is a file, a non-empty folder (unless `overwrite`) or below a file."""
    if out.exists() and not out.is_dir():
        raise TrainError(f"{out}: output exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise TrainError(f"{out}: output folder exists and is not empty (use --overwrite)")
    parent = next((p for p in out.absolute().parents if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise TrainError(f"{parent}: is not a folder; cannot create the output {out}")


def plot_losses(history: list[dict[str, Any]], path: Path, title: str) -> None:
    """Loss curves (log scale) as a PNG, with matplotlib's Agg canvas (no display needed)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    epochs = [h["epoch"] for h in history]
    ax.plot(epochs, [h["train_loss"] for h in history], label="train")
    val = [(h["epoch"], h["val_loss"]) for h in history if h["val_loss"] is not None]
    if val:
        ax.plot([e for e, _ in val], [v for _, v in val], label="validation")
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE (normalised)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)


def write_model_dir(
    out: Path,
    overwrite: bool,
    model: LstmModel,
    header: ModelHeader,
    resolved: dict[str, Any],
    history: list[dict[str, Any]],
) -> None:
    """Writes the model folder `out` through a hidden temporary folder renamed into place."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    except OSError as exc:
        raise TrainError(f"{out}: cannot create the output ({exc})") from None
    try:
        os.chmod(tmp, 0o755)  # mkdtemp creates 0700
        export_model(model, header, tmp)
        (tmp / "train_config.json").write_text(json.dumps(resolved, indent=2) + "\n")
        (tmp / "history.json").write_text(json.dumps(history, indent=1) + "\n")
        plot_losses(history, tmp / "loss.png", f"{header.method} ({header.target})")
        old = None
        if out.exists():
            if any(out.iterdir()) and not overwrite:
                raise TrainError(f"{out}: output folder appeared during training; not replaced")
            old = out.parent / f".{out.name}.old-{os.getpid()}"
            os.rename(out, old)
        os.rename(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise TrainError(f"{out}: cannot write the model ({exc})") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def training_summary(
    data: TrialSet,
    config: TrainConfig,
    ctx: DistContext,
    device: torch.device,
    history: list[dict[str, Any]],
    wall_s: float,
) -> dict[str, Any]:
    """The training summary stored in model.json (`ModelHeader.training`)."""
    vals = [(h["val_loss"], h["epoch"]) for h in history if h["val_loss"] is not None]
    best = min(vals) if vals else (None, None)
    return {
        "epochs": config.epochs,
        "epochs_run": len(history),
        "patience": config.patience,
        "batch_size": config.batch_size,
        "lr": config.lr,
        "seed": config.seed,
        "init": config.init,
        "device": str(device),
        "world_size": ctx.world_size,
        "final_train_loss": history[-1]["train_loss"],
        "final_val_loss": history[-1]["val_loss"],
        "best_val_loss": best[0],
        "best_val_epoch": best[1],
        "train_sequences": len(data.train),
        "val_sequences": len(data.val),
        "train_trials": data.train.trials,
        "val_trials": data.val.trials,
        "data": str(data.folder),
        "dataset": data.config.to_dict(),
        "wall_time_s": round(wall_s, 3),
        "torch_version": torch.__version__,
    }
