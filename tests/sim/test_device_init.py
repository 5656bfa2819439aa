"""`helom.sim.device.init_warp`: Warp's no-driver start-up line is dropped on a CPU-only machine (the
main job's clean run prints no warning it cannot act on), and whatever else Warp prints is kept."""

import subprocess
import sys

import pytest

from helom.sim.device import NO_DRIVER_LINE


def _stderr(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stderr


def test_init_warp_drops_only_the_no_driver_line():
    plain = _stderr("import warp; warp.init()")
    if NO_DRIVER_LINE not in plain:
        pytest.skip("plain Warp prints no no-driver line here (a machine with an NVIDIA driver)")
    ours = _stderr(
        "import sys; from helom.sim.device import init_warp; init_warp(); print('after', file=sys.stderr)"
    )
    assert NO_DRIVER_LINE not in ours
    assert ours.strip().endswith("after")  # stderr works again after the capture
    # what plain Warp printed besides that line is still there
    others = [line for line in plain.splitlines() if NO_DRIVER_LINE not in line and line.strip()]
    for line in others:
        assert line in ours
