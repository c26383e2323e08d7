"""Training (DESIGN §5, paper §IV): MSE on normalised targets, Adam, batch 100, 1000 epochs.

`train(data_dir, out_dir, TrainConfig(...))` loads every trial of `data_dir`
(`bilate.dataset`, split by whole trial, normalisation fitted on the training split), trains
an `LstmModel` on whole sequences (every phase offset of every training trial is one
sequence; padded steps are masked out of the loss), evaluates the validation split after
every epoch and writes the model folder:

    model.safetensors, model.json   the model (`bilate.export`)
    train_config.json               the resolved configuration (training, dataset, model, device)
    history.json                    per-epoch training and validation loss
    loss.png                        the loss curves

The folder is assembled in a hidden temporary folder beside `out_dir` and renamed into place
at the end, so an interrupted or failed run never leaves a folder that looks complete.

Data set and batches live in memory as tensors; a batch is an index into them. Each epoch
visits every training sequence once in a seeded random order (`DistributedSampler`, also in
a single process), so a run is a function of its seed; on CPU, deterministic algorithms are
switched on for the run.

Distributed: started by `torchrun` (env RANK, WORLD_SIZE, LOCAL_RANK; WORLD_SIZE > 1),
training runs as DDP (backend gloo on CPU, nccl on CUDA, one GPU per local rank); each
process takes its shard of every epoch's order, `batch_size` stays the global batch (each
process takes ceil(batch_size / world_size) sequences per step), losses are all-reduced, and
only rank 0 validates, shows progress and writes the model.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DistributedSampler
from tqdm import tqdm

from bilate import __version__
from bilate.dataset import Split, TrialSet, load_dataset
from bilate.dataset_config import TARGETS, DatasetConfig
from bilate.export import LoadedModel, ModelHeader, export_model, load_model
from bilate.methods import parse_method
from bilate.models import LstmModel, ModelConfig, ModelConfigError
from bilate.normalizer import NORMALIZATIONS

DEVICES: tuple[str, ...] = ("auto", "cpu", "cuda")
"""Accepted `TrainConfig.device` values."""


class TrainError(Exception):
    """A run that cannot start or finish (bad config, output exists, NaN loss); one line."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


class TrainConfigError(TrainError, ValueError):
    """An invalid `TrainConfig`."""


