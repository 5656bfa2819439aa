"""Runner: exact resume, NaN guard, logging files, export."""

from __future__ import annotations

import json
import warnings

import pytest
import torch
from toy_env import PointMassEnv, shrink

from helom.rl import CriticConfig, OnPolicyRunner, RunnerConfig, controller_config, planner_config


def _controller(num_envs: int = 16, seed: int = 0, **env_kw) -> OnPolicyRunner:
    cfg = shrink(controller_config(seed=seed))
    cfg.num_steps_per_env = 8
    return OnPolicyRunner(PointMassEnv(num_envs, seed=seed, **env_kw), cfg)


def _planner(num_envs: int = 16, seed: int = 0) -> OnPolicyRunner:
    cfg = shrink(planner_config([CriticConfig("tracking"), CriticConfig("effort")], seed=seed))
    cfg.num_steps_per_env = 8
    return OnPolicyRunner(PointMassEnv(num_envs, seed=seed, observe_velocity=True, reward_groups=2), cfg)


def _state(runner: OnPolicyRunner) -> dict[str, torch.Tensor]:
    out = {f"ac.{k}": v for k, v in runner.alg.actor_critic.state_dict().items()}
    if runner.alg.estimator is not None:
        out.update({f"est.{k}": v for k, v in runner.alg.estimator.state_dict().items()})
    return out


@pytest.mark.parametrize("make", [_controller, _planner], ids=["controller", "planner"])
def test_resume_is_bit_identical(tmp_path, make):
    N, K = 3, 3
    straight = make()
    straight.learn(N + K)

    first = make()
    first.learn(N)
    ckpt = first.save(tmp_path / "ckpt.pt")
    # Disturb the global RNG: load() must restore it.
    torch.rand(1000)
    resumed = make(seed=123)
    resumed.load(ckpt)
    assert resumed.iteration == N
    resumed.learn(K)

    a, b = _state(straight), _state(resumed)
    assert a.keys() == b.keys()
    diff = [k for k in a if not torch.equal(a[k], b[k])]
    assert not diff, f"parameters differ after resume: {diff}"
    assert straight.alg.learning_rate == resumed.alg.learning_rate
    sa, sb = straight.alg.optimizer.state_dict(), resumed.alg.optimizer.state_dict()
    assert all(torch.equal(sa["state"][i]["exp_avg"], sb["state"][i]["exp_avg"]) for i in sa["state"])
    assert torch.equal(straight.env.p, resumed.env.p)


def test_a_few_nonfinite_worlds_are_counted_not_fatal():
    """One world of 64 returns a NaN observation: it is zeroed, its episode ends, the iteration logs it
    and training goes on with finite parameters."""
    runner = _controller(num_envs=64, nan_at_step=3)  # the env's third step: rollout step 2
    rec = runner.learn(1)[-1]
    assert rec["Train/nonfinite_worlds"] == 1
    storage = runner.alg.storage
    assert torch.isfinite(storage.obs["policy"]).all()
    # the bad step ended world 1's episode in the stored rollout (no bootstrap through the NaN)
    assert bool(storage.dones[2, 1])
    assert runner.learn(1)[-1]["Train/nonfinite_worlds"] == 0
    assert all(torch.isfinite(p).all() for p in runner.alg.actor_critic.parameters())


def test_widespread_nonfinite_values_stop_the_run_naming_the_tensor():
    runner = _controller(num_envs=16, nan_at_step=3, nan_worlds=slice(None))
    with pytest.raises(
        FloatingPointError, match=r"obs\['policy'\] in 16 of 16 worlds at iteration 0.*env ids: \[0, 1, 2"
    ):
        runner.learn(1)


