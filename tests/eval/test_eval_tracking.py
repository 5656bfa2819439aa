"""helom.eval in the mujoco_warp env (Warp CPU, one world per draw, short holds) and the
scripts/eval_tracking.py CLI end to end on the committed controller, both back ends."""

from __future__ import annotations

import dataclasses
import json
from importlib import import_module

import numpy as np
import pytest

from helom import REPO_ROOT
from helom.eval.rows import DRAWS, PAPER_ROWS, PER_AXIS_ROWS

POLICY = REPO_ROOT / "assets/checkpoints/controller/policy.pt"
N = len(DRAWS)  # one world per draw: a single pass
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")


@pytest.fixture(scope="module", autouse=True)
def _quiet():
    import torch
    import warp as wp

    wp.config.quiet = True
    torch.set_num_threads(1)


@pytest.fixture(scope="module")
def sim_samples():
    """2 holds of 10 steps, settle 3 steps: 2 x (10 - 3) samples per world (the redraw step and the
    settle left out)."""
    from helom.envs.policy_driver import PolicyDriver
    from helom.eval.tracking import make_env, run_sim

    env, _ = make_env(N, "cpu", 4, 0.4, domain_rand=False)
    driver = PolicyDriver(POLICY, N, env.obs_dims["policy"], env.device)
    default = env.commands.cmd_default.numpy()[0]
    return run_sim(env, driver, DRAWS, seconds=0.4, hold=0.2, settle=0.06), default


def test_each_draw_commands_only_its_columns_in_its_range(sim_samples):
    samples, default = sim_samples
    for d in DRAWS:
        s = samples[d.key]
        assert s.units == 1 and s.falls == 0, d.key
        assert s.command.shape == (2 * 7, 6), d.key
        other = [c for c in range(6) if c not in d.cols]
        # exactly the default: zero velocity, the foot at home (not merely small)
        assert np.array_equal(s.command[:, other], np.tile(default[other], (len(s.command), 1))), d.key
        for c in d.cols:
            shown = s.command[:, c] - (0.0 if d.mode == "absolute" else default[c])
            lo, hi = d.bounds
            assert np.all((shown >= lo - 1e-6) & (shown <= hi + 1e-6)), (d.key, shown)
        if d.key.endswith("_pos") or d.key.endswith("_neg"):
            sign = 1.0 if d.key.endswith("_pos") else -1.0
            assert np.all(sign * s.command[:, d.cols[0]] >= 0.0), d.key


def test_samples_answer_the_command_they_were_taken_under(sim_samples):
    """Every sample of a hold carries that hold's command: the step that redraws the command (its
    state still answers the previous one) and the settle after it are left out."""
    samples, _ = sim_samples
    for d in DRAWS:
        c = samples[d.key].command[:, d.cols[0]]
        first, second = c[:7], c[7:]
        assert np.all(first == first[0]) and np.all(second == second[0]), (d.key, c)
        assert first[0] != second[0], d.key


def test_measured_values_are_base_frame(sim_samples):
    """Velocity draws keep the foot at home: its measured base-frame position is near the default
    (a world-frame position would be off by the base's height and position); velocities are small."""
    samples, default = sim_samples
    for key in ("vx_0.2_pos", "vy_0.2_neg", "wz_0.5_pos"):
        s = samples[key]
        assert np.abs(s.measured[:, 3:] - default[3:6]).max() < 0.03, key
        assert np.abs(s.measured[:, :3]).max() < 1.0, key
    # a foot-x draw moves the foot forward: measured x follows the command's sign of change
    fx = samples["foot_x"]
    assert np.corrcoef(fx.command[:, 3], fx.measured[:, 3])[0, 1] > 0.5


