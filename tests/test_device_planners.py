"""scripts/device/planners.sh and eval_planner.sh on the CPU, with runs.sh and the evaluations stubbed:
which controller the planners train on, which runs and arguments a call gets, where a variant starts,
what an evaluation-only call evaluates."""

import json
import os
import subprocess

from device_stubs import committed_controller, stub_device_tree


def test_planners_sh_picks_the_controller_closest_to_every_row_and_trains_helom_alone(tmp_path):
    out = stub_device_tree(tmp_path, "planners.sh")
    committed_controller(tmp_path, "ctrl_a", foot_y_error=0.066)  # worst row 6.6x the paper's
    committed_controller(tmp_path, "ctrl_b", foot_y_error=0.012)  # worst row 1.2x
    env = {**os.environ, "OUT": str(out), "RUNS_ROOT": str(tmp_path / "runs")}
    env.update(EVAL_S="5", EVAL_ROBUST_S="5", EVAL_IRREGULAR_S="5")
    r = subprocess.run(
        ["bash", "scripts/device/planners.sh"], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert "controller for the planners: assets/checkpoints/ctrl_b/export/policy.pt" in r.stdout, (
        r.stdout + r.stderr
    )
    assert "worst row at 6.60x" in r.stderr and "worst row at 1.20x" in r.stderr
    args = (out / "runs_args").read_text().splitlines()
    assert args[0::2] == ["planner"]
    assert (
        "--num-envs 16384" in args[1] and "--controller assets/checkpoints/ctrl_b/export/policy.pt" in args[1]
    )
    env["PLANNERS"] = "planner planner_no_curriculum"
    env["ITERATIONS"] = "330"  # the last call of an ablation stops at HeLoM's budget
    r = subprocess.run(
        ["bash", "scripts/device/planners.sh"], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    args = (out / "runs_args").read_text().splitlines()
    # side by side, each still on HeLoM's 16384 envs (the ablations' protocol)
    assert args[0::2] == ["planner", "planner_no_curriculum"] and "--num-envs 16384" in args[1]
    assert "--num-envs 16384" in args[3]
    assert "--no-curriculum" in args[3] and "--iterations 330 " in args[3]
    env["PLANNERS"] = "planner planner_nope"
    r = subprocess.run(
        ["bash", "scripts/device/planners.sh"], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert r.returncode == 2 and "PLANNERS: unknown run planner_nope" in r.stdout


def test_planners_sh_continues_a_planner_on_the_controller_it_was_trained_on(tmp_path):
    out = stub_device_tree(tmp_path, "planners.sh")
    committed_controller(tmp_path, "ctrl_a", foot_y_error=0.066)
    committed_controller(tmp_path, "ctrl_b", foot_y_error=0.012)  # the pick, were the run new
    side = tmp_path / "assets/checkpoints/planner/export/policy.json"
    side.parent.mkdir(parents=True)
    side.write_text(
        json.dumps({"env": {"controller": {"source": "assets/checkpoints/ctrl_a/export/policy.pt"}}})
    )
    env = {**os.environ, "OUT": str(out), "RUNS_ROOT": str(tmp_path / "runs")}
    env.update(EVAL_S="5", EVAL_ROBUST_S="5", EVAL_IRREGULAR_S="5")
    cmd = ["bash", "scripts/device/planners.sh"]
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True)
    assert "controller for the planners: assets/checkpoints/ctrl_a/export/policy.pt" in r.stdout, r.stdout
    assert "--controller assets/checkpoints/ctrl_a/export/policy.pt" in (out / "runs_args").read_text()
    r = subprocess.run(cmd, cwd=tmp_path, env={**env, "REPICK": "1"}, capture_output=True, text=True)
    assert "controller for the planners: assets/checkpoints/ctrl_b/export/policy.pt" in r.stdout, r.stdout


def _variant_tree(tmp_path, parent: str, light: bytes):
    """A stubbed planners.sh tree with a controller and the committed light checkpoint of `parent`."""
    out = stub_device_tree(tmp_path, "planners.sh")
    committed_controller(tmp_path, "ctrl_b", foot_y_error=0.012)
    folder = tmp_path / "assets/checkpoints" / parent
    folder.mkdir(parents=True)
    (folder / "model_light.pt").write_bytes(light)
    return out, folder


def test_planners_sh_starts_the_tilt_penalty_variant_from_helom_and_evaluates_it_by_name(tmp_path):
    out, helom = _variant_tree(tmp_path, "planner", b"helom")
    # the evaluation records its arguments (one line per call)
    (tmp_path / "scripts/eval_push.py").write_text(
        "import os, sys\nopen(os.environ['OUT'] + '/eval_args', 'a').write(repr(sys.argv[1:]) + '\\n')\n"
    )
    env = {**os.environ, "OUT": str(out), "RUNS_ROOT": str(tmp_path / "runs")}
    env.update(PLANNERS="planner_tilt_penalty")
    (tmp_path / "runs/planner_tilt_penalty/export").mkdir(parents=True)  # what the stubbed training exports
    (tmp_path / "runs/planner_tilt_penalty/export/policy.pt").write_bytes(b"p")
    env.update(EVAL_S="5", EVAL_ROBUST_S="5", EVAL_IRREGULAR_S="5")
    cmd = ["bash", "scripts/device/planners.sh"]
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    seed = tmp_path / ".device/resume/planner_tilt_penalty/model_light.pt"  # where runs.sh looks first
    assert seed.read_bytes() == b"helom"
    assert "planner_tilt_penalty: starts from assets/checkpoints/planner/model_light.pt" in r.stdout
    args = (out / "runs_args").read_text().splitlines()
    assert args[0] == "planner_tilt_penalty"
    assert "--preset tilt_penalty" in args[1] and "--num-envs 16384" in args[1]
    calls = (out / "eval_args").read_text().splitlines()
    assert len(calls) == 3 and all(str(tmp_path / "runs/planner_tilt_penalty/export") in c for c in calls)
    assert all("'--label', 'HeLoM + tilt penalty'" in c for c in calls)
    # once it has a checkpoint of its own (a warm machine), HeLoM's is not copied over it; EVAL=0
    # trains without evaluating (an evaluation-only call follows)
    seed.unlink()
    (tmp_path / "runs/planner_tilt_penalty/model_2500.pt").write_bytes(b"own")
    (out / "eval_args").unlink()
    env["EVAL"] = "0"
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and not seed.exists() and "starts from" not in r.stdout
    assert not (out / "eval_args").exists()
    # neither its own checkpoint nor HeLoM's: an error naming both, nothing trained from scratch
    (tmp_path / "runs/planner_tilt_penalty/model_2500.pt").unlink()
    (helom / "model_light.pt").unlink()
    (out / "runs_args").unlink()
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "PLANNERS: planner_tilt_penalty fine-tunes planner" in r.stdout
    assert not (out / "runs_args").exists()


def test_planners_sh_fine_tunes_the_variant_without_entropy_bonus_from_it_with_snapshots(tmp_path):
    out, _ = _variant_tree(tmp_path, "planner_tilt_penalty", b"tilt 3280")
    env = {**os.environ, "OUT": str(out), "RUNS_ROOT": str(tmp_path / "runs"), "EVAL": "0"}
    env.update(PLANNERS="planner_tilt_penalty_no_entropy_bonus", SNAPSHOTS="1")
    cmd = ["bash", "scripts/device/planners.sh"]
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    seed = tmp_path / ".device/resume/planner_tilt_penalty_no_entropy_bonus/model_light.pt"
    assert seed.read_bytes() == b"tilt 3280"
    args = (out / "runs_args").read_text().splitlines()
    assert args[0] == "planner_tilt_penalty_no_entropy_bonus"
    assert "--preset tilt_penalty --preset no_entropy_bonus" in args[1] and "--snapshots" in args[1]
    env.pop("SNAPSHOTS")
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "--snapshots" not in (out / "runs_args").read_text().splitlines()[1]
    # its disturbed-training fine-tune: the parent's light checkpoint is in git history, so with none
    # here it stops naming where to get it; carried in (.device/resume/NAME) it continues that one
    env["PLANNERS"] = "planner_tilt_penalty_no_entropy_bonus_disturb"
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "fine-tunes planner_tilt_penalty_no_entropy_bonus" in r.stdout
    carried = tmp_path / ".device/resume/planner_tilt_penalty_no_entropy_bonus_disturb/model_light.pt"
    carried.parent.mkdir(parents=True)
    carried.write_bytes(b"no bonus 3980")
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    args = (out / "runs_args").read_text().splitlines()
    assert r.returncode == 0 and args[0] == "planner_tilt_penalty_no_entropy_bonus_disturb", r.stdout
    assert (
        "--preset no_entropy_bonus --preset disturb" in args[1] and carried.read_bytes() == b"no bonus 3980"
    )


def test_eval_planner_sh_evaluates_the_committed_run_when_this_machine_has_none(tmp_path):
    out = stub_device_tree(tmp_path, "eval_planner.sh")
    (tmp_path / "scripts/eval_push.py").write_text(
        "import os, sys\nopen(os.environ['OUT'] + '/eval_args', 'a').write(repr(sys.argv[1:]) + '\\n')\n"
    )
    env = {**os.environ, "OUT": str(out), "RUNS_ROOT": str(tmp_path / "runs"), "RUN": "planner"}
    cmd = ["bash", "scripts/device/eval_planner.sh"]
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    calls = (out / "eval_args").read_text().splitlines()
    assert len(calls) == 3 and all("'--policy', 'assets/checkpoints/planner/export'" in c for c in calls)
    assert all("'--label', 'HeLoM'" in c and "--controller" not in c for c in calls)
    assert "--disturb" in calls[1] and "'--ood', 'irregular'" in calls[2]
    assert (out / "evals.tar.gz").is_file()
    # a run of this machine wins over the committed one
    (tmp_path / "runs/planner/export").mkdir(parents=True)
    (tmp_path / "runs/planner/export/policy.pt").write_bytes(b"p")
    (out / "eval_args").unlink()
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    calls = (out / "eval_args").read_text().splitlines()
    assert r.returncode == 0 and all(str(tmp_path / "runs/planner/export") in c for c in calls)
    # an ablation evaluated on its own: its Table I name, and not again among the ablation rows
    for k in ("no_curriculum", "no_smoothness"):
        (tmp_path / f"runs/planner_{k}/export").mkdir(parents=True)
        (tmp_path / f"runs/planner_{k}/export/policy.pt").write_bytes(b"p")
    (out / "eval_args").unlink()
    r = subprocess.run(
        cmd,
        cwd=tmp_path,
        env={**env, "RUN": "planner_no_curriculum"},
        capture_output=True,
        text=True,
        timeout=60,
    )
    first = (out / "eval_args").read_text().splitlines()[0]
    assert r.returncode == 0 and "'--label', 'HeLoM w/o curriculum'" in first, r.stdout + r.stderr
    assert f"no_smoothness={tmp_path}/runs/planner_no_smoothness/export" in first
    assert "no_curriculum=" not in first
