"""One env step as CUDA graph(s): capture once, launch per step, eager fallback (the only copy).

A step is a list of segments run in order. A segment is a callable of Warp launches, or a
`Segment(fn, uses_torch=True)` of torch operations (e.g. a frozen TorchScript network between two
groups of Warp kernels). `CapturedStep` runs them in one of three modes:

- "graph":    the whole step is one graph. Warp-only steps are captured by Warp (`wp.ScopedCapture`);
              steps with torch segments by `torch.cuda.graph`, with Warp's launches registered as an
              external capture on the same stream (`wp.capture_begin(external=True)`), so one replay
              runs Warp kernels and torch kernels alike;
- "segments": each run of Warp segments is a Warp graph, torch segments run eagerly between them;
- "eager":    plain launches (the CPU default, or `HELOM_CUDA_GRAPH=0`; `graphs_enabled`).

The first call runs the step eagerly (it compiles every kernel and warms the torch code up; it is
also that call's work), then captures it: a capture only records, so the state advances once per
call. A capture that fails falls back one mode ("graph" -> "segments" -> "eager") with a warning,
so a GPU run never dies of a capture problem; it only gets slower. A graph keeps the addresses of
every array it touched, so callers must never rebind the arrays or tensors their segments read or
write (copy into them instead). `version` (e.g. `BatchedSim.graph_version`) forces a re-capture
when it changes (substep hooks added, model arrays replaced).

Warp also captures on the CPU (its graphs replay the recorded launches in C++), so tests can check
"segments" and Warp-only "graph" steps against eager ones there; torch segments are captured on CUDA only.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch
import warp as wp

from helom.sim.device import cuda_graphs_enabled

MODES = ("graph", "segments", "eager")


def graphs_enabled(device: str) -> bool:
    """Capture graphs on this Warp device? On GPUs unless HELOM_CUDA_GRAPH=0; on the CPU only with
    HELOM_CUDA_GRAPH=cpu (Warp's CPU graphs: tests of the captured path, or fewer launches on the CPU).

    Results are the same either way (tests check it); graphs only remove launch overhead."""
    if str(device) == "cpu":
        return os.environ.get("HELOM_CUDA_GRAPH", "1") == "cpu"
    return cuda_graphs_enabled(str(device))


@dataclass(frozen=True)
class Segment:
    """Part of a step: `fn()` issues Warp launches (default) or torch operations (`uses_torch`)."""

    fn: Callable[[], None]
    """The work; it must not allocate arrays it keeps, rebind buffers or sync with the host."""
    uses_torch: bool = False
    """True for torch operations (captured by torch.cuda.graph on CUDA, eager in "segments")."""
    warmup: Callable[[], None] | None = None
    """Side-effect-free call run a few times before a torch capture (TorchScript profiles its first
    calls and optimizes afterwards: that must not happen during the capture)."""


def _as_segment(s: Segment | Callable[[], None]) -> Segment:
    return s if isinstance(s, Segment) else Segment(s)


class CapturedStep:
    """`step()` runs the segments as graph(s) when it can (module doc); `mode` says how."""

    def __init__(
        self,
        name: str,
        device: str,
        segments: Sequence[Segment | Callable[[], None]],
        *,
        enabled: bool | None = None,
        version: Callable[[], int] | None = None,
        torch_warmup_calls: int = 3,
    ) -> None:
        """name: for warnings; device: Warp device name; enabled: None = `graphs_enabled(device)`,
        True forces graphs (also on the CPU)."""
        self.name = name
        self.device = wp.get_device(device)
        self.segments = [_as_segment(s) for s in segments]
        if not self.segments:
            raise ValueError(f"helom/sim/graph.py CapturedStep {name!r}: no segments")
        if enabled is None:
            enabled = graphs_enabled(str(self.device))
        self.mode = "graph" if enabled else "eager"
        if self.mode == "graph" and self.has_torch and not self.device.is_cuda:
            self.mode = "segments"  # torch ops are captured by torch.cuda.graph only
        self._version = version
        self._captured_version: int | None = None
        self._warmup_calls = int(torch_warmup_calls)
        self._plan: list | None = None  # what one launch runs: ("warp", graph) / ("torch", segment)
        self._torch_graph = None
        self._keep: list = []  # objects the torch graph needs alive (Warp's Graph of the capture)
        self._torch_streams: dict[int, torch.cuda.Stream] = {}  # Warp stream handle -> torch view

    @property
    def has_torch(self) -> bool:
        return any(s.uses_torch for s in self.segments)

    @property
    def uses_graphs(self) -> bool:
        """Whether the step runs (at least partly) as graphs: False when eager, or after a failed capture."""
        return self.mode != "eager"

    def invalidate(self) -> None:
        """Drop the captured graph(s); the next `step()` runs eagerly and captures again."""
        self._plan = None
        self._torch_graph = None
        self._keep = []

    def step(self) -> None:
        with wp.ScopedDevice(self.device):
            if self.mode == "eager":
                self._run_eager()
                return
            if self._version is not None and self._version() != self._captured_version:
                self.invalidate()
            if self._plan is None:
                self._run_eager()  # compiles and warms up; it is this call's work (a capture only records)
                self._captured_version = self._version() if self._version is not None else None
                self._capture()
                return
            self._launch()

    __call__ = step

    # ---- running -------------------------------------------------------------------------------------
    def _run_eager(self) -> None:
        for s in self.segments:
            if s.uses_torch:
                with self._torch_on_warp_stream():
                    s.fn()
            else:
                s.fn()

    def _torch_on_warp_stream(self):
        """torch ops on Warp's current stream (ordered with the Warp launches around them)."""
        if not self.device.is_cuda:
            return contextlib.nullcontext()
        ws = self.device.stream
        ts = self._torch_streams.get(ws.cuda_stream)
        if ts is None:
            ts = self._torch_streams[ws.cuda_stream] = wp.stream_to_torch(ws)
        return torch.cuda.stream(ts)

    def _launch(self) -> None:
        if self._torch_graph is not None:
            with self._torch_on_warp_stream():
                self._torch_graph.replay()
            return
        for kind, item in self._plan:
            if kind == "warp":
                wp.capture_launch(item)
            else:
                with self._torch_on_warp_stream():
                    item.fn()

    # ---- capturing -----------------------------------------------------------------------------------
    def _capture(self) -> None:
        while self.mode != "eager":
            try:
                if self.mode == "graph" and self.has_torch:
                    self._capture_torch()
                else:
                    self._plan = self._capture_warp_runs(whole=self.mode == "graph")
                return
            except Exception as e:  # noqa: BLE001 - a failed capture must not cost a GPU run
                self.invalidate()
                # Without torch segments "segments" is the same single Warp graph: go eager at once.
                nxt = MODES[MODES.index(self.mode) + 1] if self.has_torch else "eager"
                warnings.warn(
                    f"CapturedStep {self.name!r}: {self.mode!r} capture failed ({type(e).__name__}: {e}); "
                    f"running as {nxt!r} from now on (slower; HELOM_CUDA_GRAPH=0 skips the attempt)",
                    RuntimeWarning,
                    stacklevel=4,
                )
                self.mode = nxt

    def _capture_warp_runs(self, whole: bool) -> list:
        """Each maximal run of Warp segments (all of them when `whole`) as one Warp graph."""
        plan: list = []
        run: list[Segment] = []

        def flush() -> None:
            if run:
                fns = list(run)
                with wp.ScopedCapture(device=self.device) as capture:
                    for s in fns:
                        s.fn()
                plan.append(("warp", capture.graph))
                run.clear()

        for s in self.segments:
            if s.uses_torch and not whole:
                flush()
                plan.append(("torch", s))
            else:
                run.append(s)
        flush()
        return plan

    def _capture_torch(self) -> None:
        """The whole step as one torch CUDA graph, Warp launches registered as an external capture."""
        dev = self.device
        tdev = torch.device(f"cuda:{dev.ordinal}")
        # torch refuses to capture on blocking streams (Warp's own are blocking): a fresh torch stream,
        # wrapped for Warp, carries the capture.
        stream = torch.cuda.Stream(device=tdev)
        stream.wait_stream(wp.stream_to_torch(dev.stream))
        warmups = [s.warmup for s in self.segments if s.uses_torch and s.warmup is not None]
        if warmups:
            with torch.cuda.stream(stream):
                for _ in range(self._warmup_calls):
                    for w in warmups:
                        w()
            stream.synchronize()
        warp_stream = wp.stream_from_torch(stream)
        graph = torch.cuda.CUDAGraph()
        with (
            wp.ScopedStream(warp_stream),
            torch.cuda.graph(graph, stream=stream, capture_error_mode="thread_local"),
            # Registers torch's capture with Warp: Warp's own graph-aware code (mujoco_warp's solver
            # loop, a conditional node) then records into it instead of reading back to the host.
            wp.ScopedCapture(
                stream=warp_stream,
                force_module_load=False,
                external=True,
                capture_mode=wp.CaptureMode.THREAD_LOCAL,
            ) as warp_capture,
        ):
            for s in self.segments:
                s.fn()
        self._torch_graph = graph
        self._keep = [warp_capture.graph, stream, warp_stream]
        self._plan = []
