"""scripts/make_figures.py (helom/figures) on tiny settings into tmp dirs, on Warp's CPU device.

The push figures run with `--planner random` (an untrained network: no planner is trained yet),
which is what the set-up and rendering code must handle; Table I is checked both with no planner
checkpoint ("not trained" cells, never a number) and with a TorchScript planner in a tmp checkpoint
root (a measured HeLoM row).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from helom.eval.push import VARIANTS
from helom.figures.checkpoints import CONTROLLER, UntrainedPlanner
from helom.figures.common import CONTROLLER_ACNET_ALL, CONTROLLER_HYBRID, rel
from helom.figures.runner import main
from helom.figures.sim2real import DEFAULT_BAM

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")
TINY = ["--size", "width=64", "height=48", "push_seconds=0.3", "walk_seconds=0.4", "table1_seconds=0.3"]


def _run(out: Path, *args: str) -> tuple[int, dict]:
    code = main(["--quick", "--no-progress", "--out", str(out), *args])
    return code, json.loads((out / "summary.json").read_text())["parts"]


def _sidecar(out: Path, name: str) -> dict:
    return json.loads((out / f"{name}.json").read_text())


@pytest.fixture(scope="module", autouse=True)
def _threads():
    torch.set_num_threads(1)


@pytest.fixture(scope="module")
def empty_root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("no_checkpoints")


@pytest.fixture(scope="module")
def push_run(tmp_path_factory, empty_root):
    out = tmp_path_factory.mktemp("push")
    code, parts = _run(
        out, "--only", "fig3", "fig4", "fig5", "--planner", "random", "--checkpoints", str(empty_root), *TINY
    )
    return out, code, parts


def test_table1_not_trained_without_checkpoints(tmp_path, empty_root):
    code, parts = _run(tmp_path, "--only", "table1", "--checkpoints", str(empty_root))
    assert code == 0 and parts["table1"]["status"] == "made"
    md = (tmp_path / "table1.md").read_text()
    tex = (tmp_path / "table1.tex").read_text()
    side = _sidecar(tmp_path, "table1")
    assert "--only table1" in side["command"] and side["seed"] == 2024
    assert side["variants_absent"] == {k: rel(empty_root / f"planner_{k}" / "policy.pt") for k in VARIANTS}
    assert side["checkpoints"] == {}  # no planner ran, so no controller either
    for key, row in side["rows"].items():
        assert row["status"] == "not trained" and "no checkpoint at" in row["reason"], key
        assert "success_rate" not in row and "avg_time_s" not in row
    helom = next(line for line in md.splitlines() if line.startswith("| HeLoM |"))
    cells = [c.strip() for c in helom.strip("|").split("|")]
    assert cells == ["HeLoM", "not trained", "95.6", "not trained", "12.50", "not trained", "-"]
    assert "16 episodes per method" in md and "not trained" in tex and "\\toprule" in tex


def test_table1_measures_a_checkpoint(tmp_path):
    root = tmp_path / "ck"
    (root / "planner").mkdir(parents=True)
    torch.jit.script(UntrainedPlanner(seed=1)).save(str(root / "planner" / "policy.pt"))
    info = {"policy": {"obs_dim": 81, "num_actions": 9, "inputs": {"history": ["batch", 1, 81]}}}
    info["policy"]["iteration"] = 7
    # the controller it was trained on, as a landed planner's sidecar names it: Table I runs that one
    trained_on = "assets/checkpoints/ctrl_axes_p/export/policy.pt"
    info["env"] = {"controller": {"source": trained_on}}
    (root / "planner" / "policy.json").write_text(json.dumps(info))
    # a named variant beyond the paper (helom.eval.push.VARIANTS): its own row, no paper value
    (root / "planner_tilt_penalty").mkdir()
    torch.jit.script(UntrainedPlanner(seed=2)).save(str(root / "planner_tilt_penalty" / "policy.pt"))
    (root / "planner_tilt_penalty" / "policy.json").write_text(json.dumps(info))
    out = tmp_path / "out"
    code, parts = _run(
        out, "--only", "table1", "--checkpoints", str(root), "--size", "table1_episodes=2", *TINY
    )
    assert code == 0, parts
    rows = _sidecar(out, "table1")["rows"]
    assert rows["helom"]["status"] == "measured" and rows["helom"]["episodes"] == 2
    assert _sidecar(out, "table1")["checkpoints"]["controller_helom"]["path"] == trained_on
    assert f"Frozen controller: HeLoM, HeLoM + tilt penalty: {trained_on}." in (out / "table1.md").read_text()
    assert math.isfinite(rows["helom"]["success_rate"])
    ge = rows["helom"]["goal_error"]
    assert ge["start_distance_m_median"] > 0.05, ge  # targets are drawn beyond the success band
    assert math.isfinite(ge["final_distance_m_median"]) and 0 <= ge["closer_than_start_pct"] <= 100, ge
    assert all(rows[k]["status"] == "not trained" for k in rows if k not in ("helom", "tilt_penalty"))
    assert rows["tilt_penalty"]["status"] == "measured" and rows["tilt_penalty"]["episodes"] == 2
    variant = next(
        line for line in (out / "table1.md").read_text().splitlines() if line.startswith("| HeLoM + tilt")
    )
    cells = [c.strip() for c in variant.strip("|").split("|")]
    assert cells[0] == "HeLoM + tilt penalty" and cells[2] == cells[4] == "-"  # no paper value
    assert "a named variant beyond the paper" in (out / "table1.md").read_text()
    assert _sidecar(out, "table1")["checkpoints"]["planner_helom"]["sha256"]
    helom = next(
        line for line in (out / "table1.md").read_text().splitlines() if line.startswith("| HeLoM |")
    )
    assert helom.split("|")[2].strip() == f"{rows['helom']['success_rate']:.1f}"
    assert rows["helom"]["iterations"] == 7
    assert helom.split("|")[7].strip() == "7"  # its own row says how long it trained
    assert (
        "PPO iterations: what each method's exported checkpoint was trained for"
        in (out / "table1.md").read_text()
    )


def test_push_figures_with_an_untrained_policy(push_run):
    out, code, parts = push_run
    assert code == 0, parts
    for part, name in (("fig3", "fig3_push"), ("fig4", "fig4_scenarios"), ("fig5", "fig5_disturbance")):
        assert parts[part]["status"] == "made", parts[part]
        assert (out / f"{name}.png").stat().st_size > 1000
        side = _sidecar(out, name)
        assert "--planner random" in side["command"] and "--only fig3 fig4 fig5" in side["command"]
        assert side["planner_label"].startswith("UNTRAINED") and side["checkpoints"]["planner"] is None
        assert side["checkpoints"]["controller"]["path"] == "assets/checkpoints/ctrl_axes_p/export/policy.pt"
    scen = _sidecar(out, "fig4_scenarios")["scenarios"]
    names = [s["name"] for s in scen]
    for want in (
        "box_forward",
        "cylinder_lateral",
        "box_backward",
        "box_shifted_com",
        "box_heavy_ood",
        "irregular",
    ):
        assert want in names
    assert all(s["result"]["recorded_s"] > 0 for s in scen)


def test_missing_planner_skips_push_figures(tmp_path, empty_root):
    (tmp_path / "fig3_push.png").write_bytes(b"stale")
    code, parts = _run(tmp_path, "--only", "fig3", "--checkpoints", str(empty_root))
    assert code == 0
    assert parts["fig3"]["status"] == "skipped" and "no planner checkpoint" in parts["fig3"]["reason"]
    assert not (tmp_path / "fig3_push.png").exists()
    assert _sidecar(tmp_path, "fig3_push")["status"] == "skipped"


def test_controller_table2_sim2real(tmp_path):
    sizes = [
        "tracking_envs=1",
        "tracking_seconds=0.2",
        "tracking_hold=0.1",
        "tracking_settle=0.0",
        "sim2real_iters=5",
    ]
    code, parts = _run(tmp_path, "--only", "controller", "table2", "sim2real", *TINY, *sizes)
    assert code == 0, parts
    assert parts["controller"]["status"] == "made"
    assert {"controller_walk_velocity.png", "controller_walk_filmstrip.png", "controller_walk.mp4"} <= {
        p.name for p in tmp_path.iterdir()
    }
    walk = _sidecar(tmp_path, "controller_walk")
    assert walk["checkpoints"]["controller"]["sha256"] and "--only controller" in walk["command"]
    assert parts["table2"]["status"] == "made"
    t2 = _sidecar(tmp_path, "table2")
    assert len(t2["rows"]) == 7 and "--only controller table2 sim2real" in t2["command"]
    assert all(r[col]["samples"] > 0 for r in t2["rows"] for col in ("pd_only_sim", "pd_only_standin"))
    assert t2["standin"]["torque_speed"] is False
    for key, col, default in (
        ("helom", "helom_standin", CONTROLLER_HYBRID),
        ("acnet_only", "acnet_only_standin", CONTROLLER_ACNET_ALL),
    ):  # the default checkpoint folders; not trained yet in this checkout
        assert t2["controllers"][key]["path"] == rel(default)
        if not default.is_file():
            want = f"not available: no checkpoint at {rel(default)}"
            assert all(r[col].startswith(want) for r in t2["rows"]), col
    assert "NOMINAL simulator" in (tmp_path / "table2.md").read_text()
    if DEFAULT_BAM.is_file():  # the shared real data is here (it is on the CI machine): must be made
        assert parts["sim2real"]["status"] == "made", parts["sim2real"]
        s2r = _sidecar(tmp_path, "sim2real_gap")
        assert (tmp_path / "sim2real_gap.png").is_file() and s2r["source"]["sha256"]
        assert math.isfinite(s2r["result"]["gap_before_rad"])
    else:  # no shared data in this checkout
        assert parts["sim2real"]["status"] == "skipped", parts["sim2real"]


def test_failing_part_does_not_stop_others(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    code, parts = _run(tmp_path / "out", "--only", "sim2real", "controller", "--bam-log", str(bad), *TINY)
    assert code == 1
    assert parts["sim2real"]["status"] == "failed" and "mass" in parts["sim2real"]["reason"]
    assert parts["controller"]["status"] == "made"


def test_scenario_setup_places_object_and_target():
    from helom.envs.planner_train import load_frozen_policy
    from helom.figures.push import CYLINDER_SHAPE, Scenario, make_env, setup_scenarios

    env = make_env(load_frozen_policy(CONTROLLER), 2, "cpu", 0)
    env.reset()
    scen = [
        Scenario("a", "a", mass=12.0, target=(1.0, 0.5, 30.0), robot_yaw=90.0),
        Scenario("b", "b", shape=CYLINDER_SHAPE, size=(0.4, 0.4, 0.5), mass=6.0, target=(-1.0, 0.0, 0.0)),
    ]
    setup_scenarios(env, scen)
    qpos = env.inner.sim.d.qpos.numpy()
    tgt = env.target.numpy()
    oq = env.object_qposadr
    # world 0: robot faces +y, so forward = +y and left = -x
    np.testing.assert_allclose(tgt[0, :2] - qpos[0, oq : oq + 2], [-0.5, 1.0], atol=1e-5)
    assert abs(tgt[0, 2] - math.radians(120.0)) < 1e-5
    np.testing.assert_allclose(tgt[1, :2] - qpos[1, oq : oq + 2], [-1.0, 0.0], atol=1e-5)
    assert qpos[0, oq + 1] > 0.5 and abs(qpos[0, oq]) < 1e-6  # the object is ahead of the robot
    mass = env.inner.sim.m.body_mass.numpy()[:, env.object_body]
    np.testing.assert_allclose(mass, [12.0, 6.0], rtol=1e-6)
    assert list(env.object_type.numpy()) == [0, 1]
