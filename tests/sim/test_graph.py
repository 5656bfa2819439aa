"""helom/sim/graph.py CapturedStep: capture once, launch per step, eager fallback.

Warp captures graphs on the CPU too, so the "graph" and "segments" modes run here on toy kernels;
the torch.cuda.graph path (torch segments inside the capture) needs CUDA and is skipped without it.
"""

from __future__ import annotations

import warnings

import pytest
import torch
import warp as wp
from capture_stubs import FailingCapture

from helom.sim.graph import CapturedStep, Segment, graphs_enabled

wp.set_module_options({"enable_backward": False})


@wp.kernel
def _affine(scale: float, shift: float, x: wp.array[float]):
    i = wp.tid()
    x[i] = scale * x[i] + shift


class _Toy:
    """x <- 2 x + shift (Warp), then y <- y + x (torch), then x <- x - 1 (Warp): order matters."""

    def __init__(self, device: str, shift: float = 1.0):
        self.device = device
        self.shift = shift
        self.x = wp.zeros(4, dtype=float, device=device)
        self.x_t = wp.to_torch(self.x)
        self.y_t = torch.zeros(4, device=wp.device_to_torch(device))
        self.x_t.copy_(torch.arange(4.0))

    def pre(self):
        wp.launch(_affine, dim=4, inputs=[2.0, self.shift, self.x], device=self.device)

    def net(self):
        self.y_t.add_(self.x_t)

    def post(self):
        wp.launch(_affine, dim=4, inputs=[1.0, -1.0, self.x], device=self.device)

    def step(self, enabled, torch_part=True, **kw):
        segs = [self.pre, self.post]
        if torch_part:
            segs.insert(1, Segment(self.net, uses_torch=True))
        return CapturedStep("toy", self.device, segs, enabled=enabled, **kw)


def _run(device: str, enabled: bool, calls: int = 4, torch_part: bool = True):
    toy = _Toy(device)
    step = toy.step(enabled, torch_part)
    for _ in range(calls):
        step()
    wp.synchronize_device(device)
    return toy, step


def test_warp_only_step_is_one_graph_and_matches_eager():
    eager, s0 = _run("cpu", False, torch_part=False)
    graph, s1 = _run("cpu", True, torch_part=False)
    assert s0.mode == "eager" and not s0.uses_graphs
    assert s1.mode == "graph" and s1.uses_graphs
    assert [k for k, _ in s1._plan] == ["warp"]
    # once per call: the capture after the first (eager) call records, it does not run the step again
    torch.testing.assert_close(graph.x_t, eager.x_t, rtol=0, atol=0)
    x = torch.arange(4.0)
    for _ in range(4):
        x = 2 * x + 1 - 1
    torch.testing.assert_close(eager.x_t, x)


def test_torch_segments_run_eagerly_between_warp_graphs_on_the_cpu():
    eager, _ = _run("cpu", False)
    graph, step = _run("cpu", True)
    assert step.mode == "segments" and [k for k, _ in step._plan] == ["warp", "torch", "warp"]
    torch.testing.assert_close(graph.x_t, eager.x_t, rtol=0, atol=0)
    torch.testing.assert_close(graph.y_t, eager.y_t, rtol=0, atol=0)
    assert float(eager.y_t.abs().sum()) > 0


def test_failed_capture_warns_and_goes_eager(monkeypatch):
    eager, _ = _run("cpu", False)
    toy = _Toy("cpu")
    step = toy.step(True)
    monkeypatch.setattr(wp, "ScopedCapture", FailingCapture)
    with pytest.warns(RuntimeWarning, match="'segments' capture failed.*running as 'eager'"):
        step()
    assert step.mode == "eager" and not step.uses_graphs
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no second attempt, no second warning
        for _ in range(3):
            step()
    torch.testing.assert_close(toy.x_t, eager.x_t, rtol=0, atol=0)
    torch.testing.assert_close(toy.y_t, eager.y_t, rtol=0, atol=0)


def test_version_change_recaptures():
    """A graph bakes in its launch arguments; a new `version` (BatchedSim.invalidate_graph) re-captures."""
    version = [0]
    toy = _Toy("cpu", shift=1.0)
    step = toy.step(True, torch_part=False, version=lambda: version[0])
    step()
    step()  # launched from the graph with shift 1
    toy.shift = 10.0
    step()  # still the old graph: shift 1
    x = torch.arange(4.0)
    for _ in range(3):
        x = 2 * x + 1 - 1
    torch.testing.assert_close(toy.x_t, x)
    version[0] += 1
    step()  # eager with shift 10, then re-captured
    step()
    for _ in range(2):
        x = 2 * x + 10 - 1
    torch.testing.assert_close(toy.x_t, x)


def test_graphs_enabled_switch(monkeypatch):
    monkeypatch.delenv("HELOM_CUDA_GRAPH", raising=False)
    assert not graphs_enabled("cpu") and graphs_enabled("cuda:0")
    monkeypatch.setenv("HELOM_CUDA_GRAPH", "cpu")
    assert graphs_enabled("cpu")
    monkeypatch.setenv("HELOM_CUDA_GRAPH", "0")
    assert not graphs_enabled("cpu") and not graphs_enabled("cuda:0")


@pytest.mark.skipif(wp.get_cuda_device_count() == 0, reason="needs CUDA")
def test_cuda_whole_step_is_one_torch_graph_and_matches_eager():
    eager, _ = _run("cuda:0", False)
    graph, step = _run("cuda:0", True)
    assert step.mode == "graph" and step._torch_graph is not None
    torch.testing.assert_close(graph.x_t, eager.x_t, rtol=0, atol=0)
    torch.testing.assert_close(graph.y_t, eager.y_t, rtol=0, atol=0)
