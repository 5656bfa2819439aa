"""The actuator modules import without a circle: the simulator side (helom/sim/actuator_net.py) and the
command-line side (helom/sim/actuator_options.py) share their constants through the leaf
helom/sim/actuator_config.py, and neither loads the other at import time."""

import subprocess
import sys


def _loaded_after_import(module: str) -> set[str]:
    code = f"import sys, {module}; print(' '.join(m for m in sys.modules if m.startswith('helom.sim.')))"
    cmd = [sys.executable, "-c", code]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True, timeout=300)
    return set(out.stdout.split())


def test_no_import_circle():
    options = _loaded_after_import("helom.sim.actuator_options")
    assert "helom.sim.actuator_config" in options and "helom.sim.actuator_net" not in options
    net = _loaded_after_import("helom.sim.actuator_net")
    assert "helom.sim.actuator_config" in net and "helom.sim.actuator_options" not in net
