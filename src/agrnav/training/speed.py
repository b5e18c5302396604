"""Inference speed of the registered networks: latency, FPS, parameters, MACs, peak memory.

The published SCONet/AGRNav timings were taken without GPU synchronisation (docs/facts.md
section 2, "Timings"); here every CUDA timing brackets the forward pass with
torch.cuda.synchronize(), so the number is the time until the logits exist.

- `measure(model_name, grid, ...)`: one model, warm-up then `iters` timed batch forwards under
  torch.inference_mode; median and 90th-percentile latency in ms, FPS = batch * 1000 / median.
- `compare(model_names, grid, ...)`: several models in one process, timed round-robin (one forward
  of each per round, the order reversed every other round), so that load from other processes and
  thermal drift hit every model alike and the latency ratios can be trusted.
- `compare_dtypes(model_name, grid, dtypes, ...)`: one model in several precisions, the same way.
- Models run in the layout the navigation Predictor gives them (`inference_layout`: a bf16 head
  channels-last on CPU), so these figures are the ones the robot gets.

MACs are counted with torch.utils.flop_counter.FlopCounterMode on one forward on the "meta" device
(shapes only, no compute): the counter counts multiply-add FLOPs of convolutions and matrix
products as 2 each, so MACs = FLOPs / 2; element-wise ops (ReLU, BN, softmax) are not counted.

Peak memory: on CUDA, torch.cuda.max_memory_allocated() over the timed forwards minus what was
allocated before them (weights and input), i.e. the activations' peak. On CPU there is no
allocator statistic, so it is the growth of the process's peak resident set size
(resource.getrusage ru_maxrss) over the first forward: a lower bound, 0 when an earlier
allocation in the same process was already larger (run one model per process for a clean figure).
"""

from __future__ import annotations

import resource
import sys
import time
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from agrnav.errors import BadArgumentError
from agrnav.perception.predictor import TORCH_DTYPES, inference_layout
from agrnav.perception.registry import build_model, model_names

#: Precision names -> torch dtypes: the Predictor's, so timing and navigation accept the same names.
DTYPES = TORCH_DTYPES


def _check(grid: Sequence[int], device: str, dtype: str, batch: int, warmup: int, iters: int) -> torch.device:
    if len(grid) != 3 or any(int(n) < 1 for n in grid):
        raise BadArgumentError(f"grid: expected 3 positive ints X Y Z, found {list(grid)}")
    if dtype not in DTYPES:
        raise BadArgumentError(f"dtype: expected one of {sorted(DTYPES)}, found {dtype!r}")
    if batch < 1 or warmup < 0 or iters < 1:
        raise BadArgumentError(f"batch, warmup, iters: expected >= 1, >= 0, >= 1, found {batch}, {warmup}, {iters}")
    dev = torch.device(device)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise BadArgumentError(f"device: expected an available device, found {device!r} but CUDA is not available")
    return dev


def _build(name: str, grid: Sequence[int], model_kwargs: dict | None) -> nn.Module:
    if name not in model_names():
        raise BadArgumentError(f"model name: expected one of {model_names()}, found {name!r}")
    kwargs = dict(model_kwargs or {})
    kwargs.setdefault("grid_z", int(grid[2]))
    return build_model(name, **kwargs)


def count_macs(model: nn.Module, grid: Sequence[int], batch: int = 1) -> int:
    """Multiply-accumulates of one forward of `batch` frames (conv + matmul), counted on meta tensors."""
    from torch.utils.flop_counter import FlopCounterMode

    meta = _clone_to_meta(model)
    x = torch.zeros(batch, int(getattr(model, "in_channels", 1)), *[int(n) for n in grid], device="meta")
    counter = FlopCounterMode(display=False)
    with counter, torch.no_grad():
        meta(x)
    return int(counter.get_total_flops()) // 2


def _clone_to_meta(model: nn.Module) -> nn.Module:
    import copy

    clone = copy.deepcopy(model)
    return clone.to("meta")


def _sync(dev: torch.device) -> None:
    if dev.type == "cuda":
        torch.cuda.synchronize(dev)


def _input(grid: Sequence[int], batch: int, dev: torch.device, dtype: torch.dtype, seed: int,
           channels: int = 1) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    x = (torch.rand(batch, channels, *[int(n) for n in grid], generator=g) < 0.1).to(dtype)  # ~10 % set
    return x.to(dev)


def _maxrss_bytes() -> int:
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(rss) if sys.platform == "darwin" else int(rss) * 1024  # Linux reports KiB


