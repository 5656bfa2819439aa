"""Test configuration: every test runs on Warp's CPU device."""

import os
import sys
from pathlib import Path

os.environ.setdefault("HELOM_DEVICE", "cpu")
# The repository root on sys.path, so tests that import `scripts` or `benchmarks` collect under a plain
# `pytest` as well as under `python -m pytest` (which adds the working directory itself).
_ROOT = str(Path(__file__).resolve().parent.parent)
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)

import warp as wp  # noqa: E402

wp.config.log_level = wp.LOG_WARNING
wp.init()
wp.set_device("cpu")
