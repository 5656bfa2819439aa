"""scripts/bench_update.py: the PPO update of a training checkpoint timed on synthetic rollouts (CPU,
tiny), alone and through planners.sh BENCH_UPDATE=1."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
from importlib import import_module
from pathlib import Path

import pytest
import torch
from device_stubs import stub_device_tree

from helom.rl import PPO, ActorCritic, CriticConfig, config_to_dict, planner_config

bench = import_module("scripts.bench_update")
DIMS = {"policy": 7, "critic": 11}


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory) -> str:
    """A planner-shaped training checkpoint (two critics, L2C2 on), small networks: what a run saves."""
    cfg = planner_config(critics=[CriticConfig(name="a"), CriticConfig(name="b")])
    cfg = dataclasses.replace(
        cfg, model=dataclasses.replace(cfg.model, actor_hidden_dims=[32, 16], critic_hidden_dims=[32, 16])
    )
    torch.manual_seed(0)
    ppo = PPO(ActorCritic(cfg.model, DIMS, 3), cfg.ppo, cfg.l2c2)
    path = tmp_path_factory.mktemp("run") / "model_light.pt"
    torch.save(
        {"format": "helom.rl.checkpoint/1", "config": config_to_dict(cfg), "alg": ppo.state_dict()}, path
    )
    return str(path)


def test_rows_and_shapes_are_the_runs(ckpt, tmp_path):
    bench.main(
        [
            ckpt,
            "--num-envs",
            "8",
            "--repeats",
            "1",
            "--warmup",
            "0",
            "--variants",
            "baseline,no_l2c2",
            "--out",
            str(tmp_path),
        ]
    )
    d = json.loads((tmp_path / "bench_update.json").read_text())
    assert [r["variant"] for r in d["rows"]] == ["baseline", "no_l2c2"]
    assert d["obs_dims"] == DIMS and d["num_actions"] == 3 and d["critics"] == 2
    assert d["rows"][0]["of_baseline"] == 1.0 and d["rows"][0]["mini_batches"] == 20
    assert all(r["update_s"] > 0 for r in d["rows"])


def flat(ppo) -> torch.Tensor:
    return torch.cat([q.detach().flatten() for q in ppo.actor_critic.parameters()])


def test_host_lr_is_the_same_step(ckpt):
    """The host_lr variant (the Python-float rate, unfused Adam) must take the baseline's optimizer step
    (else its timing compares methods); the baseline's Adam is the fused one reading the device rate."""
    cfg, alg, dims, na = bench.load_run(bench.Path(ckpt))
    before = flat(bench.make_ppo(cfg, alg, dims, na, "baseline", 8, torch.device("cpu")))
    params = []
    for v in ("baseline", "host_lr"):
        torch.manual_seed(3)
        ppo = bench.make_ppo(cfg, alg, dims, na, v, 8, torch.device("cpu"))
        assert all(bool(g["fused"]) == (v == "baseline") for g in ppo.optimizer.param_groups)
        bench.fill_rollout(ppo, dims, 8, torch.Generator().manual_seed(5))
        ppo.update()
        params.append(flat(ppo))
    assert (params[0] - before).abs().max() > 1e-4  # the update moved the parameters
    torch.testing.assert_close(params[1], params[0], rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--variants", "baseline,turbo"], "--variants: unknown ['turbo']"),
        (["--profile"], "--profile writes profile.txt into --out"),
        (["--num-envs", "0"], "--num-envs and --repeats must be at least 1"),
    ],
)
def test_bad_arguments_say_which(ckpt, args, message, capsys):
    with pytest.raises(SystemExit):
        bench.main([ckpt, *args])
    assert message in capsys.readouterr().err


def test_not_a_training_checkpoint(tmp_path, capsys):
    bad = tmp_path / "export.pt"
    torch.save({"format": "helom.rl.checkpoint/1", "iteration": 1}, bad)
    out = tmp_path / "out"
    with pytest.raises(SystemExit):
        bench.main([str(bad), "--out", str(out)])
    err = capsys.readouterr().err
    assert str(bad) in err and "config" in err
    assert not out.exists()


def test_planners_sh_benchmarks_the_update_of_its_first_run(ckpt, tmp_path):
    """BENCH_UPDATE=1: planners.sh times the first run's update on its newest checkpoint into $OUT."""
    out = stub_device_tree(tmp_path, "planners.sh")  # runs.sh stubbed: training is not tested here
    shutil.copy(Path(__file__).resolve().parents[1] / "scripts/bench_update.py", tmp_path / "scripts")
    run = tmp_path / "runs/planner_no_phase_weights"
    run.mkdir(parents=True)
    shutil.copy(ckpt, run / "model_800.pt")
    env = {**os.environ, "OUT": str(out), "RUNS_ROOT": str(tmp_path / "runs"), "DEVICE": "cpu"}
    env.update(PLANNERS="planner_no_phase_weights", EVAL="0", BENCH_UPDATE="1")
    env["BENCH_UPDATE_ARGS"] = "--num-envs 8 --repeats 1 --warmup 0 --variants baseline"

    def planners() -> subprocess.CompletedProcess:
        cmd = ["bash", "scripts/device/planners.sh"]
        return subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)

    r = planners()
    assert r.returncode == 0, r.stdout + r.stderr
    d = json.loads((out / "bench_update/bench_update.json").read_text())
    assert d["checkpoint"].endswith("model_800.pt") and [row["variant"] for row in d["rows"]] == ["baseline"]
    assert "Name" in (out / "bench_update/profile.txt").read_text()  # torch.profiler's table
    shutil.rmtree(run)
    r = planners()
    assert "BENCH_UPDATE: no checkpoint of planner_no_phase_weights" in r.stdout, r.stdout + r.stderr
