"""Device selection shared by Warp and torch."""

from __future__ import annotations

import os
import sys
import tempfile

import warp as wp

NO_DRIVER_LINE = "Could not find or load the NVIDIA CUDA driver"
"""Warp's native start-up line on a machine without an NVIDIA driver (dropped by `init_warp`)."""


class DeviceError(RuntimeError):
    """The requested compute device does not exist on this machine."""


def init_warp() -> None:
    """`wp.init()` without Warp's "Could not find or load the NVIDIA CUDA driver" line on a CPU-only
    machine: asking for a GPU there fails with our own error (`resolve_device`), so a CPU run stays free
    of a warning it cannot act on. Warp prints from native code, so file descriptor 2 is captured for the
    call; every other line it prints is passed on."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as captured:
        os.dup2(captured.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        text = captured.read().decode("utf-8", "replace")
    kept = [line for line in text.splitlines(keepends=True) if NO_DRIVER_LINE not in line]
    if kept:
        sys.stderr.write("".join(kept))


def resolve_device(name: str) -> str:
    """Map 'cpu' / 'cuda' / 'cuda:N' to a Warp device name, or raise a plain-language error."""
    init_warp()
    name = name.strip().lower()
    if name == "cpu":
        return "cpu"
    if name == "cuda" or name.startswith("cuda:"):
        n = wp.get_cuda_device_count()
        if n == 0:
            raise DeviceError(
                f"--device {name} was requested but this machine has no CUDA GPU that Warp can use "
                "(wp.get_cuda_device_count() == 0). Use --device cpu, or run on a machine with an NVIDIA GPU."
            )
        idx = 0 if name == "cuda" else int(name.split(":", 1)[1])
        if idx >= n:
            raise DeviceError(f"--device {name}: only {n} CUDA device(s) exist (cuda:0..cuda:{n - 1})")
        return f"cuda:{idx}"
    raise DeviceError(f"--device {name!r}: expected 'cpu', 'cuda' or 'cuda:N'")


def torch_device(warp_device: str) -> str:
    """The torch device string for a Warp device name ('cpu' or 'cuda:N')."""
    return "cpu" if warp_device == "cpu" else warp_device


def cuda_graphs_enabled(warp_device: str) -> bool:
    """Whether to capture CUDA graphs on this device: on any GPU unless HELOM_CUDA_GRAPH=0.

    The switch exists to tell a capture problem from a kernel problem (and to profile kernels one by
    one); results are the same either way, graphs only remove launch overhead."""
    return warp_device != "cpu" and os.environ.get("HELOM_CUDA_GRAPH", "1") != "0"
