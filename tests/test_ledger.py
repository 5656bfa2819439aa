"""scripts/device/ledger.py: one ledger line per GPU call, with the metrics of the call's last
iterations (episode metrics, logged only where an episode ended, from the newest iteration that has them)."""

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("ledger", ROOT / "scripts/device/ledger.py")
ledger = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ledger)


def test_planner_outcomes_come_from_the_newest_iteration_that_logged_them(tmp_path):
    lines = [
        "training planner: 8 envs on cpu",
        "it 4/6 | reward 0.1 | ep_return 3 | ep_len 500.0 | surrogate -0.1 | value 0.2 | entropy 6.5 "
        "| success 0.25 | dist_m 0.8 | yaw_err 0.3 | level_y 1 | level_yaw 0 | lr 1.00e-05 | 1000 steps/s",
        "it 5/6 | reward 0.2 | ep_return - | ep_len - | surrogate -0.1 | value 0.2 | entropy 6.5 "
        "| success - | dist_m - | yaw_err - | level_y 2 | level_yaw 1 | lr 1.00e-05 | 3000 steps/s",
    ]
    (tmp_path / "train.log").write_text("\n".join(lines) + "\n")
    meta = {
        "iteration": 5,
        "total_env_steps": 5 * 24 * 8,
        "runner": {"num_steps_per_env": 24},
        "env": {"num_envs": 8},
    }
    (tmp_path / "model_5.json").write_text(json.dumps(meta))
    e = ledger.entry(tmp_path, since_line=0, wall_s=12.0, args="--stage planner")
    m = e["metrics_last_iteration"]
    assert (e["iteration_start"], e["iteration_end"], e["env_steps_end"]) == (3, 5, 960)
    assert m["reward"] == 0.2 and m["level_y"] == 2.0 and m["level_yaw"] == 1.0  # the last iteration's
    assert m["success"] == 0.25 and m["dist_m"] == 0.8 and m["ep_len"] == 500.0  # newest logged
    assert e["mean_steps_per_s"] == 2000


def test_the_runners_console_line_carries_the_planner_outcomes_the_ledger_reads():
    from helom.rl.runner import OnPolicyRunner

    class _Runner:  # _console_line reads only the iteration
        iteration = 3

    rec = {"Train/mean_reward": 0.1, "Log/success_rate": 0.5, "Log/curriculum_level_y": 2.0}
    rec |= {"Log/final_distance_m": None, "Perf/steps_per_s": 1234.0}
    line = OnPolicyRunner._console_line(_Runner(), rec, 5)
    parsed = ledger.parse_iteration_line(line)
    assert parsed["iteration"] == 3 and parsed["success"] == 0.5 and parsed["level_y"] == 2.0
    assert parsed["dist_m"] == "-" and parsed["steps_per_s"] == 1234.0
    assert "level_yaw" not in parsed  # an outcome the env did not log is not shown


def test_the_update_time_travels_from_the_console_line_to_the_ledger(tmp_path):
    from helom.rl.runner import OnPolicyRunner

    class _Runner:
        iteration = 1

    lines = []
    for it, learn in ((1, 9.0), (2, 0.4), (3, 0.5)):  # the first iteration's compile is left out
        _Runner.iteration = it
        rec = {"Train/mean_reward": 0.1, "Perf/steps_per_s": 1000.0, "Perf/learn_time": learn}
        lines.append(OnPolicyRunner._console_line(_Runner(), rec, 3))
    assert ledger.parse_iteration_line(lines[1])["update_s"] == 0.4
    (tmp_path / "train.log").write_text("\n".join(lines) + "\n")
    meta = {"iteration": 3, "total_env_steps": 3 * 24 * 8, "runner": {"num_steps_per_env": 24}}
    (tmp_path / "model_3.json").write_text(json.dumps({**meta, "env": {"num_envs": 8}}))
    e = ledger.entry(tmp_path, since_line=0, wall_s=12.0, args="")
    assert e["mean_update_s"] == 0.45 and "update_s" not in e["metrics_last_iteration"]