class _Timed:
    """One model prepared for timing: built, moved, warmed up; `once()` times one forward in ms."""

    def __init__(self, name: str, grid: Sequence[int], dev: torch.device, dtype: str, batch: int, warmup: int,
                 model_kwargs: dict | None, seed: int) -> None:
        self.name, self.dev, self.batch = name, dev, batch
        model = _build(name, grid, model_kwargs).eval()
        self.params = sum(p.numel() for p in model.parameters())
        self.macs = count_macs(model, grid, batch)
        self.model = inference_layout(model.to(dev, DTYPES[dtype]), dev, DTYPES[dtype])  # as the Predictor runs it
        self.dtype = dtype
        self.x = _input(grid, batch, dev, DTYPES[dtype], seed, int(getattr(model, "in_channels", 1)))
        if dev.type == "cuda":
            _sync(dev)
            torch.cuda.reset_peak_memory_stats(dev)
            self._base = torch.cuda.memory_allocated(dev)
        rss0 = _maxrss_bytes()
        for _ in range(max(warmup, 1)):  # at least one untimed call: lazy init, allocator, kernels
            self.once()
        self.peak_mem_bytes = (torch.cuda.max_memory_allocated(dev) - self._base if dev.type == "cuda"
                               else max(_maxrss_bytes() - rss0, 0))
        self.times_ms: list[float] = []

    def once(self) -> float:
        with torch.inference_mode():
            _sync(self.dev)
            t0 = time.perf_counter()
            self.model(self.x)
            _sync(self.dev)
        return (time.perf_counter() - t0) * 1e3

    def result(self) -> dict:
        t = np.asarray(self.times_ms)
        median = float(np.median(t))
        return {"model": self.name, "median_ms": median, "p90_ms": float(np.percentile(t, 90)),
                "min_ms": float(t.min()), "fps": self.batch * 1e3 / median, "params": self.params,
                "macs": self.macs, "peak_mem_bytes": int(self.peak_mem_bytes), "iters": int(t.size),
                "batch": self.batch}


def measure(model_name: str, grid: Sequence[int], device: str = "cpu", dtype: str = "fp32", batch: int = 1,
            warmup: int = 3, iters: int = 20, model_kwargs: dict | None = None, seed: int = 0) -> dict:
    """Latency of `model_name` at `grid` = (X, Y, Z): dict(median_ms, p90_ms, min_ms, fps, params, macs,
    peak_mem_bytes, iters, batch, model, grid, device, dtype, threads)."""
    dev = _check(grid, device, dtype, batch, warmup, iters)
    timed = _Timed(model_name, grid, dev, dtype, batch, warmup, model_kwargs, seed)
    timed.times_ms = [timed.once() for _ in range(iters)]
    return {**timed.result(), "grid": [int(n) for n in grid], "device": str(dev), "dtype": dtype,
            "threads": torch.get_num_threads()}


def compare(models: Sequence[str], grid: Sequence[int], device: str = "cpu", dtype: str = "fp32", batch: int = 1,
            warmup: int = 2, iters: int = 10, seed: int = 0, in_channels: int = 1) -> dict[str, dict]:
    """`measure` for several models in one process, interleaved; each result also has `ratio` =
    its median latency / the first model's median latency. `in_channels` 2 times the 2-channel form."""
    if len(models) < 1 or len(set(models)) != len(models):
        raise BadArgumentError(f"models: expected distinct model names, found {list(models)}")
    dev = _check(grid, device, dtype, batch, warmup, iters)
    kw = {"in_channels": int(in_channels)} if in_channels != 1 else None
    timed = [_Timed(m, grid, dev, dtype, batch, warmup, kw, seed) for m in models]
    return dict(zip(models, _round_robin(timed, iters, grid, dev)))


def compare_dtypes(model_name: str, grid: Sequence[int], dtypes: Sequence[str], device: str = "cpu",
                   batch: int = 1, warmup: int = 2, iters: int = 10, seed: int = 0,
                   in_channels: int = 1) -> dict[str, dict]:
    """`measure` of one model in several precisions in one process, interleaved as in `compare`;
    keyed by dtype, each with `ratio` = its median latency / the first dtype's."""
    if len(dtypes) < 1 or len(set(dtypes)) != len(dtypes):
        raise BadArgumentError(f"dtypes: expected distinct precisions, found {list(dtypes)}")
    dev = None
    for d in dtypes:
        dev = _check(grid, device, d, batch, warmup, iters)
    kw = {"in_channels": int(in_channels)} if in_channels != 1 else None
    timed = [_Timed(model_name, grid, dev, d, batch, warmup, kw, seed) for d in dtypes]
    return dict(zip(dtypes, _round_robin(timed, iters, grid, dev)))


def _round_robin(timed: list[_Timed], iters: int, grid: Sequence[int], dev: torch.device) -> list[dict]:
    """Time one forward of each per round (order reversed every other round); results with `ratio`
    to the first."""
    for r in range(iters):
        for t in (timed if r % 2 == 0 else timed[::-1]):
            t.times_ms.append(t.once())
    out = [{**t.result(), "grid": [int(n) for n in grid], "device": str(dev), "dtype": t.dtype,
            "threads": torch.get_num_threads()} for t in timed]
    for res in out:
        res["ratio"] = res["median_ms"] / out[0]["median_ms"]
    return out
