"""The PPO mini-batch step as one replayed CUDA graph (`PPOConfig.cuda_graph`, issue 13).

A planner update is 20 mini-batch steps of a few hundred small kernels each (gather, two networks over
s_t and L2C2's s_bar, the losses, backward, two gradient clips, fused Adam): on an H200 0.27 s of its
0.34 s are kernels and the rest is the host launching them (docs/PERFORMANCE.md, the PPO update). A
graph launches the whole step at once.

Why not `helom.sim.graph.CapturedStep` (the envs' one graph helper): that one orders torch work on
Warp's stream and captures a step whose first call may be repeated harmlessly (its warm-up callables
have no side effects). A training step has side effects every call (Adam moves the weights), so here
the warm-up calls are real mini-batch steps of the update, run on a side stream as torch's
whole-network capture recipe asks, and everything else stays on torch's current stream.

The captured step reads its mini-batch through one static index tensor (`idx`, copied in before each
replay) from the rollout buffers, which are never rebound; the learning rate is a device tensor (the
graph reads its current value); gradients live in the graph's memory pool from the capture on. A
capture that fails falls back to eager steps with a warning: the run only gets slower.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import torch


class GraphedMiniBatchStep:
    """`step(idx)` runs `fn(idx)`: eagerly for the first `warmup` calls, then captured once and replayed."""

    def __init__(self, fn: Callable[[torch.Tensor], None], device: torch.device, warmup: int = 2) -> None:
        """fn(idx): one whole training step on the samples idx (long, the same size every call); it
        must not sync with the host, rebind the tensors it reads, or depend on anything but idx and
        device state."""
        self.fn = fn
        self.device = torch.device(device)
        self.idx: torch.Tensor | None = None
        """The static index tensor the captured step reads (a copy of the first call's idx)."""
        self.warmup = int(warmup)
        self.calls = 0
        self.graph: torch.cuda.CUDAGraph | None = None
        self.mode = "graph"
        """"graph", or "eager" after a failed capture."""

    def step(self, idx: torch.Tensor) -> None:
        if self.mode == "eager":
            self.fn(idx)
            return
        if self.idx is None:
            self.idx = idx.clone()
        else:
            self.idx.copy_(idx)
        if self.graph is not None:
            self.graph.replay()
            return
        if self.calls < self.warmup:
            self._warm()
            return
        try:
            graph = torch.cuda.CUDAGraph()
            with torch.cuda.graph(graph):
                self.fn(self.idx)
        except Exception as e:  # noqa: BLE001 - a failed capture must not cost a GPU run
            warnings.warn(
                f"PPO mini-batch step: CUDA graph capture failed ({type(e).__name__}: {e}); running the "
                "update eagerly from now on (slower; PPOConfig.cuda_graph=false skips the attempt)",
                RuntimeWarning,
                stacklevel=3,
            )
            self.mode = "eager"
            self.fn(idx)  # the capture only recorded: this mini-batch's step is still owed
            return
        self.graph = graph
        graph.replay()  # likewise

    __call__ = step

    def _warm(self) -> None:
        """A real step on a side stream (autograd and the fused optimizer set their streams up there, so
        the capture sees only steady-state work)."""
        current = torch.cuda.current_stream(self.device)
        side = torch.cuda.Stream(device=self.device)
        side.wait_stream(current)
        with torch.cuda.stream(side):
            self.fn(self.idx)
        current.wait_stream(side)
        self.calls += 1
