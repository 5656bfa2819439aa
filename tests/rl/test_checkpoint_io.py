"""Checkpoints load with weights_only=True; old ones still load; bad files give errors naming the file."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import torch
from toy_env import PointMassEnv, shrink

from helom.envs.planner_train import load_frozen_policy
from helom.rl import ActorCritic, CriticConfig, OnPolicyRunner, controller_config, planner_config
from helom.rl.checkpoint_io import CheckpointError, load_checkpoint, model_obs_dims

ROOT = Path(__file__).resolve().parents[2]


def _runner(seed: int = 0) -> OnPolicyRunner:
    cfg = shrink(controller_config(seed=seed))
    cfg.num_steps_per_env = 4
    return OnPolicyRunner(PointMassEnv(8, seed=seed), cfg)


def _legacy(path: Path, out: Path) -> Path:
    """The file the code before helom.rl.checkpoint_io wrote: the numpy RNG state as its numpy tuple."""
    ckpt = torch.load(path, weights_only=True)
    d = ckpt["rng"]["numpy"]
    ckpt["rng"]["numpy"] = (
        d["bit_generator"],
        d["keys"].numpy().astype(np.uint32),
        d["pos"],
        d["has_gauss"],
        d["cached_gaussian"],
    )
    torch.save(ckpt, out)
    return out


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> Path:
    r = _runner()
    r.learn(1)
    np.random.seed(7)  # noqa: NPY002
    np.random.rand(3)  # noqa: NPY002  (a non-trivial position in the stream)
    return r.save(tmp_path_factory.mktemp("ckpt") / "model_1.pt")


def test_new_checkpoint_needs_no_allow_list(saved):
    assert torch.serialization.get_unsafe_globals_in_checkpoint(saved) == []
    ckpt = torch.load(saved, map_location="cpu", weights_only=True)
    assert ckpt["iteration"] == 1 and isinstance(ckpt["rng"]["numpy"]["keys"], torch.Tensor)


def test_numpy_rng_restored_from_new_and_legacy_files(saved, tmp_path):
    np.random.seed(7)  # noqa: NPY002
    np.random.rand(3)  # noqa: NPY002
    want = np.random.rand(5)  # noqa: NPY002  (what follows the saved state)
    legacy = _legacy(saved, tmp_path / "legacy.pt")
    assert "numpy.ndarray" in torch.serialization.get_unsafe_globals_in_checkpoint(legacy)
    for path in (saved, legacy):
        np.random.seed(123)  # noqa: NPY002
        r = _runner(seed=5)
        r.load(path)
        assert r.iteration == 1
        np.testing.assert_array_equal(np.random.rand(5), want)  # noqa: NPY002


def _light_checkpoint_main():
    spec = importlib.util.spec_from_file_location(
        "light_checkpoint", ROOT / "scripts/device/light_checkpoint.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main


def test_light_checkpoint_converts_a_legacy_file(saved, tmp_path, capsys):
    main = _light_checkpoint_main()
    legacy = _legacy(saved, tmp_path / "legacy.pt")
    light = tmp_path / "model_light.pt"
    assert main([str(legacy), str(light)]) == 0
    assert torch.serialization.get_unsafe_globals_in_checkpoint(light) == []
    ckpt = torch.load(light, weights_only=True)
    assert ckpt["obs"] == {} and ckpt["obs_history"] is None and ckpt["env"] is None
    ref = torch.load(saved, weights_only=True)["rng"]["numpy"]
    assert (
        torch.equal(ckpt["rng"]["numpy"]["keys"], ref["keys"]) and ckpt["rng"]["numpy"]["pos"] == ref["pos"]
    )
    r = _runner(seed=3)
    with pytest.warns(UserWarning, match="env state not restored"):  # the toy env has no state_dict
        r.load(light)
    assert r.iteration == 1
    assert main([str(tmp_path / "nope.pt"), str(light)]) == 2
    assert "nope.pt: checkpoint not found" in capsys.readouterr().err


def test_light_checkpoint_moments_bf16_resume_as_float32(saved, tmp_path):
    main = _light_checkpoint_main()
    light = tmp_path / "model_light.pt"
    assert main([str(saved), str(light)]) == 0
    full, ckpt = torch.load(saved, weights_only=True), torch.load(light, weights_only=True)
    states = list(ckpt["alg"]["optimizer"]["state"].values())
    assert states and all(s["exp_avg_sq"].dtype == torch.bfloat16 for s in states)
    for k, s in ckpt["alg"]["optimizer"]["state"].items():
        ref = full["alg"]["optimizer"]["state"][k]["exp_avg"]
        torch.testing.assert_close(s["exp_avg"].float(), ref, rtol=1e-2, atol=1e-30)
    r = _runner(seed=3)
    with pytest.warns(UserWarning, match="env state not restored"):
        r.load(light)
    moments = [v for st in r.alg.optimizer.state.values() for n, v in st.items() if n.startswith("exp_avg")]
    assert moments and all(v.dtype == torch.float32 for v in moments)
    r.learn(1)  # and training goes on from it
    assert r.iteration == 2


class _RunsCode:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):  # unpickling it would create the marker file
        return (Path.touch, (self.marker,))


def test_bad_files_are_named(tmp_path):
    marker = tmp_path / "code_ran"
    evil = tmp_path / "evil.pt"
    torch.save({"format": "helom.rl.checkpoint/1", "x": _RunsCode(marker)}, evil)
    with pytest.raises(CheckpointError, match=r"evil\.pt: refused to load: it holds Python objects .*Path"):
        load_checkpoint(evil)
    assert not marker.exists()

    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a checkpoint at all" * 10)
    with pytest.raises(CheckpointError, match=r"corrupt\.pt: not a torch\.save file .*expected a helom"):
        load_checkpoint(corrupt)
    truncated = tmp_path / "truncated.pt"
    torch.save({"a": torch.zeros(1000)}, tmp_path / "ok.pt")
    raw = (tmp_path / "ok.pt").read_bytes()
    truncated.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CheckpointError, match=r"truncated\.pt: not a torch\.save file"):
        load_checkpoint(truncated)
    with pytest.raises(CheckpointError, match=r"missing\.pt: checkpoint not found"):
        load_checkpoint(tmp_path / "missing.pt")

    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(2)}, other)
    with pytest.raises(CheckpointError, match=r"other\.pt: not a helom\.rl\.checkpoint/1 checkpoint"):
        _runner().load(other)
    # the planner's controller loader: a non-TorchScript, non-checkpoint file is named too
    with pytest.raises(ValueError, match=r"corrupt\.pt: not a torch\.save file .*TorchScript policy"):
        load_frozen_policy(corrupt)


class _ProgressEnv(PointMassEnv):
    """The toy env with a curriculum-like progress state (as PlannerEnv.progress_state)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.level = torch.zeros(1, 2, dtype=torch.int32)

    def progress_state(self) -> dict:
        return {"curriculum_level": self.level.clone()}

    def load_progress_state(self, state: dict) -> None:
        self.level.copy_(state["curriculum_level"])


