"""Batched simulation on mujoco_warp."""

import os

import warp as wp

# Warp logs a line per compiled module at INFO level; keep logs readable unless asked otherwise.
if os.environ.get("HELOM_WARP_VERBOSE", "0") != "1":
    wp.config.log_level = wp.LOG_WARNING
