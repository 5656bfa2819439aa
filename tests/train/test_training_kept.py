"""Training kept across the one-config-tree refactor (issue 17 item 3): with the same seeds, both stages
train on the CPU exactly as the code before it did.

data/training_before.json holds what `training_record.py` recorded with the code of commit e457c5e
(scripts/train.py's build_controller and helom/envs/planner_train.py's build_planner reading argparse
flags) on Warp's CPU device: 2 iterations of 8 envs of each stage, and one iteration of the planner with
all four Table I ablation flags (now aliases of presets). Today's code must give the same metrics and
networks (to float tolerance; bit-identical on the machine that recorded them) and save the same config.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from training_record import ROOT, RUNS, record

BEFORE = Path(__file__).parent / "data" / "training_before.json"
LOGGED_SINCE = {"Log/final_distance_m", "Log/final_yaw_error_rad"}
"""Planner log metrics added after the record (issue 14's curves): new names, no training change."""


def _close(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-5, abs_tol=1e-6) or (math.isnan(a) and math.isnan(b))
    return a == b


def _leaves(d, prefix=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, f"{prefix}{k}.")
    else:
        yield prefix[:-1], d


@pytest.mark.parametrize("name", list(RUNS))
def test_training_as_before(name):
    args = RUNS[name]
    if "--controller" in args and not (ROOT / args[args.index("--controller") + 1]).is_file():
        pytest.skip("committed controller policy missing")
    before = json.loads(BEFORE.read_text())[name]
    now = record(name)
    tree = now.pop("train_config")  # the whole tree, saved beside the run since the refactor
    assert tree["stage"] == ("planner" if name.startswith("planner") else "controller")
    assert tree["presets"] == [a[2:].replace("-", "_") for a in args if a.startswith("--no-")]
    assert tree["runner"]["experiment_name"] == now["config"]["runner"]["experiment_name"]
    assert tree["env"]["seed"] == tree["seed"] == now["config"]["env_cfg"]["seed"]

    assert len(now["metrics"]) == len(before["metrics"])
    for it, (m_now, m_before) in enumerate(zip(now["metrics"], before["metrics"], strict=True)):
        assert set(m_now) - LOGGED_SINCE == set(m_before), f"iteration {it}: metric names differ"
        bad = {k: (m_now[k], m_before[k]) for k in m_before if not _close(m_now[k], m_before[k])}
        assert not bad, f"{name} iteration {it}: now vs before {bad}"
    assert set(now["param_abs_sum"]) == set(before["param_abs_sum"])
    for k, v in now["param_abs_sum"].items():
        assert math.isclose(v, before["param_abs_sum"][k], rel_tol=1e-6), k

    # The saved config: the learner's exactly, except that max_iterations now says what the run trained
    # (the code before left the dataclass default there).
    run_now, run_before = dict(now["config"]["runner"]), dict(before["config"]["runner"])
    assert run_now.pop("max_iterations") == int(args[args.index("--iterations") + 1])
    run_before.pop("max_iterations")
    # PPOConfig.tf32 came after the record; it acts on CUDA only, so the CPU run above is unchanged.
    # PPOConfig.lr_on_device too: the same schedule on the device, and the metrics above still match;
    # PPOConfig.cuda_graph (CUDA only, off by default) likewise.
    added = ("tf32", "lr_on_device", "cuda_graph")
    run_now["ppo"] = {k: v for k, v in run_now["ppo"].items() if k not in added}
    assert run_now == run_before
    assert now["config"]["env"] == before["config"]["env"]
    # The env record: every field both codes know has the same value (fields other refactors add or
    # rename are not this test's business), and the ones the flags and presets set are among them.
    env_now, env_before = dict(_leaves(now["config"]["env_cfg"])), dict(_leaves(before["config"]["env_cfg"]))
    common = set(env_now) & set(env_before)
    must = {"num_envs", "seed", "device"}
    if name.startswith("planner"):
        must |= {"use_curriculum", "rewards.use_turn_reward", "rewards.use_phase_weights"}
        must |= {"controller_policy"}
    assert must <= common, must - common
    for k in common:  # a group's terms are a set (their order in the record follows the term table)
        if k.startswith("reward_groups."):
            env_now[k], env_before[k] = sorted(env_now[k]), sorted(env_before[k])
    diff = {k: (env_now[k], env_before[k]) for k in common if not _close(env_now[k], env_before[k])}
    assert not diff, diff
