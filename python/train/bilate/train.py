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

This module holds the loop; the settings are `bilate.train_config.TrainConfig`, the torchrun
context and device `bilate.distributed`, the model folder `bilate.train_output`.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DistributedSampler
from tqdm import tqdm

from bilate import __version__
from bilate.dataset import Split, TrialSet, load_dataset
from bilate.distributed import DistContext, dist_from_env, resolve_device
from bilate.export import LoadedModel, ModelHeader, load_model
from bilate.models import LstmModel
from bilate.train_config import TrainConfig, TrainError
from bilate.train_output import check_out, training_summary, write_model_dir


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
        check_out(out, overwrite)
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
    want = config.model_config()
    if h.config.initial_state != want.initial_state:
        raise TrainError(
            f"{config.init}: initial_state is {h.config.initial_state!r}, this run's "
            f"{want.initial_state!r}"
        )
    if h.config != want:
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

    summary = training_summary(data, config, ctx, device, history, time.monotonic() - t0)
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
        write_model_dir(out, overwrite, model, header, resolved, history)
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
