"""kernels/reward_table.py: a term added as one entry is computed, weighted, grouped and logged.

Toy terms in test-local tables go through the same machinery as the tasks' tables (2 worlds, CPU):
once beside the Controller's Table III terms in `ControllerReward`, once alone in a `RewardTable`
with groups, an ablation switch, a config-chosen dt factor and an extra output buffer.
"""

import dataclasses

import numpy as np
import pytest
import torch
import warp as wp

from kernels.planner_rewards import PLANNER_REWARD_TERMS, PLANNER_TERMS, PlannerRewardConfig
from kernels.reward_table import RewardTable, RewardTerm, reward_groups
from kernels.rewards import CONTROLLER_TERMS, REWARD_TERMS, ControllerReward, ControllerRewardConfig

NWORLD = 2


@wp.kernel
def r_base_height(
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    base_qposadr: int,
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """The base height (a toy term)."""
    worldid = wp.tid()
    terms_out[worldid, term_col] = qpos_in[worldid, base_qposadr + 2]


@wp.kernel
def r_scaled_vel(
    # Data in:
    qvel_in: wp.array2d[float],
    # In:
    scale: float,
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """scale * qvel[0] (a toy term reading a config field)."""
    worldid = wp.tid()
    terms_out[worldid, term_col] = scale * qvel_in[worldid, 0]


@wp.kernel
def r_count(
    # In:
    term_col: int,
    # Out:
    count_out: wp.array[float],
    terms_out: wp.array2d[float],
):
    """Counts its own launches in a task buffer (a toy term with an extra output)."""
    worldid = wp.tid()
    count_out[worldid] = count_out[worldid] + 1.0
    terms_out[worldid, term_col] = count_out[worldid]


def test_term_added_beside_table3_is_computed_weighted_and_logged():
    toy = RewardTerm("r_base_height", r_base_height, 0.7, ("qpos", "base_qposadr"))
    cfg = ControllerRewardConfig()
    rng = np.random.default_rng(0)
    qpos = rng.normal(size=(NWORLD, 9)).astype(np.float32)
    qpos[:, 3:7] = [1.0, 0.0, 0.0, 0.0]
    state = dict(
        qpos=qpos,
        qvel=rng.normal(size=(NWORLD, 8)).astype(np.float32),
        foot_pos=rng.normal(scale=0.1, size=(NWORLD, 2, 3)).astype(np.float32),
        command=rng.normal(scale=0.3, size=(NWORLD, 9)).astype(np.float32),
        sensordata=rng.uniform(0, 2, size=(NWORLD, 2)).astype(np.float32),
        actuator_force=rng.normal(size=(NWORLD, 2)).astype(np.float32),
        action=rng.normal(size=(NWORLD, 2)).astype(np.float32),
        last_action=rng.normal(size=(NWORLD, 2)).astype(np.float32),
    )

    def reward(terms):
        return ControllerReward(
            NWORLD,
            cfg,
            base_qposadr=0,
            base_dofadr=0,
            joint_qposadr=[7, 8],
            joint_dofadr=[6, 7],
            default_joint_pos=[0.1, -0.1],
            tracked_foot=[0, 1],
            lift_touch_adr=[0, 1],
            actuator_id=[0, 1],
            terms=terms,
        )

    def run(rew):
        args = {k: wp.array(v, dtype=wp.vec3 if k == "foot_pos" else float) for k, v in state.items()}
        rew.compute(**args)
        return rew

    base, extended = run(reward(CONTROLLER_TERMS)), run(reward((*CONTROLLER_TERMS, toy)))
    assert extended.names == (*REWARD_TERMS, "r_base_height")
    terms = extended.terms.numpy()
    np.testing.assert_array_equal(terms[:, :-1], base.terms.numpy())  # the other columns unchanged
    np.testing.assert_array_equal(terms[:, -1], qpos[:, 2])  # computed
    contribution = np.float32(0.7) * np.float32(cfg.dt) * qpos[:, 2]  # weighted (times dt)
    np.testing.assert_allclose(extended.reward.numpy(), base.reward.numpy() + contribution, rtol=1e-5)
    np.testing.assert_allclose(extended.episode_sum.numpy()[:, -1], contribution, rtol=1e-6)
    logged = extended.table.named(extended.episode_sum_torch.sum(0))  # logged under its name
    assert list(logged) == [*REWARD_TERMS, "r_base_height"]
    assert float(logged["r_base_height"]) == pytest.approx(float(contribution.sum()), rel=1e-5)


@dataclasses.dataclass(frozen=True)
class ToyConfig:
    dt: float = 0.5
    w_height: float = 2.0
    scale: float = 3.0
    use_scaled: bool = True
    height_times_dt: bool = False


TOY_TABLE = (
    RewardTerm(
        "r_height", r_base_height, "w_height", ("qpos", "base_qposadr"), group="a", times_dt="height_times_dt"
    ),
    RewardTerm("r_scaled", r_scaled_vel, -1.0, ("qvel", "scale"), group="b", active="use_scaled"),
    RewardTerm("r_count", r_count, 0.25, (), group="a", outputs=("count",)),
)


def _toy(cfg, only_positive=False):
    count = wp.zeros(NWORLD, dtype=float)
    table = RewardTable(
        NWORLD,
        TOY_TABLE,
        cfg,
        data=("qpos", "qvel"),
        constants={"base_qposadr": 1, "count": count},
        only_positive=only_positive,
        owner="test ToyReward",
    )
    return table, count


def test_table_derives_weights_dt_groups_and_sums():
    qpos = np.array([[0, 0, 0, 0.4], [0, 0, 0, -0.2]], np.float32)
    qvel = np.array([[0.5, 9.0], [-2.0, 9.0]], np.float32)
    data = {"qpos": wp.array(qpos, dtype=float), "qvel": wp.array(qvel, dtype=float)}
    table, count = _toy(ToyConfig())
    assert table.names == ("r_height", "r_scaled", "r_count") and table.groups == ("a", "b")
    assert table.group_terms() == (("a", ("r_height", "r_count")), ("b", ("r_scaled",)))
    np.testing.assert_array_equal(table.weight.numpy(), [2.0, -1.0, 0.25])
    np.testing.assert_array_equal(table.term_dt.numpy(), [1.0, 0.5, 0.5])  # r_height: times_dt off
    table.compute(data)
    table.compute(data)
    np.testing.assert_array_equal(count.numpy(), [2.0, 2.0])  # the extra output, once per compute
    want_terms = np.column_stack([qpos[:, 3], 3.0 * qvel[:, 0], [2.0, 2.0]])
    np.testing.assert_allclose(table.terms.numpy(), want_terms, rtol=1e-6)
    r = want_terms * [2.0, -0.5, 0.125]
    np.testing.assert_allclose(
        table.group_reward.numpy(), np.column_stack([r[:, 0] + r[:, 2], r[:, 1]]), rtol=1e-6
    )
    np.testing.assert_allclose(table.reward.numpy(), r.sum(1), rtol=1e-6)
    r1 = np.column_stack([r[:, :2], [0.125, 0.125]])  # the first compute counted 1
    np.testing.assert_allclose(table.episode_sum.numpy(), r1 + r, rtol=1e-6)
    logged = table.named(torch.arange(3.0))
    assert logged == {"r_height": 0.0, "r_scaled": 1.0, "r_count": 2.0}

    # the ablation switch: no launch, column and weight 0; only_positive clips the total alone
    off, _ = _toy(ToyConfig(use_scaled=False, w_height=-10.0), only_positive=True)
    off.compute(data)
    np.testing.assert_array_equal(off.terms.numpy()[:, 1], 0.0)
    assert off.weight.numpy()[1] == 0.0
    raw = -10.0 * qpos[:, 3] + 0.125
    np.testing.assert_allclose(off.reward.numpy(), np.maximum(raw, 0.0), rtol=1e-6)
    np.testing.assert_allclose(off.group_reward.numpy()[:, 0], raw, rtol=1e-6)
    with pytest.raises(ValueError, match=r"test ToyReward.compute: step data \['qvel'\] missing"):
        off.compute({"qpos": data["qpos"]})


def test_bad_entries_are_rejected_naming_the_term():
    cfg = ToyConfig()

    def build(*table, constants=None):
        constants = {"base_qposadr": 0} if constants is None else constants
        return RewardTable(NWORLD, table, cfg, data=("qpos", "qvel"), constants=constants, owner="T")

    swapped = RewardTerm("r_h", r_base_height, 1.0, ("base_qposadr", "qpos"))
    want = r"T r_h: the entry gives \(base_qposadr, qpos, term_col, terms_out\) but kernel 'r_base_height'"
    with pytest.raises(ValueError, match=want):
        build(swapped)
    ok = RewardTerm("r_h", r_base_height, 1.0, ("qpos", "base_qposadr"))
    with pytest.raises(ValueError, match="T r_h: input 'base_qposadr' is bound nowhere"):
        build(ok, constants={})
    with pytest.raises(ValueError, match="T r_h: weight names ToyConfig.w_nothing"):
        build(dataclasses.replace(ok, weight="w_nothing"))
    with pytest.raises(ValueError, match="T r_h: active names ToyConfig.use_nothing"):
        build(dataclasses.replace(ok, active="use_nothing"))
    with pytest.raises(ValueError, match="unique names"):
        build(ok, ok)


def test_task_tables_keep_the_logged_names_and_groups():
    """Training logs, the figures and the ledger read these names; the planner's critics its groups."""
    assert REWARD_TERMS == (
        "r_tracking_xy",
        "r_tracking_z",
        "r_tracking_p",
        "r_leg_lift",
        "r_joint_deviation",
        "r_joint_acc",
        "r_torque",
        "r_action_rate",
        "r_velocity_penalty",
        "r_orientation",
    )
    assert PLANNER_REWARD_TERMS == (
        "r_foot_obj",
        "r_foot_contact",
        "r_obj_tar",
        "r_obj_dir",
        "r_obj_yaw",
        "r_obj_turn",
        "r_obj_tilt",
        "r_termination",
        "r_action_rate",
        "r_action_limits",
    )
    groups = {g: set(names) for g, names in reward_groups(PLANNER_TERMS)}
    assert list(groups) == ["interaction", "goal", "regularization_terminal"]
    assert groups == {
        "interaction": {"r_foot_obj", "r_foot_contact"},
        "goal": {"r_obj_tar", "r_obj_dir", "r_obj_yaw", "r_obj_turn"},
        "regularization_terminal": {"r_obj_tilt", "r_action_rate", "r_action_limits", "r_termination"},
    }
    # every weight of both tables is a config field (no name derived from a term's name)
    for table, cfg in ((CONTROLLER_TERMS, ControllerRewardConfig()), (PLANNER_TERMS, PlannerRewardConfig())):
        assert all(isinstance(t.weight, str) and hasattr(cfg, t.weight) for t in table)
