"""scripts/device/runs.sh on the CPU: the packing the GPU sessions rely on (device time is scarce, so a
broken script must fail here first)."""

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
    with tarfile.open(out / "ctl_snapshots.tar.gz") as t:
        snaps = {n for n in t.getnames() if n.endswith("policy.pt")}
    assert snaps == {"snapshots/it_2/policy.pt"}  # SNAP_EVERY=2 keeps it_2, drops it_1
    assert '"sigma_xy": 0.1' in (tmp_path / "x/ctl/model.json").read_text()

    # Same NAME again: resumes from the run's newest checkpoint and trains 2 more iterations.
    cmd[-1] = args.replace("--iterations 2", "--iterations 4")
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    log = (tmp_path / "runs/ctl/train.log").read_text()
    assert "resumed from" in log and "at iteration 2" in log
