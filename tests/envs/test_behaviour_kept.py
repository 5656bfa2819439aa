"""Behaviour kept across the locomotion-core refactor (issue 13): the Controller and Planner envs step
exactly as the code before it did.

data/behaviour_before.npz holds the arrays `behaviour_record.py` recorded with the code of commit
422ad6c (PlannerEnv driving ControllerEnv through its private step, computing and cancelling the
Controller's rewards and termination), on Warp's CPU device: 2 worlds each, fixed seeds and actions,
episodes short enough that resets happen inside the window, the committed controller policy as the
Planner's frozen controller. Today's code must give the same values (to float tolerance; on the
machine that recorded them they were bit-identical).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from behaviour_record import CONTROLLER_POLICY, record_controller, record_planner

BEFORE = Path(__file__).parent / "data" / "behaviour_before.npz"


@pytest.fixture(scope="module", autouse=True)
def _torch_threads():
    torch.set_num_threads(1)


def _compare(now: dict[str, np.ndarray]) -> None:
    before = np.load(BEFORE)
    assert set(now) == {k for k in before.files if k.split("/")[0] == next(iter(now)).split("/")[0]}
    for k, v in now.items():
        np.testing.assert_allclose(v, before[k], rtol=1e-5, atol=1e-6, err_msg=k)


def test_controller_env_steps_as_before():
    _compare(record_controller())


@pytest.mark.skipif(not CONTROLLER_POLICY.is_file(), reason="committed controller policy missing")
def test_planner_env_steps_as_before():
    now = record_planner()
    # the window holds a reset of both worlds (episodes of 5 steps), so placement and sampling count
    assert now["planner/done"].any(0).all()
    _compare(now)
