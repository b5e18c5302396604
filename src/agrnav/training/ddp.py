"""Process-group helpers for multi-process training (torchrun / DistributedDataParallel).

`torchrun --nproc_per_node N --no-python agrnav ssc train --config FILE` sets RANK, WORLD_SIZE,
LOCAL_RANK, MASTER_ADDR and MASTER_PORT; `init_distributed` reads them. Without them training is a
single process. Backend: NCCL on CUDA, gloo on CPU. `launch_local` starts N CPU processes with
torch.multiprocessing for tests and for machines without torchrun.

Validation is sharded with `ShardSampler` (frame i goes to rank i mod N, no padding), so reducing
the confusion matrices with a sum counts every frame exactly once, unlike DistributedSampler, which
pads the last round with duplicates.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator
from dataclasses import dataclass

import torch
import torch.distributed as dist

from agrnav.errors import BadArgumentError


@dataclass(frozen=True)
class DistContext:
    """Where this process stands: rank among world_size and the device it computes on."""

    rank: int
    world_size: int
    local_rank: int
    device: torch.device

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1


def resolve_device(name: str, local_rank: int = 0) -> torch.device:
    """'auto' -> cuda:local_rank if available else cpu; 'cuda' -> cuda:local_rank; 'cpu' -> cpu."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda":
        if not torch.cuda.is_available():
            raise BadArgumentError("device: expected an available CUDA device for 'cuda', found none")
        return torch.device("cuda", local_rank)
    if name == "cpu":
        return torch.device("cpu")
    raise BadArgumentError(f"device: expected 'cpu', 'cuda' or 'auto', found {name!r}")


def init_distributed(device: str) -> DistContext:
    """Join the process group described by the torchrun environment, or run single-process."""
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", str(rank)))
    dev = resolve_device(device, local_rank)
    if world_size > 1 and not dist.is_initialized():
        if dev.type == "cuda":
            torch.cuda.set_device(dev)
        dist.init_process_group(backend="nccl" if dev.type == "cuda" else "gloo", rank=rank, world_size=world_size)
    return DistContext(rank=rank, world_size=world_size, local_rank=local_rank, device=dev)


def cleanup(ctx: DistContext) -> None:
    if ctx.distributed and dist.is_initialized():
        dist.destroy_process_group()


def all_reduce_sum(t: torch.Tensor, ctx: DistContext) -> torch.Tensor:
    """Sum of `t` over ranks (a new tensor; the input is left alone). Identity when single-process."""
    out = t.clone()
    if ctx.distributed:
        # gloo reduces int64 and float64 exactly; move to the compute device for NCCL.
        moved = out.to(ctx.device)
        dist.all_reduce(moved, op=dist.ReduceOp.SUM)
        out = moved.to(t.device)
    return out


def broadcast_flag(flag: bool, ctx: DistContext) -> bool:
    """Rank 0's decision, shared by all ranks (so a time budget stops every rank at the same step)."""
    if not ctx.distributed:
        return flag
    t = torch.tensor([1 if flag else 0], dtype=torch.int64, device=ctx.device)
    dist.broadcast(t, src=0)
    return bool(t.item())


def barrier(ctx: DistContext) -> None:
    if ctx.distributed:
        dist.barrier()


class ShardSampler(torch.utils.data.Sampler[int]):
    """Indices rank, rank + N, rank + 2N, ... of a dataset of `length`: a partition, no padding."""

    def __init__(self, length: int, rank: int, world_size: int) -> None:
        if world_size < 1 or not 0 <= rank < world_size:
            raise BadArgumentError(f"ShardSampler: expected 0 <= rank < world_size, found rank={rank}, "
                                   f"world_size={world_size}")
        self.indices = list(range(rank, length, world_size))

    def __iter__(self) -> Iterator[int]:
        return iter(self.indices)

    def __len__(self) -> int:
        return len(self.indices)


def free_port() -> int:
    """A TCP port free on localhost right now (for MASTER_PORT of a local launch)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _local_worker(rank: int, world_size: int, port: int, fn, args: tuple) -> None:
    os.environ.update({"RANK": str(rank), "WORLD_SIZE": str(world_size), "LOCAL_RANK": str(rank),
                       "MASTER_ADDR": "127.0.0.1", "MASTER_PORT": str(port)})
    # Each rank gets one thread: N ranks must not oversubscribe the cores.
    torch.set_num_threads(1)
    fn(*args)


def launch_local(fn, args: tuple, world_size: int) -> None:
    """Run fn(*args) in `world_size` CPU processes joined as one gloo group (like torchrun).

    `fn` must be importable (a module-level function) because the workers are spawned.
    """
    if world_size < 1:
        raise BadArgumentError(f"launch_local: world_size expected >= 1, found {world_size}")
    import torch.multiprocessing as mp

    mp.spawn(_local_worker, args=(world_size, free_port(), fn, args), nprocs=world_size, join=True)
