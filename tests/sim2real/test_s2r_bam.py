"""The real-data comparison (scripts/sim2real_bam.py, helom/sim2real/baselines.py): splits hold out one
kp or one trajectory type; a fixed effect set is fitted without selection and scored by the replay."""

import sys
from pathlib import Path

import numpy as np
import pytest
from s2r_generator import make_case

from helom.sim2real.baselines import BAM_FAMILY, fit_fixed
from helom.sim2real.workflow import Options

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
from sim2real_bam import KPS, TRAJ, splits  # noqa: E402


def test_splits_hold_out_one_kp_or_one_trajectory(tmp_path):
    for motor, kps in (("xl330", KPS), ("sts3250", (32,))):
        for tr in TRAJ:
            for kp in kps:
                (tmp_path / f"{motor}_{tr}_kp{kp}_x.npz").touch()
    sp = splits(tmp_path)
    assert len(sp) == 3 + 4 + 4
    train, test = sp["xl330_kp200"]
    assert len(train) == 8 and len(test) == 4
    assert all("kp200" in p.name for p in test) and not any("kp200" in p.name for p in train)
    train, test = sp["sts3250_lift_and_drop"]
    assert len(train) == 3 and [p.name for p in test] == ["sts3250_lift_and_drop_kp32_x.npz"]
    assert all(
        set(m) <= {"coulomb_friction", "viscous_damping", "stribeck_friction", "load_friction", "gain_scale"}
        for m in BAM_FAMILY.values()
    )


def test_fixed_set_fit_recovers_friction(tmp_path):
    truth = {"coulomb_friction": {"friction": 0.06}, "viscous_damping": {"damping": 0.04}}
    train, test = make_case(tmp_path / "data", truth, seed=11, duration=3.0)
    out = fit_fixed(
        train, test, ("coulomb_friction", "viscous_damping"), Options(iters=60), log=lambda *_: None
    )
    cfg = out["config"]["pendulum"]
    assert cfg["coulomb_friction"]["friction"] == pytest.approx(0.06, rel=0.05), cfg
    assert cfg["viscous_damping"]["damping"] == pytest.approx(0.04, rel=0.05), cfg
    nominal = fit_fixed(train, test, (), Options(), log=lambda *_: None)
    assert out["heldout_rmse"] < 0.2 * nominal["heldout_rmse"], (out["heldout_rmse"], nominal["heldout_rmse"])
    assert np.isfinite(out["heldout_rmse_windowed"])
