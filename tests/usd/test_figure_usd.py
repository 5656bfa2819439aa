"""scripts/make_figures.py writes each rendered figure's rollout as a USD stage beside its PNG."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from scripts.make_figures import main

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")
TINY = ["--size", "width=64", "height=48", "push_seconds=0.6", "walk_seconds=0.6"]


def _translate(stage: Usd.Stage, path: str):
    prim = stage.GetPrimAtPath(path)
    assert prim.IsValid(), path
    ops = UsdGeom.Xformable(prim).GetOrderedXformOps()
    return next(op for op in ops if op.GetOpType() == UsdGeom.XformOp.TypeTranslate)


def test_fig3_and_walk_stages(tmp_path):
    empty = tmp_path / "no_checkpoints"
    empty.mkdir()
    out = tmp_path / "figs"
    args = ["--quick", "--no-progress", "--out", str(out), "--only", "fig3", "controller"]
    code = main([*args, "--planner", "random", "--checkpoints", str(empty), *TINY])
    parts = json.loads((out / "summary.json").read_text())["parts"]
    assert code == 0, parts
    assert (
        "fig3_push.usdc" in parts["fig3"]["files"] and "controller_walk.usdc" in parts["controller"]["files"]
    )

    stage = Usd.Stage.Open(str(out / "fig3_push.usdc"))  # 0.6 s at 50 Hz, sampled at 10 Hz: 0.0 .. 0.6 s
    assert stage.GetTimeCodesPerSecond() == pytest.approx(10.0)
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, 6)
    assert "fig3_push" in stage.GetRootLayer().documentation
    base = _translate(stage, "/Scene/World_0/base")
    assert base.GetAttr().GetNumTimeSamples() == 7 and base.GetPrecision() == UsdGeom.XformOp.PrecisionFloat
    obj = _translate(stage, "/Scene/World_0/object")
    p0, p6 = np.array(obj.Get(0)), np.array(obj.Get(6))
    box = stage.GetPrimAtPath("/Scene/World_0/object/object_box")
    assert box.IsValid() and not stage.GetPrimAtPath("/Scene/World_0/object/object_cylinder").IsValid()
    sidecar = json.loads((out / "fig3_push.json").read_text())
    target = _translate(stage, "/Scene/World_0/target")
    tx, ty, _ = (float(v) for v in target.Get())
    # the scenario's target: 1.0 m forward and 0.5 m left of where the object started (robot at yaw 0)
    assert sidecar["scenario"]["target"] == [1.0, 0.5, 45.0]
    np.testing.assert_allclose([tx - p0[0], ty - p0[1]], [1.0, 0.5], atol=0.05)
    assert np.all(np.isfinite(p6))

    walk = Usd.Stage.Open(str(out / "controller_walk.usdc"))
    assert _translate(walk, "/Scene/World_0/base").GetAttr().GetNumTimeSamples() == 7
    assert not walk.GetPrimAtPath("/Scene/World_0/object").IsValid()


def test_no_usd_flag_and_skipped_parts_leave_no_stage(tmp_path):
    out = tmp_path / "figs"
    out.mkdir()
    (out / "fig3_push.usdc").write_bytes(b"stale")
    empty = tmp_path / "no_checkpoints"
    empty.mkdir()
    # no planner: fig3 is skipped and its old outputs, the stage included, are removed
    assert (
        main(["--quick", "--no-progress", "--out", str(out), "--only", "fig3", "--checkpoints", str(empty)])
        == 0
    )
    assert not (out / "fig3_push.usdc").exists()
    code = main(["--quick", "--no-progress", "--out", str(out), "--only", "controller", "--no-usd", *TINY])
    assert (
        code == 0 and (out / "controller_walk.mp4").is_file() and not (out / "controller_walk.usdc").exists()
    )
