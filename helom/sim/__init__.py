"""Batched simulation on mujoco_warp."""

import os

import warp as wp

# Warp prints a line per compiled module; keep logs readable unless asked otherwise.
wp.config.quiet = os.environ.get("HELOM_WARP_VERBOSE", "0") != "1"
