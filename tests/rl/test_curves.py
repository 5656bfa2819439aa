"""The training-curve PNG (helom/rl/curves.py): which panels a run's logged metrics make."""

from __future__ import annotations

import pytest

from helom.rl.curves import curve_panels, plot_training_curves

PLANNER_LOG = [
    "Log/success_rate",
    "Log/timeout_rate",
    "Log/tilt_rate",
    "Log/fall_rate",
    "Log/curriculum_level_y",
    "Log/curriculum_level_yaw",
    "Log/final_distance_m",
    "Log/final_yaw_error_rad",
    "Log/success_time_s",
]


def test_planner_logs_get_their_own_panels():
    keys = ["Train/mean_reward", "Train/mean_reward_goal", "Loss/surrogate", *PLANNER_LOG]
    panels = dict(curve_panels(keys))
    assert set(panels["episode outcomes"]) == {
        "Log/success_rate",
        "Log/timeout_rate",
        "Log/tilt_rate",
        "Log/fall_rate",
    }
    assert panels["curriculum level"] == ["Log/curriculum_level_y", "Log/curriculum_level_yaw"]
    assert panels["object at episode end"] == ["Log/final_distance_m", "Log/final_yaw_error_rad"]
    assert panels["success time (s)"] == ["Log/success_time_s"]
    assert panels["reward"] == ["Train/mean_reward", "Train/mean_reward_goal"]  # one line per critic group


def test_controller_logs_make_no_planner_panels():
    titles = [t for t, _ in curve_panels(["Train/mean_reward", "Episode/r_lin_vel", "Loss/estimator_vel"])]
    assert "episode outcomes" not in titles and "curriculum level" not in titles
    assert {"reward", "episode terms", "estimator"} <= set(titles)


def test_png_is_written(tmp_path):
    pytest.importorskip("matplotlib")
    metrics = [
        {"iteration": i, "Train/mean_reward": 0.1 * i, **{k: 0.5 for k in PLANNER_LOG}} for i in (1, 2, 3)
    ]
    out = plot_training_curves(metrics, "planner: 3 iterations", tmp_path / "curves.png")
    assert out is not None and out.stat().st_size > 0