def test_light_checkpoint_keeps_the_envs_progress(tmp_path):
    cfg = shrink(controller_config(seed=0))
    cfg.num_steps_per_env = 4
    r = OnPolicyRunner(_ProgressEnv(8, seed=0), cfg)
    r.learn(1)
    r.env.level.fill_(4)
    light = tmp_path / "model_light.pt"
    assert _light_checkpoint_main()([str(r.save(tmp_path / "model_1.pt")), str(light)]) == 0
    assert torch.load(light, weights_only=True)["env"] is None  # the per-world state is dropped
    fresh = OnPolicyRunner(_ProgressEnv(8, seed=1), cfg)
    with pytest.warns(UserWarning, match="curriculum progress"):
        fresh.load(light)
    assert fresh.env.level.tolist() == [[4, 4]]


def test_metrics_pack_into_tensors_and_unpack_exactly(tmp_path):
    from helom.rl.checkpoint_io import pack_metrics, unpack_metrics

    metrics = [
        {"iteration": 1.0, "Log/success_rate": 0.25, "Log/success_time_s": None},
        {"iteration": 2.0, "Log/success_rate": 1 / 3, "Perf/total_env_steps": 1289748480.0 + 1},
        {"iteration": 3.0, "Log/success_time_s": 8.175310134887695},
    ]
    packed = pack_metrics(metrics)
    assert packed["values"].dtype == torch.float64 and tuple(packed["values"].shape) == (3, 4)
    torch.save({"metrics": packed}, tmp_path / "m.pt")
    back = unpack_metrics(load_checkpoint(tmp_path / "m.pt")["metrics"])  # weights_only=True reads it
    assert back == metrics  # same keys per iteration (absent stays absent), None stays None, floats exact
    assert [list(m) for m in back] == [list(m) for m in metrics]
    assert pack_metrics(packed) is packed  # packing twice changes nothing
    assert unpack_metrics(metrics) == metrics and unpack_metrics(None) == []  # older checkpoints: a list


def test_model_obs_dims_reads_known_sizes_then_normalizers_and_names_a_missing_key():
    cfg = planner_config(critics=[CriticConfig(name="a"), CriticConfig(name="b")]).model
    sd = ActorCritic(cfg, {"policy": 7, "critic": 11}, 3).state_dict()
    assert model_obs_dims(cfg, sd, "run.pt") == {"policy": 7, "critic": 11}
    # a run's env.obs_dims wins over the normalizers, and keys the model does not read are kept
    assert model_obs_dims(cfg, sd, "run.pt", {"policy": 5, "extra": 2}) == {
        "policy": 5,
        "extra": 2,
        "critic": 11,
    }
    del sd["normalizers.critic.mean"]
    with pytest.raises(
        CheckpointError, match=r"run\.pt: obs size of 'critic' unknown .*normalizers\.critic\.mean"
    ):
        model_obs_dims(cfg, sd, "run.pt")
