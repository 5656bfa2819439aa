"""scripts/train.py command-line errors (no training: the process exits before building an env)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train.py"), *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )


def test_cuda_without_gpu_is_a_plain_error():
    import warp as wp

    if wp.get_cuda_device_count() > 0:
        pytest.skip("this machine has a GPU")
    r = _run("--device", "cuda", "--iterations", "0")
    assert r.returncode != 0
    assert "no CUDA GPU" in r.stderr


def test_bad_standin_config_names_the_field():
    r = _run("--device", "cpu", "--standin", '{"bogus": 1}', "--iterations", "0")
    assert r.returncode != 0
    assert "--standin" in r.stderr and "bogus" in r.stderr


def test_missing_resume_checkpoint():
    r = _run("--device", "cpu", "--resume", "/nonexistent/model_1.pt", "--iterations", "0")
    assert r.returncode != 0
    assert "no such checkpoint" in r.stderr


def test_planner_env_override_names_the_field():
    ctrl = "assets/checkpoints/controller/policy.pt"
    r = _run(
        "--stage",
        "planner",
        "--device",
        "cpu",
        "--controller",
        ctrl,
        "--env",
        "friction_mix=1",
        "--iterations",
        "0",
    )
    assert r.returncode != 0
    assert "no field 'friction_mix'" in r.stderr and "friction_combine" in r.stderr, r.stderr[-2000:]


def test_bad_env_override_names_the_field():
    r = _run("--device", "cpu", "--env", "rewards.sigma_q=0.1", "--iterations", "0")
    assert r.returncode != 0
    assert "no field 'sigma_q'" in r.stderr
