"""Where a training process sits in a torchrun job, and the device it trains on.

`dist_from_env` reads torchrun's RANK / WORLD_SIZE / LOCAL_RANK (absent: a single process);
`resolve_device` turns `TrainConfig.device` into a torch device, under DDP on CUDA the GPU of
the local rank.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch

from bilate.train_config import TrainConfigError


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
