"""Test configuration: every test runs on Warp's CPU device."""

import os

os.environ.setdefault("HELOM_DEVICE", "cpu")

import warp as wp  # noqa: E402

wp.config.log_level = wp.LOG_WARNING
wp.init()
wp.set_device("cpu")