def test_logging_checkpoints_and_curves(tmp_path):
    cfg = shrink(controller_config(seed=0))
    cfg.num_steps_per_env = 8
    cfg.save_interval = 2
    cfg.log_every = 1
    env = PointMassEnv(16, seed=0, max_episode_length=10)
    runner = OnPolicyRunner(env, cfg, log_dir=tmp_path, env_cfg={"name": "point_mass"})
    metrics = runner.learn(3)
    assert {"model_2.pt", "model_2.json", "model_3.pt", "model_3.json", "training_curves.png"} <= {
        p.name for p in tmp_path.iterdir()
    }
    assert any(p.name.startswith("events.out.tfevents") for p in tmp_path.iterdir())
    resolved = json.loads((tmp_path / "model_3.json").read_text())
    assert resolved["runner"]["estimator"]["history_length"] == 11
    assert resolved["env"]["obs_dims"]["policy"] == 6 and resolved["env_cfg"] == {"name": "point_mass"}
    m = metrics[-1]
    for key in (
        "Loss/surrogate",
        "Loss/value",
        "Loss/estimator_vel",
        "Train/mean_reward",
        "Train/mean_episode_return",
        "Episode/r_tracking",
        "Log/mean_speed",
        "Perf/steps_per_s",
        "Policy/learning_rate",
    ):
        assert m[key] is not None, key
    # Episodes of 10 steps: every env finished at least once in 8 steps, the logged length is exact.
    assert m["Train/mean_episode_length"] <= 10.0
    assert (tmp_path / "training_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_env_returning_views_is_not_corrupted():
    # The toy env overwrites the same output buffers every step; storage must hold copies.
    runner = _controller()
    runner.learn(1)
    st = runner.alg.storage
    pol = st.obs["policy"]
    assert not torch.equal(pol[0], pol[1])
    assert pol.data_ptr() != runner.env._obs["policy"].data_ptr()


@pytest.mark.parametrize("make", [_controller, _planner], ids=["controller", "planner"])
def test_exported_torchscript_matches_live_policy(tmp_path, make):
    runner = make()
    runner.learn(2)  # non-trivial normalizer statistics
    norm = runner.alg.actor_critic.normalizers["policy"]
    assert norm.count.item() > 0 and not torch.allclose(norm.mean, torch.zeros_like(norm.mean))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ONNX may be unavailable here
        paths = runner.export(tmp_path)
        module = torch.jit.load(str(paths["torchscript"]))
    g = torch.Generator().manual_seed(1)
    N, D = 32, runner.env.obs_dims["policy"]
    H = runner.cfg.estimator.history_length if runner.alg.estimator is not None else 1
    history = torch.randn(N, H, D, generator=g) * 2 + norm.mean
    obs = {"policy": history[:, -1].clone()}
    live = runner.get_inference_policy()(obs, history if runner.alg.estimator is not None else None)
    exported = module(obs["policy"], history)
    torch.testing.assert_close(exported, live, rtol=1e-5, atol=1e-5)
    side = json.loads(paths["sidecar"].read_text())
    assert side["format"] == "helom.policy/1"
    assert side["policy"]["obs_dim"] == D and side["policy"]["uses_history"] == (
        runner.alg.estimator is not None
    )
    assert side["env"]["obs_layout"][0] == ["position", 2] and side["policy"]["dt"] == runner.env.dt
    if "onnx" in paths:
        assert paths["onnx"].stat().st_size > 0


def test_sidecar_rejects_inconsistent_layout(tmp_path):
    runner = _controller()
    with pytest.raises(ValueError, match="obs_layout sizes add up to 3"):
        runner.export(tmp_path, env_info={"obs_layout": [["a", 1], ["b", 2]]})
    assert not list(tmp_path.iterdir()), "nothing may be written when the sidecar is invalid"


def test_estimator_target_size_is_checked():
    cfg = shrink(controller_config(seed=0))
    cfg.estimator.velocity_dim = 2
    with pytest.raises(ValueError, match="velocity_dim is 2"):
        OnPolicyRunner(PointMassEnv(4), cfg)


def test_missing_obs_key_is_named():
    cfg = shrink(RunnerConfig(seed=0))
    cfg.model.actor_obs_key = "planner_obs"
    with pytest.raises(KeyError, match="planner_obs"):
        OnPolicyRunner(PointMassEnv(4), cfg)


def test_onnx_export_matches_torchscript(tmp_path):
    onnx = pytest.importorskip("onnx")
    from onnx.reference import ReferenceEvaluator

    runner = _controller()
    runner.learn(2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        paths = runner.export(tmp_path)
        module = torch.jit.load(str(paths["torchscript"]))
    assert "onnx" in paths, "torch.onnx export failed although onnx is installed"
    model = onnx.load(str(paths["onnx"]))
    onnx.checker.check_model(model)
    history = torch.randn(5, 11, 6) + runner.alg.actor_critic.normalizers["policy"].mean
    obs = history[:, -1].contiguous()
    (out,) = ReferenceEvaluator(model).run(None, {"obs": obs.numpy(), "history": history.numpy()})
    torch.testing.assert_close(torch.from_numpy(out), module(obs, history), rtol=1e-5, atol=1e-5)


class _EpisodeSumsEnv(PointMassEnv):
    """Reports a constant per-episode value through the sync-free (sum, count) channel."""

    def step(self, actions):
        obs, rew, done, extras = super().step(actions)
        d = done.float()
        extras = dict(
            extras, episode_sums={"const": ((2.5 * d).sum(), d.sum()), "never": (d.sum() * 0, d.sum() * 0)}
        )
        return obs, rew, done, extras


def test_episode_sums_are_averaged_and_empty_ones_are_none():
    env = _EpisodeSumsEnv(num_envs=16, seed=0)
    runner = OnPolicyRunner(env, shrink(controller_config(seed=0, progress_bar=False, log_every=0)))
    recs = runner.learn(4)
    finished = [r for r in recs if r["Train/mean_episode_length"] is not None]
    assert finished, "the toy env must end some episodes within 4 iterations"
    for r in recs:
        assert r["Episode/never"] is None
        ended = r["Train/mean_episode_length"] is not None
        assert (r["Episode/const"] == pytest.approx(2.5)) if ended else (r["Episode/const"] is None)


@pytest.mark.parametrize("start", [False, True])
def test_update_sets_tf32_only_inside_and_only_on_cuda(start):
    """PPOConfig.tf32 applies to the update alone: rollouts keep the flag the process had."""
    runner = _planner()
    flags = torch.backends.cuda.matmul
    seen = []
    inner = runner.alg._update
    runner.alg._update = lambda: (seen.append(flags.allow_tf32), inner())[1]
    flags.allow_tf32 = start
    try:
        runner.learn(1)
        assert flags.allow_tf32 is start
    finally:
        flags.allow_tf32 = False
    assert seen == [False]  # CPU: never TF32, whatever the process flag was