def _check_int(name: str, value: Any, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise TrainConfigError(f"{name} must be an int >= {low}, got {value!r}")


@dataclass(frozen=True)
class TrainConfig:
    """One training run (paper values by default)."""

    method: str
    """"sm-4ch", "ss-4ch" or "sm-wo-force" (input/target, see `bilate.methods`)."""
    target: str = "absolute"
    """"absolute" (paper) or "residual" (DESIGN §5): what the network predicts."""
    epochs: int = 1000
    """Passes over the training sequences (paper: 1000); with `patience`, the most."""
    patience: int = 0
    """Stop once the validation loss has not improved for this many epochs, and keep the
    weights of the epoch with the lowest validation loss (0: run every epoch and keep the
    last, the paper). Needs validation trials (`val_fraction` > 0)."""
    batch_size: int = 100
    """Sequences per optimiser step, over all processes (paper: 100)."""
    lr: float = 1e-3
    """Adam learning rate."""
    seed: int = 0
    """Seeds the weights, the epoch order and the train/validation split."""
    device: str = "auto"
    """"auto" (CUDA when available), "cpu" or "cuda"."""
    val_fraction: float = 0.2
    """Fraction of whole trials held out for validation, in [0, 1)."""
    all_phases: bool = True
    """Every 1 kHz phase offset of a trial is an extra sequence (20 per trial)."""
    normalization: str = "minmax"
    """"minmax" (training data to [-1, 1], paper) or "zscore"."""
    hidden_size: int = 50
    """LSTM units per layer (paper: 50)."""
    num_layers: int = 2
    """LSTM layers (paper: 2)."""
    input_noise: float = 0.0
    """Standard deviation of Gaussian noise added to the normalised inputs of every training
    batch (0: none, the paper). A departure from the paper, one of the remedies for
    closed-loop drift the experiment compares (DESIGN §5); seeded by `seed` and the epoch."""
    threads: int = 1
    """CPU threads torch uses during the run (restored after); 0 keeps torch's setting.
    One is fastest for this model: its per-step matrices are small, so more threads add
    synchronisation, not speed (bench/train_throughput.py: 7 s vs 40 s per paper-size epoch
    on a shared 2-core VM). Under torchrun each process is one of the workers."""
    init: str = ""
    """Model folder to start from: its weights and its normalisation (so the weights keep
    their meaning on the new data); its method, target and size must match this run's.
    Fine-tuning, e.g. the DAgger rounds (docs/experiment.md). Empty: fresh weights seeded by
    `seed` and a normalisation fitted on the training trials (the paper)."""

    def __post_init__(self) -> None:
        parse_method(self.method, TrainConfigError)
        if self.target not in TARGETS:
            raise TrainConfigError(
                f"unknown target {self.target!r} (expected one of {', '.join(TARGETS)})"
            )
        if self.device not in DEVICES:
            raise TrainConfigError(
                f"unknown device {self.device!r} (expected one of {', '.join(DEVICES)})"
            )
        if self.normalization not in NORMALIZATIONS:
            raise TrainConfigError(f"unknown normalization {self.normalization!r}")
        _check_int("epochs", self.epochs, 1)
        _check_int("patience", self.patience, 0)
        if self.patience > 0 and self.val_fraction == 0:
            raise TrainConfigError("patience needs validation trials (val_fraction > 0)")
        _check_int("batch_size", self.batch_size, 1)
        _check_int("seed", self.seed, 0)
        _check_int("threads", self.threads, 0)
        if isinstance(self.lr, bool) or not isinstance(self.lr, int | float):
            raise TrainConfigError(f"lr must be a number, got {self.lr!r}")
        if not math.isfinite(self.lr) or self.lr <= 0:
            raise TrainConfigError(f"lr must be positive and finite, got {self.lr!r}")
        if isinstance(self.val_fraction, bool) or not isinstance(self.val_fraction, int | float):
            raise TrainConfigError(f"val_fraction must be a number, got {self.val_fraction!r}")
        if not 0 <= self.val_fraction < 1:
            raise TrainConfigError(f"val_fraction must be in [0, 1), got {self.val_fraction!r}")
        if isinstance(self.input_noise, bool) or not isinstance(self.input_noise, int | float):
            raise TrainConfigError(f"input_noise must be a number, got {self.input_noise!r}")
        if not math.isfinite(self.input_noise) or self.input_noise < 0:
            raise TrainConfigError(f"input_noise must be >= 0 and finite, got {self.input_noise!r}")
        if not isinstance(self.all_phases, bool):
            raise TrainConfigError(f"all_phases must be a bool, got {self.all_phases!r}")
        if not isinstance(self.init, str):
            raise TrainConfigError(f"init must be a model folder path, got {self.init!r}")
        try:
            self.model_config()
        except ModelConfigError as exc:
            raise TrainConfigError(str(exc)) from None

    def dataset_config(self) -> DatasetConfig:
        """The dataset settings this run implies."""
        return DatasetConfig(
            method=self.method,
            target=self.target,
            all_phases=self.all_phases,
            normalization=self.normalization,
            val_fraction=self.val_fraction,
            seed=self.seed,
        )

    def model_config(self) -> ModelConfig:
        """The network this run trains."""
        return ModelConfig.for_method(self.method, self.hidden_size, self.num_layers)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return asdict(self)


@dataclass(frozen=True)
class DistContext:
    """Where this process sits in a (torchrun) job; world_size 1 when started alone."""

    rank: int = 0
    """Global rank."""
    world_size: int = 1
    """Number of processes."""
    local_rank: int = 0
    """Rank on this machine (picks the GPU)."""

    @property
    def is_main(self) -> bool:
        """Rank 0: validates, shows progress, writes the model."""
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        """More than one process: DDP."""
        return self.world_size > 1


def dist_from_env(env: dict[str, str] | None = None) -> DistContext:
    """The DistContext from torchrun's RANK / WORLD_SIZE / LOCAL_RANK (absent: single process)."""
    env = dict(os.environ) if env is None else env
    if "WORLD_SIZE" not in env or "RANK" not in env:
        return DistContext()
    try:
        ctx = DistContext(
            rank=int(env["RANK"]),
            world_size=int(env["WORLD_SIZE"]),
            local_rank=int(env.get("LOCAL_RANK", "0")),
        )
    except ValueError:
        raise TrainConfigError(
            f"bad torchrun environment RANK={env.get('RANK')!r} "
            f"WORLD_SIZE={env.get('WORLD_SIZE')!r} LOCAL_RANK={env.get('LOCAL_RANK')!r}"
        ) from None
    if ctx.world_size < 1 or not 0 <= ctx.rank < ctx.world_size or ctx.local_rank < 0:
        raise TrainConfigError(f"inconsistent torchrun environment {ctx}")
    return ctx


def resolve_device(device: str, ctx: DistContext) -> torch.device:
    """ "auto" → CUDA when available, else CPU; under DDP on CUDA, the GPU of the local rank."""
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda":
        if not torch.cuda.is_available():
            raise TrainConfigError("device cuda requested but CUDA is not available")
        index = ctx.local_rank if ctx.distributed else 0
        if index >= torch.cuda.device_count():
            raise TrainConfigError(
                f"local rank {index} has no GPU ({torch.cuda.device_count()} visible)"
            )
        return torch.device("cuda", index)
    return torch.device("cpu")


@dataclass
class TrainResult:
    """What a run produced."""

    out: Path | None
    """The model folder (None on ranks other than 0, which write nothing)."""
    history: list[dict[str, Any]]
    """Per epoch: {"epoch", "train_loss", "val_loss"} (val_loss None without validation)."""
    summary: dict[str, Any] = field(default_factory=dict)
    """The training summary stored in model.json."""
    model: LstmModel | None = None
    """The trained network (CPU, eval mode) on rank 0; None elsewhere."""


def masked_mse(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean squared error over the real steps: pred, target [B, T, D], mask [B, T, 1] float."""
    weight = mask.sum() * pred.shape[-1]
    return ((pred - target).square() * mask).sum() / weight.clamp_min(1.0)


def train_epoch(
    net: torch.nn.Module,
    optimiser: torch.optim.Optimizer,
    tensors: tuple[torch.Tensor, torch.Tensor, torch.Tensor],
    lengths: torch.Tensor,
    order: torch.Tensor,
    per_step: int,
    noise: tuple[float, torch.Generator] | None = None,
) -> torch.Tensor:
    """One pass over `order` (CPU indices into the sequences) in batches of `per_step`.

    `tensors` = (x [N, T, D], y [N, T, D], mask [N, T, 1] float) on the training device,
    `lengths` [N] on the CPU (each batch is cut to its longest real sequence). Returns
    (sum of loss x weight, sum of weight) over the batches, float64 [2] on the device, so the
    mean loss over real steps is their ratio (and all-reduces across processes). `noise` =
    (standard deviation, CPU generator): Gaussian noise added to each batch's inputs.
    """
    x, y, m = tensors
    sums = torch.zeros(2, dtype=torch.float64, device=x.device)
    for start in range(0, order.shape[0], per_step):
        idx_cpu = order[start : start + per_step]
        steps = int(lengths[idx_cpu].max())
        idx = idx_cpu.to(x.device, non_blocking=True)
        xb, yb, mb = x[idx, :steps], y[idx, :steps], m[idx, :steps]
        if noise is not None and noise[0] > 0:
            eps = torch.randn(xb.shape, generator=noise[1], dtype=xb.dtype)
            xb = xb + noise[0] * eps.to(xb.device)
        pred, _ = net(xb)
        loss = masked_mse(pred, yb, mb)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        weight = mb.sum().detach() * pred.shape[-1]
        sums += torch.stack([loss.detach().double() * weight, weight.double()])
    return sums


@contextlib.contextmanager
def _deterministic(enabled: bool) -> Iterator[None]:
    previous = torch.are_deterministic_algorithms_enabled()
    if enabled:
        torch.use_deterministic_algorithms(True)
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(previous)


def _check_out(out: Path, overwrite: bool) -> None:
    if out.exists() and not out.is_dir():
        raise TrainError(f"{out}: output exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise TrainError(f"{out}: output folder exists and is not empty (use --overwrite)")
    parent = next((p for p in out.absolute().parents if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise TrainError(f"{parent}: is not a folder; cannot create the output {out}")


def _split_to(split: Split, device: torch.device) -> tuple[torch.Tensor, ...]:
    mask = split.mask.to(torch.float32).unsqueeze(-1)
    return (
        split.x.to(device),
        split.y.to(device),
        mask.to(device),
        split.lengths.to(device),
    )


def _evaluate(model: LstmModel, tensors: tuple[torch.Tensor, ...], batch: int) -> float | None:
    x, y, m, _ = tensors
    if x.shape[0] == 0:
        return None
    total, weight = 0.0, 0.0
    with torch.no_grad():
        for start in range(0, x.shape[0], batch):
            sl = slice(start, start + batch)
            pred, _ = model(x[sl])
            w = float(m[sl].sum()) * pred.shape[-1]
            total += float(masked_mse(pred, y[sl], m[sl])) * w
            weight += w
    return total / max(weight, 1.0)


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


def _write_model_dir(
    out: Path,
    overwrite: bool,
    model: LstmModel,
    header: ModelHeader,
    resolved: dict[str, Any],
    history: list[dict[str, Any]],
) -> None:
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


def train(
    data_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    config: TrainConfig,
    *,
    progress: bool = True,
    overwrite: bool = False,
) -> TrainResult:
    """Train on the trials of `data_dir` and write the model folder `out_dir` (module docstring).

    Raises `DatasetError` for bad data, `TrainError` for a bad configuration, an existing
    non-empty `out_dir` (unless `overwrite`) or a loss that turns NaN. Under torchrun every
    process calls this; only rank 0 returns an `out`.
    """
    ctx = dist_from_env()
    out = Path(out_dir)
    if ctx.is_main:
        _check_out(out, overwrite)
    device = resolve_device(config.device, ctx)
    started_group = False
    if ctx.distributed and not dist.is_initialized():
        if device.type == "cuda":
            torch.cuda.set_device(device)
        dist.init_process_group(backend="nccl" if device.type == "cuda" else "gloo")
        started_group = True
    threads = torch.get_num_threads()
    try:
        if device.type == "cpu" and config.threads > 0:
            torch.set_num_threads(config.threads)
        with _deterministic(device.type == "cpu"):
            return _train(Path(data_dir), out, config, ctx, device, progress, overwrite)
    finally:
        torch.set_num_threads(threads)
        if started_group:
            dist.destroy_process_group()


def _init_model(config: TrainConfig) -> LoadedModel:
    """The `init` model, checked against the run (TrainError naming the mismatch)."""
    start = load_model(config.init)
    h = start.header
    if (h.method, h.target) != (config.method, config.target):
        raise TrainError(
            f"{config.init}: a {h.method} model with target {h.target}, "
            f"not {config.method} / {config.target}"
        )
    if h.config != config.model_config():
        raise TrainError(f"{config.init}: network size differs from this run's")
    return start


def _train(
    data_dir: Path,
    out: Path,
    config: TrainConfig,
    ctx: DistContext,
    device: torch.device,
    progress: bool,
    overwrite: bool,
) -> TrainResult:
    t0 = time.monotonic()
    start = _init_model(config) if config.init else None
    norms = (start.header.input_norm, start.header.target_norm) if start else None
    data: TrialSet = load_dataset(data_dir, config.dataset_config(), norms=norms)
    torch.manual_seed(config.seed)
    model = LstmModel(config.model_config())
    if start is not None:
        model.load_state_dict(start.model.state_dict())
    model = model.to(device)
    net: torch.nn.Module = model
    if ctx.distributed:
        device_ids = [device.index] if device.type == "cuda" else None
        net = DistributedDataParallel(model, device_ids=device_ids)
    optimiser = torch.optim.Adam(net.parameters(), lr=config.lr)

    x, y, m, _ = _split_to(data.train, device)
    lengths_cpu = data.train.lengths
    val_tensors = _split_to(data.val, device)
    n_train = x.shape[0]
    per_step = math.ceil(config.batch_size / ctx.world_size)
    sampler = DistributedSampler(
        range(n_train),
        num_replicas=ctx.world_size,
        rank=ctx.rank,
        shuffle=True,
        seed=config.seed,
    )
    history: list[dict[str, Any]] = []
    stopper = _Stopper()
    bar = tqdm(
        range(1, config.epochs + 1),
        desc=f"train {config.method}",
        unit="epoch",
        disable=not (progress and ctx.is_main),
        file=sys.stderr,
        dynamic_ncols=True,
    )
    for epoch in bar:
        net.train()
        sampler.set_epoch(epoch)
        order = torch.tensor(list(sampler), dtype=torch.long)
        noise = None
        if config.input_noise > 0:
            gen = torch.Generator().manual_seed(config.seed * 100_003 + 1000 * epoch + ctx.rank)
            noise = (config.input_noise, gen)
        sums = train_epoch(net, optimiser, (x, y, m), lengths_cpu, order, per_step, noise)
        if ctx.distributed:
            dist.all_reduce(sums)
        train_loss = float(sums[0] / sums[1].clamp_min(1.0))
        if not math.isfinite(train_loss):
            raise TrainError(f"training loss became {train_loss} at epoch {epoch} (lower --lr?)")
        val_loss = None
        if ctx.is_main:
            model.eval()
            val_loss = _evaluate(model, val_tensors, max(per_step, config.batch_size))
        history.append({"epoch": epoch, "train_loss": train_loss, "val_loss": val_loss})
        bar.set_postfix(
            loss=f"{train_loss:.3e}", val="-" if val_loss is None else f"{val_loss:.3e}"
        )
        if config.patience > 0 and _early_stop(stopper, model, val_loss, config.patience, ctx):
            break
    bar.close()
    if config.patience > 0 and stopper.best_state is not None:
        model.load_state_dict(stopper.best_state)

    if not ctx.is_main:
        if ctx.distributed:
            dist.barrier()
        return TrainResult(out=None, history=history)

    summary = _summary(data, config, ctx, device, history, time.monotonic() - t0)
    header = ModelHeader(
        method=config.method,
        target=config.target,
        config=config.model_config(),
        input_norm=data.input_norm,
        target_norm=data.target_norm,
        period_s=data.config.period_s,
        horizon_s=data.config.horizon_s,
        training=summary,
    )
    resolved = {
        "train": config.to_dict(),
        "dataset": data.config.to_dict(),
        "model": config.model_config().to_dict(),
        "data": str(data_dir.resolve()),
        "out": str(out.resolve()),
        "device": str(device),
        "world_size": ctx.world_size,
        "per_process_batch": per_step,
        "code_version": __version__,
        "torch_version": torch.__version__,
    }
    model.to("cpu")
    try:
        _write_model_dir(out, overwrite, model, header, resolved, history)
    finally:
        if ctx.distributed:
            dist.barrier()
    return TrainResult(out=out, history=history, summary=summary, model=model.eval())


@dataclass
class _Stopper:
    """Validation-loss stopping: the best epoch so far and its weights."""

    best_loss: float = math.inf
    best_state: dict[str, torch.Tensor] | None = None
    since_best: int = 0


def _early_stop(
    stopper: _Stopper,
    model: torch.nn.Module,
    val_loss: float | None,
    patience: int,
    ctx: DistContext,
) -> bool:
    """Records this epoch's validation loss (main process); whether to stop now, agreed by
    every process."""
    stop = False
    if ctx.is_main and val_loss is not None:
        if val_loss < stopper.best_loss:
            stopper.best_loss = val_loss
            stopper.best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            stopper.since_best = 0
        else:
            stopper.since_best += 1
        stop = stopper.since_best >= patience
    if ctx.distributed:
        flag = torch.tensor([1 if stop else 0])
        dist.broadcast(flag, 0)
        stop = bool(flag.item())
    return stop


def _summary(
    data: TrialSet,
    config: TrainConfig,
    ctx: DistContext,
    device: torch.device,
    history: list[dict[str, Any]],
    wall_s: float,
) -> dict[str, Any]:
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
