"""Dotted-path config overrides (`scripts/train.py --env FIELD=VALUE`)."""

import pytest

from helom.envs.controller import ControllerEnvConfig
from helom.rl.config import apply_overrides


def test_nested_frozen_fields_are_replaced():
    base = ControllerEnvConfig()
    cfg = apply_overrides(
        base, ["rewards.sigma_xy=0.1", "num_envs=8", "domain_rand=false", "rewards.w_torque=-2"]
    )
    assert cfg.rewards.sigma_xy == 0.1 and cfg.num_envs == 8 and cfg.domain_rand is False
    assert cfg.rewards.w_torque == -2.0 and isinstance(cfg.rewards.w_torque, float)
    assert cfg.rewards.sigma_z == base.rewards.sigma_z  # untouched siblings keep their values
    assert base.rewards.sigma_xy != 0.1  # the original is not modified


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("rewards.sigma_q=0.1", "no field 'sigma_q'"),
        ("rewards=1", "is a group"),
        ("num_envs=many", "expected int"),
        ("sigma_xy", "expected FIELD.SUBFIELD=VALUE"),
    ],
)
def test_bad_overrides_name_the_field(item, message):
    with pytest.raises(ValueError, match=message):
        apply_overrides(ControllerEnvConfig(), [item], what="--env")
