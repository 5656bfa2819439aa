"""The runner on a CUDA device (skipped without one). Also runs as a plain script on the GPU machine,
which has torch but no pytest: `python tests/rl/test_rl_cuda.py`."""

from __future__ import annotations

import sys
import tempfile
import time
import warnings
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from toy_env import PointMassEnv, shrink  # noqa: E402

from helom.rl import CriticConfig, OnPolicyRunner, controller_config, planner_config  # noqa: E402

try:
    import pytest

    pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
except ImportError:
    pytest = None

DEV = "cuda"


def _controller(seed: int = 0, num_envs: int = 256, cuda_graph: bool = False) -> OnPolicyRunner:
    cfg = shrink(controller_config(seed=seed))
    cfg.ppo.cuda_graph = cuda_graph
    return OnPolicyRunner(PointMassEnv(num_envs, device=DEV, seed=seed), cfg)


def _planner(seed: int = 0, num_envs: int = 256, cuda_graph: bool = False) -> OnPolicyRunner:
    cfg = shrink(planner_config([CriticConfig("tracking"), CriticConfig("effort")], seed=seed))
    cfg.ppo.cuda_graph = cuda_graph
    return OnPolicyRunner(
        PointMassEnv(num_envs, device=DEV, seed=seed, observe_velocity=True, reward_groups=2), cfg
    )


def _params(r: OnPolicyRunner) -> dict[str, torch.Tensor]:
    out = dict(r.alg.actor_critic.state_dict())
    if r.alg.estimator is not None:
        out.update({f"est.{k}": v for k, v in r.alg.estimator.state_dict().items()})
    return out


def test_cuda_training_improves():
    for make in (_controller, _planner):
        r = make()
        m = r.learn(30)
        first, last = m[0]["Train/mean_reward"], sum(x["Train/mean_reward"] for x in m[-5:]) / 5
        assert last > first + 0.25, f"{make.__name__}: {first:.3f} -> {last:.3f}"
        assert next(r.alg.actor_critic.parameters()).device.type == "cuda"


def test_cuda_resume_is_bit_identical():
    for make in (_controller, _planner):
        with tempfile.TemporaryDirectory() as d:
            straight = make()
            straight.learn(6)
            first = make()
            first.learn(3)
            ckpt = first.save(Path(d) / "c.pt")
            torch.rand(100, device=DEV)
            resumed = make(seed=7)
            resumed.load(ckpt)
            resumed.learn(3)
            a, b = _params(straight), _params(resumed)
            diff = [k for k in a if not torch.equal(a[k], b[k])]
            assert not diff, f"{make.__name__}: parameters differ after resume: {diff}"


def test_cuda_export_matches_live():
    r = _controller()
    r.learn(2)
    with tempfile.TemporaryDirectory() as d, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        paths = r.export(d)
        module = torch.jit.load(str(paths["torchscript"]))
    norm = r.alg.actor_critic.normalizers["policy"]
    hist = (torch.randn(64, 11, 6, device=DEV) + norm.mean).contiguous()
    live = r.get_inference_policy()({"policy": hist[:, -1]}, hist)
    exported = module(hist[:, -1].cpu(), hist.cpu())
    torch.testing.assert_close(exported, live.cpu(), rtol=1e-4, atol=1e-4)


def test_cuda_nan_guard():
    cfg = shrink(controller_config(seed=0))
    r = OnPolicyRunner(PointMassEnv(32, device=DEV, nan_at_step=2, nan_worlds=slice(None)), cfg)
    try:
        r.learn(1)
    except FloatingPointError as e:
        assert "obs['policy']" in str(e), str(e)
    else:
        raise AssertionError("NaN guard did not raise")


def test_cuda_graph_update_matches_eager():
    """PPOConfig.cuda_graph: the mini-batch steps replayed as one CUDA graph train as the eager steps do
    (controller with its estimator, planner with two critics and L2C2, whose random draws happen inside
    the captured step), and the capture did not fall back. TF32 off on both sides: TF32 products of
    two GEMM algorithms (cuBLAS may pick others under capture) differ by ~1e-3 relative, fp32 ones by
    rounding. After 1 iteration (the same rollout, one update: warm-up steps, capture, replays) and 3."""
    for make in (_controller, _planner):
        for iterations in (1, 3):
            runs = []
            for graph in (False, True):  # built and trained in turn: the runner seeds the global RNGs
                r = make(cuda_graph=graph)
                r.alg.cfg.tf32 = False
                m = r.learn(iterations)
                runs.append((r, m))
            (eager, m_eager), (graphed, m_graph) = runs
            where = f"{make.__name__}, {iterations} iteration(s)"
            assert eager.alg.update_mode == "eager" and graphed.alg.update_mode == "graph", where
            a, b = _params(eager), _params(graphed)
            diff = {k: (b[k].double() - a[k].double()).abs().max().item() for k in a}
            worst = max(diff, key=diff.get)
            scale = a[worst].double().abs().max().item()
            for k in a:
                torch.testing.assert_close(
                    b[k],
                    a[k],
                    rtol=1e-4,
                    atol=1e-5,
                    msg=f"{where}: {k}; worst {worst} {diff[worst]:.3g} of {scale:.3g}",
                )
            for key in ("Loss/surrogate", "Loss/value", "Train/mean_reward"):
                x, y = m_eager[-1].get(key), m_graph[-1].get(key)
                assert x is not None and abs(x - y) <= 1e-4 * max(1.0, abs(x)), f"{where} {key}: {x} vs {y}"


def _throughput() -> None:
    """Env steps/s of the full loop on the toy env at a realistic size (informative, not a test)."""
    cfg = controller_config(seed=0, progress_bar=False, log_every=0)
    r = OnPolicyRunner(PointMassEnv(4096, device=DEV), cfg)
    r.learn(2)
    torch.cuda.synchronize()
    t = time.perf_counter()
    m = r.learn(5)
    torch.cuda.synchronize()
    dt = (time.perf_counter() - t) / 5
    coll = sum(x["Perf/collection_time"] for x in m) / 5
    print(
        f"4096 envs x 24 steps, [512,256,128] + estimator: {dt * 1e3:.0f} ms/iteration, "
        f"rollout {coll * 1e3:.0f} ms"
    )


if __name__ == "__main__":
    print(torch.__version__, torch.cuda.get_device_name(0))
    for name, fn in list(globals().items()):
        if name.startswith("test_"):
            t0 = time.perf_counter()
            fn()
            print(f"PASSED {name} ({time.perf_counter() - t0:.1f} s)", flush=True)
    _throughput()
