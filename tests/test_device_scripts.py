"""scripts/device/runs.sh on the CPU: the packing the GPU sessions rely on (device time is scarce, so a
broken script must fail here first)."""

import importlib.util
import json
import os
import subprocess
import sys
import tarfile
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parent.parent


def test_runs_sh_trains_packs_and_resumes(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    env = {
        **os.environ,
        "OUT": str(out),
        "DEVICE": "cpu",
        "CHUNK": "1",
        "MINUTES": "30",
        "SNAP_EVERY": "2",
        "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}",
        "RUNS_ROOT": str(tmp_path / "runs"),
        "PACK_ROOT": str(tmp_path / "pack"),
    }
    args = "--num-envs 4 --iterations 2 --steps-per-env 4 --snapshots --env rewards.sigma_xy=0.1"
    cmd = ["bash", str(ROOT / "scripts/device/runs.sh"), "ctl", args]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    with tarfile.open(out / "ctl.tar.gz") as t:
        names = set(t.getnames())
        t.extractall(tmp_path / "x", filter="data")
    assert {"ctl/model_light.pt", "ctl/model.json", "ctl/export/policy.pt", "ctl/export/policy.json"} <= names
    light = torch.load(tmp_path / "x/ctl/model_light.pt", weights_only=False)
    assert light["iteration"] == 2 and light["env"] is None  # light: no per-world simulator state
    assert light["metrics"]["values"].shape[0] == 2  # every iteration's metrics, packed into tensors
    with tarfile.open(out / "ctl_snapshots.tar.gz") as t:
        snaps = {n for n in t.getnames() if n.endswith("policy.pt")}
    assert snaps == {"snapshots/it_2/policy.pt"}  # SNAP_EVERY=2 keeps it_2, drops it_1
    assert '"sigma_xy": 0.1' in (tmp_path / "x/ctl/model.json").read_text()
    led = json.loads((tmp_path / "x/ctl/ledger_entry.json").read_text())
    assert (led["iteration_start"], led["iteration_end"]) == (0, 2)
    assert (led["env_steps_start"], led["env_steps_end"]) == (0, 2 * 4 * 4)  # 2 its x 4 envs x 4 steps
    assert (
        led["args"] == args and led["device"] and isinstance(led["metrics_last_iteration"]["reward"], float)
    )

    # Landed into a committed run folder (scripts/device/land_run.py); landing twice changes nothing.
    # The folder holds an earlier run exported by hand (a smoke run: policy.pt and a 50-iteration log
    # at its root, no ledger): the first landing replaces it, README.md stays.
    dest = tmp_path / "assets/ctl"
    dest.mkdir(parents=True)
    for f in ("policy.pt", "policy.json", "README.md"):
        (dest / f).write_text("old")
    (dest / "train.log").write_text("".join(f"it {i}/50 | old\n" for i in range(1, 51)))
    land_run = [
        sys.executable,
        str(ROOT / "scripts/device/land_run.py"),
        str(out / "ctl.tar.gz"),
        "--dest",
        str(dest),
    ]
    for _ in range(2):
        r = subprocess.run(land_run, cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
    assert {"model_light.pt", "model.json", "train.log", "ledger.jsonl", "export"} <= {
        p.name for p in dest.iterdir()
    }
    assert len((dest / "ledger.jsonl").read_text().splitlines()) == 1
    assert not (dest / "policy.pt").exists() and not (dest / "policy.json").exists()
    assert (dest / "README.md").read_text() == "old"
    its = [
        line.split("/")[0] for line in (dest / "train.log").read_text().splitlines() if line.startswith("it ")
    ]
    assert its == ["it 1", "it 2"]

    # Same NAME again: resumes from the run's newest checkpoint and trains 2 more iterations.
    cmd[-1] = args.replace("--iterations 2", "--iterations 4")
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    log = (tmp_path / "runs/ctl/train.log").read_text()
    assert "resumed from" in log and "at iteration 2" in log
    # The warm machine's log repeats iterations 1-2: only 3-6 are added, with a second ledger line.
    r = subprocess.run(land_run, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    its = [
        line.split("/")[0] for line in (dest / "train.log").read_text().splitlines() if line.startswith("it ")
    ]
    assert its == [f"it {i}" for i in range(1, 7)]  # --iterations counts on from the resumed one: 2 -> 6
    ends = [json.loads(x)["iteration_end"] for x in (dest / "ledger.jsonl").read_text().splitlines()]
    assert ends == [2, 6]

    # A bare machine (no run of that NAME) with a light checkpoint carried in: continues from it.
    env2 = {**env, "RUNS_ROOT": str(tmp_path / "runs2"), "RESUME_ROOT": str(tmp_path / "x")}
    cmd[-1] = args.replace("--iterations 2", "--iterations 3")
    r = subprocess.run(cmd, cwd=ROOT, env=env2, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"ctl: continues {tmp_path / 'x/ctl/model_light.pt'}" in r.stdout
    log = (tmp_path / "runs2/ctl/train.log").read_text()
    assert "resumed from" in log and "at iteration 2" in log
    assert (tmp_path / "runs2/ctl/model_3.pt").is_file()
    # Its archive (iteration 5) would rewind the landed run (iteration 6): refused, nothing written.
    before = (dest / "train.log").read_text()
    r = subprocess.run(land_run, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "older than" in r.stderr and "iteration 6" in r.stderr
    assert (dest / "train.log").read_text() == before

    # A bare machine with nothing carried: continues the committed (landed) run, iteration 6.
    env3 = {
        **env,
        "RUNS_ROOT": str(tmp_path / "runs3"),
        "RESUME_ROOT": str(tmp_path / "none"),
        "LANDED_ROOT": str(tmp_path / "assets"),
    }
    cmd[-1] = args.replace("--iterations 2", "--iterations 1")
    r = subprocess.run(cmd, cwd=ROOT, env=env3, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"ctl: continues {dest / 'model_light.pt'}" in r.stdout
    assert (tmp_path / "runs3/ctl/model_7.pt").is_file()
    assert not (dest / "export/policy.onnx").exists()  # runs in progress land without their ONNX twin
    # the packed metrics came back as the runner's list: iterations 1-6 from the light copy, then 7
    resumed = torch.load(tmp_path / "runs3/ctl/model_7.pt", weights_only=False)["metrics"]
    assert [m["iteration"] for m in resumed] == [float(i) for i in range(1, 8)]

    # Its light checkpoint moved to git history (a finished run): a bare machine stops instead of
    # training it again from scratch, and names where to restore it from.
    (dest / "model_light.pt").unlink()
    env4 = {**env3, "RUNS_ROOT": str(tmp_path / "runs4")}
    r = subprocess.run(cmd, cwd=ROOT, env=env4, capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "trained before" in r.stdout and "README.md" in r.stdout, r.stdout + r.stderr
    assert not list((tmp_path / "runs4").glob("ctl/model_*.pt"))


def test_env_sh_unpacks_a_carried_kernel_cache_and_returns_it(tmp_path):
    src, dst, out = tmp_path / "src", tmp_path / "cache", tmp_path / "out"
    for d in (src, out):
        d.mkdir()
    (src / "wp_module_abc").mkdir()
    (src / "wp_module_abc" / "module.cubin").write_bytes(b"\x7fELF" + bytes(100))
    (src / "wp_module_abc" / "module.meta").write_text("{}")
    (src / "wp_module_abc" / "module.cu").write_text("// generated source: not carried back")
    (src / "lto").mkdir()
    (src / "lto" / "abc.lto").write_bytes(bytes(10))
    with tarfile.open(tmp_path / "in.tar.gz", "w:gz") as t:
        t.add(src / "wp_module_abc", arcname="wp_module_abc")
        t.add(src / "lto", arcname="lto")
    env = {
        **os.environ,
        "OUT": str(out),
        "WARP_CACHE_PATH": str(dst),
        "WARP_CACHE_IN": str(tmp_path / "in.tar.gz"),
    }
    script = "source scripts/device/env.sh && save_warp_cache"
    r = subprocess.run(["bash", "-c", script], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (dst / "wp_module_abc" / "module.cubin").read_bytes() == b"\x7fELF" + bytes(100)
    assert (dst / ".from-carry").is_file() and "unpacked" in r.stdout
    with tarfile.open(out / "warp_cache.tar.gz") as t:
        names = set(t.getnames())
    assert {"./wp_module_abc/module.cubin", "./wp_module_abc/module.meta"} <= names
    assert not {"./.from-carry", "./wp_module_abc/module.cu", "./lto/abc.lto"} & names, names
    # over the size limit: nothing is returned (the device tool would drop a file over 16 MB)
    (out / "warp_cache.tar.gz").unlink()
    env["WARP_CACHE_MAX_BYTES"] = "10"
    r = subprocess.run(["bash", "-c", script], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "not returned" in r.stdout and not (out / "warp_cache.tar.gz").exists()


def test_controllers_sh_seeds_a_fine_tune_from_its_parents_committed_checkpoint(tmp_path):
    """ctrl_axes_p has no checkpoint of its own: it starts from ctrl_axes's committed light checkpoint;
    once it has one (warm run, carried or committed), the parent is not copied again."""
    out = _stub_device_tree(tmp_path, "controllers.sh")
    parent = tmp_path / "assets/checkpoints/ctrl_axes"
    parent.mkdir(parents=True)
    (parent / "model_light.pt").write_bytes(b"parent")
    env = {**os.environ, "OUT": str(out), "RUNS_ROOT": str(tmp_path / "runs"), "VARIANTS": "ctrl_axes_p"}
    cmd = ["bash", "scripts/device/controllers.sh"]
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    seed = tmp_path / ".device/resume/ctrl_axes_p/model_light.pt"
    assert (
        seed.read_bytes() == b"parent"
        and "starts from assets/checkpoints/ctrl_axes/model_light.pt" in r.stdout
    )
    args = (out / "runs_args").read_text().splitlines()
    assert args[0] == "ctrl_axes_p" and "--env rewards.sigma_p=0.005" in args[1]
    # a warm run of its own: the parent is not copied again
    seed.unlink()
    (tmp_path / "runs/ctrl_axes_p").mkdir(parents=True)
    (tmp_path / "runs/ctrl_axes_p/model_1100.pt").write_bytes(b"own")
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and not seed.exists() and "starts from" not in r.stdout
    # EVAL=1: each trained policy's Table II in one archive, copied where planners.sh picks from
    (tmp_path / "runs/ctrl_axes_p/export").mkdir()
    (tmp_path / "runs/ctrl_axes_p/export/policy.pt").write_bytes(b"policy")
    stub = "import sys\nopen(sys.argv[sys.argv.index('--out') + 1], 'w').write('{}')\n"
    (tmp_path / "scripts/eval_tracking.py").write_text(stub)
    env.update(
        EVAL="1",
        EVALS_ROOT=str(tmp_path / "evals"),
        PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}",
    )
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    with tarfile.open(out / "controller_evals.tar.gz") as t:
        assert "evals/eval_ctrl_axes_p.json" in t.getnames()
    assert (tmp_path / "runs/eval_tracking_ctrl_axes_p.json").read_text() == "{}"
    # a fine-tune of a fine-tune: its parent's warm checkpoint on this machine; none anywhere: stop
    env.update(VARIANTS="ctrl_axes_p2", EVAL="")
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert (
        r.returncode == 0
        and "ctrl_axes_p2: starts from" in r.stdout
        and "runs/ctrl_axes_p/model_1100.pt" in r.stdout
    )
    assert (tmp_path / ".device/resume/ctrl_axes_p2/model_light.pt").read_bytes() == b"own"
    # side by side: the inward-reach fine-tune trains the evaluated foot y range, from the same parent
    env["VARIANTS"] = "ctrl_axes_p2 ctrl_axes_py"
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    args = (out / "runs_args").read_text().splitlines()
    assert r.returncode == 0 and args[0::2] == ["ctrl_axes_p2", "ctrl_axes_py"], r.stdout + r.stderr
    assert "--env commands.foot_offset_y=[-0.3,0.3]" in args[3] and "rewards.sigma_p=0.005" in args[3]
    assert (tmp_path / ".device/resume/ctrl_axes_py/model_light.pt").read_bytes() == b"own"
    # stage 2: the controller of record continued with the actuator network on the walking legs (hybrid)
    # and on all legs, each from ctrl_axes_p's newest checkpoint, evaluated on the measured-robot stand-in
    env.update(VARIANTS="controller_hybrid controller_acnet_all", EVAL="1")
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    args = (out / "runs_args").read_text().splitlines()
    assert r.returncode == 0, r.stdout + r.stderr
    assert args[0::2] == ["controller_hybrid", "controller_acnet_all"]
    net = "--actuator-net assets/actuator_nets/standin/actuator_net.npz"
    assert f"{net} --acnet-joints walking" in args[1] and f"{net} --acnet-joints all" in args[3]
    assert "rewards.sigma_p=0.005" in args[1] and "commands.stand_prob=0.1" in args[3]
    for v in ("controller_hybrid", "controller_acnet_all"):
        assert (tmp_path / f".device/resume/{v}/model_light.pt").read_bytes() == b"own"
    hybrid = tmp_path / "runs/controller_hybrid/export"
    hybrid.mkdir(parents=True)
    (hybrid / "policy.pt").write_bytes(b"policy")
    (tmp_path / "scripts/eval_tracking.py").write_text(
        "import sys\nopen(sys.argv[sys.argv.index('--out') + 1], 'w').write(repr(sys.argv[1:]))\n"
    )
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    evaluated = (tmp_path / "evals/eval_controller_hybrid.json").read_text()
    assert "'--standin', '{\"torque_speed\": false}'" in evaluated
    # a stand-in evaluation is not what planners.sh picks the planner's controller by
    assert not (tmp_path / "runs/eval_tracking_controller_hybrid.json").exists()
    env.update(VARIANTS="ctrl_axes_tight_p2", EVAL="")
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "train ctrl_axes_tight_p first" in r.stdout
    # the sigma_p chain's next step waits for ctrl_axes_p2 to be trained (a seed is not a checkpoint)
    env["VARIANTS"] = "ctrl_axes_p3"
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "train ctrl_axes_p2 first" in r.stdout
    (tmp_path / "runs/ctrl_axes_p2").mkdir(parents=True)
    (tmp_path / "runs/ctrl_axes_p2/model_1200.pt").write_bytes(b"p2")
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    args = (out / "runs_args").read_text().splitlines()
    assert r.returncode == 0 and args == ["ctrl_axes_p3", args[1]] and "rewards.sigma_p=0.0008" in args[1]
    assert (tmp_path / ".device/resume/ctrl_axes_p3/model_light.pt").read_bytes() == b"p2"
    env["VARIANTS"] = "ctrl_nope"
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "unknown variant ctrl_nope" in r.stdout


def _stub_device_tree(tmp_path, script):
    """A tree with `script` and stubs for env.sh and runs.sh (runs.sh records the runs it was given)."""
    dev = tmp_path / "scripts/device"
    dev.mkdir(parents=True)
    for name in {script, "eval_planner.sh", "seed_parent.sh"}:  # what planners.sh runs and sources
        (dev / name).write_text((ROOT / "scripts/device" / name).read_text())
    # a `python` that imports helom, as the real env.sh gives one (PYTHONPATH): the rows are named by it
    (dev / "env.sh").write_text(
        f"export PATH={Path(sys.executable).parent}:$PATH\nsave_warp_cache() {{ :; }}\n"
    )
    (dev / "runs.sh").write_text('printf "%s\\n" "$@" > "$OUT/runs_args"\n')
    out = tmp_path / "out"
    out.mkdir()
    return out


def _committed_controller(tmp_path, name, foot_y_error, light=True):
    d = tmp_path / "assets/checkpoints" / name
    (d / "export").mkdir(parents=True)
    (d / "export/policy.pt").write_bytes(b"policy")
    rows = [{"mean_abs": 0.01, "paper_mean_abs": 0.035}, {"mean_abs": foot_y_error, "paper_mean_abs": 0.01}]
    per_axis = [{"mean_abs": 0.02, "paper_mean_abs": 0.035}]
    (d / "eval_peraxis_nominal.json").write_text(json.dumps({"rows": rows, "per_axis_rows": per_axis}))
    if light:
        (d / "model_light.pt").write_bytes(b"light")
        args = "--num-envs 4096 --env rewards.sigma_p=0.005 --env commands.stand_prob=0.1"
        (d / "ledger.jsonl").write_text(
            json.dumps({"args": "old"}) + "\n" + json.dumps({"args": args}) + "\n"
        )


def test_planners_sh_picks_the_controller_closest_to_every_row_and_trains_helom_alone(tmp_path):
    out = _stub_device_tree(tmp_path, "planners.sh")
    _committed_controller(tmp_path, "ctrl_a", foot_y_error=0.066)  # worst row 6.6x the paper's
    _committed_controller(tmp_path, "ctrl_b", foot_y_error=0.012)  # worst row 1.2x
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
    out = _stub_device_tree(tmp_path, "planners.sh")
    _committed_controller(tmp_path, "ctrl_a", foot_y_error=0.066)
    _committed_controller(tmp_path, "ctrl_b", foot_y_error=0.012)  # the pick, were the run new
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
    out = _stub_device_tree(tmp_path, "planners.sh")
    _committed_controller(tmp_path, "ctrl_b", foot_y_error=0.012)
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
    out = _stub_device_tree(tmp_path, "eval_planner.sh")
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


def test_land_run_names_the_committed_controller_in_a_planner_sidecar(tmp_path, monkeypatch):
    # A planner trained on the GPU machine names its controller by the machine's run path; landed,
    # the sidecar must name the committed folder (eval_push and make_figures pair them by it), and a
    # run that is not landed here is left as it is and reported.
    spec = importlib.util.spec_from_file_location("land_run", ROOT / "scripts/device/land_run.py")
    land_run = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(land_run)
    monkeypatch.setattr(land_run, "ROOT", tmp_path)
    (tmp_path / "assets/checkpoints/ctl/export").mkdir(parents=True)
    dest = tmp_path / "assets/checkpoints/planner"
    (dest / "export").mkdir(parents=True)
    side = {
        "env": {"controller": {"source": "/tmp/runs/ctl/export/policy.pt"}},
        "other": "/tmp/runs/gone/x.pt",
    }
    (dest / "export" / "policy.json").write_text(json.dumps(side))
    (dest / "train_config.json").write_text(json.dumps({"controller": "/tmp/runs/ctl/export/policy.pt"}))
    rewritten, left = land_run.commit_paths(dest)
    got = json.loads((dest / "export" / "policy.json").read_text())
    assert got["env"]["controller"]["source"] == "assets/checkpoints/ctl/export/policy.pt"
    assert got["other"] == "/tmp/runs/gone/x.pt" and left == ["/tmp/runs/gone/"]
    assert json.loads((dest / "train_config.json").read_text())["controller"].startswith(
        "assets/checkpoints/ctl/"
    )
    assert rewritten == ["/tmp/runs/ctl/ -> assets/checkpoints/ctl/"]


def test_land_run_warns_when_the_tree_leaves_a_device_call_too_little_room():
    spec = importlib.util.spec_from_file_location("land_run", ROOT / "scripts/device/land_run.py")
    land_run = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(land_run)
    mib = 2**20
    lights = {"assets/checkpoints/a/model_light.pt": 8 * mib, "assets/checkpoints/b/model_light.pt": 6 * mib}
    assert land_run.tree_warning(53 * mib, lights) is None  # 53 + 8 (chunk) + 3 (cache) = 64 MiB
    w = land_run.tree_warning(54 * mib, lights)
    assert "54.0 MiB" in w and "git history" in w
    assert w.index("a/model_light.pt (8.0 MiB)") < w.index("b/model_light.pt (6.0 MiB)")  # largest first
    tree = land_run.tree_bytes()
    assert tree is None or tree > 0  # this checkout (None where git is missing)


def _git(repo, *args):
    subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True, text=True)


def test_restore_light_sh_brings_a_runs_last_checkpoint_back_from_git_history(tmp_path):
    """A run whose model_light.pt left the tree (git rm) gets its last committed version back in
    .device/resume/NAME, where runs.sh and seed_parent.sh look for a carried one."""
    repo = tmp_path / "repo"
    (repo / "scripts/device").mkdir(parents=True)
    (repo / "scripts/device/restore_light.sh").write_text(
        (ROOT / "scripts/device/restore_light.sh").read_text()
    )
    run = repo / "assets/checkpoints/ctl"
    run.mkdir(parents=True)
    _git(repo, "init", "-q")
    for k, v in (("user.email", "t@t"), ("user.name", "t")):
        _git(repo, "config", k, v)
    for content in (b"first", b"second"):  # two landings: the newest is restored
        (run / "model_light.pt").write_bytes(content)
        _git(repo, "add", "-A")
        _git(repo, "commit", "-qm", "land")
    (repo / "assets/checkpoints/kept").mkdir()
    (repo / "assets/checkpoints/kept/model_light.pt").write_bytes(b"in tree")
    _git(repo, "add", "-A")
    _git(repo, "rm", "-q", "assets/checkpoints/ctl/model_light.pt")
    _git(repo, "commit", "-qm", "move ctl's light checkpoint to history")
    sh = ["bash", "scripts/device/restore_light.sh"]
    r = subprocess.run([*sh, "ctl", "kept"], cwd=repo, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (repo / ".device/resume/ctl/model_light.pt").read_bytes() == b"second"
    assert (
        'carry: [".device/resume/ctl"]' in r.stdout
        and "kept: " in r.stdout
        and "nothing to restore" in r.stdout
    )
    assert not (repo / ".device/resume/kept").exists()  # it travels with the tree
    r = subprocess.run([*sh, "never"], cwd=repo, capture_output=True, text=True, timeout=60)
    assert (
        r.returncode == 2 and "never: no commit" in r.stdout and not (repo / ".device/resume/never").exists()
    )


def test_controllers_sh_seeds_a_fine_tune_from_a_carried_parent(tmp_path):
    """The parent's light checkpoint carried in (restore_light.sh) rather than committed: the fine-tune
    starts from it; with neither, it stops and names the restore command."""
    out = _stub_device_tree(tmp_path, "controllers.sh")
    carried = tmp_path / ".device/resume/ctrl_axes_p/model_light.pt"
    carried.parent.mkdir(parents=True)
    carried.write_bytes(b"carried parent")
    env = {**os.environ, "OUT": str(out), "RUNS_ROOT": str(tmp_path / "runs"), "VARIANTS": "ctrl_axes_p2"}

    def run():
        cmd = ["bash", "scripts/device/controllers.sh"]
        return subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)

    r = run()
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / ".device/resume/ctrl_axes_p2/model_light.pt").read_bytes() == b"carried parent"
    assert "starts from .device/resume/ctrl_axes_p/model_light.pt" in r.stdout
    carried.unlink()
    (tmp_path / ".device/resume/ctrl_axes_p2/model_light.pt").unlink()
    r = run()
    assert r.returncode == 2 and "restore_light.sh ctrl_axes_p" in r.stdout, r.stdout