def test_falls_are_counted_and_sample_nothing():
    """With a termination height above the robot every world terminates (and is reset) on every step:
    each step is a fall of each world, not a time-out, and no sample counts."""
    from helom.envs.policy_driver import PolicyDriver
    from helom.eval.tracking import make_env, run_sim
    from kernels.rewards import TerminationConfig

    n, steps = 4, 5
    env, _ = make_env(n, "cpu", 0, 0.1, False, termination=TerminationConfig(min_base_height=1.0))
    driver = PolicyDriver(POLICY, n, env.obs_dims["policy"], env.device)
    draws = DRAWS[:n]
    s = run_sim(env, driver, draws, seconds=steps * 0.02, hold=0.04, settle=0.0)
    assert [s[d.key].falls for d in draws] == [steps] * n
    assert all(s[d.key].command.shape[0] == 0 for d in draws)


def test_eval_command_config_turns_training_draws_off():
    from helom.eval.tracking import eval_command_config
    from kernels.commands import CommandConfig

    fields = {f.name for f in dataclasses.fields(CommandConfig)}
    train = {k: 0.3 for k in ("stand_prob", "single_axis_prob") if k in fields}
    cfg = eval_command_config(CommandConfig(resample_steps=500, **train), 25)
    assert cfg.resample_steps == 25 and all(getattr(cfg, k) == 0.0 for k in train)


def test_cli_writes_both_backends_bins_and_plot(tmp_path):
    main = import_module("scripts.eval_tracking").main

    out, plot = tmp_path / "t.json", tmp_path / "t.png"
    args = ["--policy", str(POLICY), "--num-envs", str(N), "--seconds", "0.4", "--hold", "0.2"]
    main([*args, "--settle", "0.06", "--no-domain-rand", "--backend", "both", "--episodes", "1",
          "--out", str(out), "--plot", str(plot)])  # fmt: skip
    res = json.loads(out.read_text())
    assert plot.stat().st_size > 10_000
    assert res["format"] == "helom.tracking/2" and res["backend"] == "sim" and res["passes"] == 1
    assert res["domain_randomization"] is False and res["mujoco"]["backend"] == "mujoco"
    for r_ in (res, res["mujoco"]):
        assert [r["key"] for r in r_["rows"]] == [r.key for r in PAPER_ROWS]
        assert [r["key"] for r in r_["per_axis_rows"]] == [r.key for r in PER_AXIS_ROWS]
        assert set(r_["draws"]) == {d.key for d in DRAWS} and r_["falls"] == 0
        assert set(r_["axes"]) == {"vx", "vy", "wz", "foot_x", "foot_y", "foot_z"}
        for r in r_["rows"] + r_["per_axis_rows"]:
            # the fields the readers use (Table II, tracking_vs_time, planners.sh)
            for k in (
                "metric",
                "range",
                "mean_abs",
                "min",
                "max",
                "samples",
                "paper_mean_abs",
                "meets_paper",
            ):
                assert k in r, k
            per_draw = 2 * 7 * len(r["error_columns"])  # one world / episode per draw, 2 holds of 7
            assert r["samples"] == per_draw * r["units"], r["key"]
            assert sum(b["samples"] for b in r["by_command"]) == r["samples"]
            lo, hi = r["command_range"]
            assert all(lo - 1e-6 <= b["command_lo"] and b["command_hi"] <= hi + 1e-6 for b in r["by_command"])
            assert r["min"] <= r["mean"] <= r["max"] and r["mean_abs"] >= abs(r["mean"])
            assert np.isclose(
                sum(b["mean_abs"] * b["samples"] for b in r["by_command"]) / r["samples"], r["mean_abs"]
            )
        for a in r_["axes"].values():
            assert a["samples"] > 0 and sum(b["samples"] for b in a["by_command"]) == a["samples"]


def test_cli_rejects_bad_timing_and_mujoco_with_standin():
    parse_args = import_module("scripts.eval_tracking").parse_args

    with pytest.raises(SystemExit):
        parse_args(["--policy", "p.pt", "--hold", "1.0", "--settle", "1.0"])
    with pytest.raises(SystemExit):
        parse_args(["--policy", "p.pt", "--backend", "mujoco", "--standin"])
    assert parse_args(["--policy", "p.pt", "--backend", "both", "--no-domain-rand"]).no_domain_rand
