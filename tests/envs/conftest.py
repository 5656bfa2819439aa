"""Fixtures of the PlannerEnv tests (test_planner_env, test_planner_disturb, test_planner_graph)."""

from pathlib import Path

import pytest
import torch
from planner_common import export_random_controller


@pytest.fixture(scope="module")
def controller_dir(tmp_path_factory) -> Path:
    """A random controller exported as training exports one (planner_common.export_random_controller);
    torch on one thread from here on, as these tests always ran (Warp's CPU kernels take the cores)."""
    torch.set_num_threads(1)
    return export_random_controller(tmp_path_factory.mktemp("controller"))
