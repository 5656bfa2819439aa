"""scripts/bench_train.py runs both stages (tiny, CPU): the GPU session's benchmark lines must not fail."""

import json
from pathlib import Path

import pytest

from scripts import bench_train

CONTROLLER = Path(__file__).resolve().parents[1] / "assets/checkpoints/controller/policy.pt"


@pytest.mark.parametrize("stage", ["controller", "planner"])
def test_bench_train_stage(stage, tmp_path, capsys):
    out = tmp_path / "b.jsonl"
    args = ["--stage", stage, "--num-envs", "2", "--iterations", "1", "--warmup", "1", "--out", str(out)]
    if stage == "planner":
        args += ["--controller", str(CONTROLLER)]
    bench_train.main(args)
    row = json.loads(out.read_text().splitlines()[-1])
    assert row["stage"] == stage and row["cuda_graphs"] is False and row["num_envs"] == 2
    assert row["update_tf32"] is False  # the CPU: never TF32
    assert row["graph_mode"] == "eager"  # the CPU default (HELOM_CUDA_GRAPH=cpu would capture)
    assert row["iterations"] == 1 and row["steps_per_env"] > 0
    # the timed window counted exactly the steps of its iteration(s), all envs
    assert row["env_steps"] == 2 * row["steps_per_env"] * 1
    assert row["train_env_steps_per_s"] == pytest.approx(
        row["env_steps"] / (row["seconds_per_iteration"] * 1)
    )


def test_planner_stage_needs_a_controller():
    with pytest.raises(SystemExit):
        bench_train.main(["--stage", "planner"])
