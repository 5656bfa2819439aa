"""scripts/device/ on the CPU: runs.sh's packing, env.sh's kernel cache, controllers.sh, land_run.py and
restore_light.sh, what the GPU sessions rely on (device time is scarce, so a broken script must fail
here first). planners.sh and eval_planner.sh: test_device_planners.py."""

import importlib.util
import json
import os
import subprocess
import sys
import tarfile
from pathlib import Path

import torch
from device_stubs import stub_device_tree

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
    out = stub_device_tree(tmp_path, "controllers.sh")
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
    out = stub_device_tree(tmp_path, "controllers.sh")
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
