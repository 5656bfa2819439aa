"""helom/eval/reach.py and scripts/foot_reach.py: the leg's reach and the held foot target."""

import json

import numpy as np
import pytest

from helom import ASSETS
from helom.eval.reach import foot_reach, keyframe_foot, leg_joints, reach_error
from helom.model.scene import SceneConfig, build_scene

POLICY = ASSETS / "checkpoints/ctrl_axes_p/export/policy.pt"


@pytest.fixture(scope="module")
def mjm():
    return build_scene(SceneConfig(with_object=False))


def test_the_leg_reaches_inside_its_workspace_and_not_beyond(mjm):
    names = [mjm.joint(j).name for j in leg_joints(mjm, "L1_foot", "base")]
    assert names == ["L1_J1_base", "L1_J2_shoulder", "L1_J3_elbow"]
    home = keyframe_foot(mjm, "L1_foot", "base")
    assert reach_error(mjm, "L1_foot", "base", home, starts=1)[0] < 1e-6
    # 0.2 m toward the body's centre line: the hip yaw turns (within its +-1.57 rad), the foot gets there
    inward = home + np.array([0.0, -0.2, 0.0])
    dist, q = reach_error(mjm, "L1_foot", "base", inward)
    assert dist < 1e-4 and q[0] < -0.3
    # 1 m out: beyond the leg's length, the best is still far
    assert reach_error(mjm, "L1_foot", "base", home + np.array([0.0, 1.0, 0.0]), starts=4)[0] > 0.5
    with pytest.raises(ValueError, match="no site 'nope'"):
        leg_joints(mjm, "nope", "base")


def test_held_targets_report_the_foot_and_the_leg_effort(mjm, tmp_path):
    res = foot_reach(mjm, POLICY, axis="y", offsets=[0.0, -0.2], seconds=1.0, settle=0.5)
    assert res["foot"] == "L1_foot" and [r["offset"] for r in res["rows"]] == [0.0, -0.2]
    r0, r1 = res["rows"]
    assert r1["target"][1] == pytest.approx(r0["target"][1] - 0.2)
    for r in res["rows"]:
        assert r["reach_error"] < 1e-4 and len(r["joint_target"]) == len(r["pd_effort"]) == 3
        err = np.linalg.norm(np.subtract(r["target"], r["foot_pos"]))
        assert r["held_error"] == pytest.approx(err) and not r["fell"]
    with pytest.raises(ValueError, match="axis must be one of"):
        foot_reach(mjm, POLICY, axis="w", offsets=[0.0])
    with pytest.raises(ValueError, match="has no foot 2"):
        foot_reach(mjm, POLICY, foot=2, offsets=[0.0])
    with pytest.raises(ValueError, match="settle 2.0 s is not shorter"):
        foot_reach(mjm, POLICY, offsets=[0.0], seconds=1.0, settle=2.0)


def test_script_writes_rows_and_plot(tmp_path, capsys):
    from scripts.foot_reach import main

    out, png = tmp_path / "reach.json", tmp_path / "reach.png"
    argv = [
        "--policy",
        str(POLICY),
        "--axis",
        "z",
        "--offsets",
        "0.05",
        "--seconds",
        "0.6",
        "--settle",
        "0.3",
    ]
    assert main([*argv, "--out", str(out), "--plot", str(png)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert len(rows) == 1 and rows[0]["target"][2] == pytest.approx(keyframe_z_target() + 0.05)
    assert png.stat().st_size > 0 and "J1_base" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="no such file"):
        main(["--policy", str(tmp_path / "none.pt")])


def keyframe_z_target() -> float:
    from helom.deploy.sidecar import read_sidecar

    sc = read_sidecar(POLICY.with_suffix(".json"))
    return sc.command_default[list(sc.command_layout).index("p_lf_z")]
