"""scripts/eval_tracking.py end to end on the committed controller (2 envs, short rows) and its
error-by-command bins against a direct numpy computation."""

from __future__ import annotations

import json

import numpy as np

from helom.figures.common import REPO_ROOT, scripts_module

POLICY = REPO_ROOT / "assets/checkpoints/controller/policy.pt"


def test_error_bins_match_numpy():
    et = scripts_module("eval_tracking")
    rng = np.random.default_rng(0)
    cmd = rng.uniform(-0.2, 0.2, 500)
    err = 0.1 * cmd + rng.normal(0, 0.01, 500)
    bins = et.error_bins(cmd, err, (-0.2, 0.2), nbins=4)
    assert [b["samples"] for b in bins] == [
        int(((cmd >= lo) & (cmd < lo + 0.1)).sum()) for lo in (-0.2, -0.1, 0.0, 0.1)
    ]
    second = err[(cmd >= -0.1) & (cmd < 0.0)]
    assert np.isclose(bins[1]["mean"], second.mean())
    assert np.isclose(bins[1]["mean_abs"], np.abs(second).mean())
    assert np.isclose(bins[1]["p90"], np.percentile(second, 90))
    # the commanded value's end point falls into the last bin, not a bin of its own
    assert sum(b["samples"] for b in et.error_bins(np.array([0.2, -0.2]), np.zeros(2), (-0.2, 0.2))) == 2


def test_eval_tracking_writes_table_bins_and_plot(tmp_path):
    et = scripts_module("eval_tracking")
    out, plot = tmp_path / "t.json", tmp_path / "t.png"
    args = ["--policy", str(POLICY), "--num-envs", "2", "--seconds", "0.4", "--hold", "0.2"]
    et.main([*args, "--settle", "0.06", "--out", str(out), "--plot", str(plot)])
    rows = json.loads(out.read_text())["rows"]
    assert len(rows) == len(et.ROWS) and plot.stat().st_size > 10_000
    for r, (_, _, cols, rng, mode, _) in zip(rows, et.ROWS, strict=True):
        # at most 2 envs x 2 holds x (10 - 3 settle steps) per command column (samples of an env that
        # just terminated are left out)
        assert 0.5 * 2 * 2 * 7 * len(cols) <= r["samples"] <= 2 * 2 * 7 * len(cols)
        assert sum(b["samples"] for b in r["by_command"]) == r["samples"]
        assert r["mode"] == mode
        # every commanded value lies in the row's range (absolute or offset from the default)
        lo, hi = rng
        assert all(lo - 1e-6 <= b["command_lo"] and b["command_hi"] <= hi + 1e-6 for b in r["by_command"])
        mean = sum(b["mean"] * b["samples"] for b in r["by_command"]) / r["samples"]
        assert r["min"] <= mean <= r["max"]
        assert np.isclose(
            sum(b["mean_abs"] * b["samples"] for b in r["by_command"]) / r["samples"],
            r["mean_abs"],
            rtol=1e-5,
        )


def test_samples_answer_the_command_they_were_taken_under():
    """Every sample of a hold carries that hold's command: the step that redraws the command (its state
    still answers the previous one) and the settle after it are left out, per world."""
    import dataclasses

    from helom.envs.controller import ControllerEnv, ControllerEnvConfig
    from helom.envs.policy_driver import PolicyDriver

    cfg = ControllerEnvConfig(num_envs=2, seed=4, stagger_episodes=False)
    cfg.termination = dataclasses.replace(cfg.termination, max_episode_steps=21)
    env = ControllerEnv(cfg)
    driver = PolicyDriver(POLICY, 2, env.obs_dims["policy"], env.device)
    et = scripts_module("eval_tracking")
    for _ in range(2):  # a second row on the same env: reset() must restart the command timer too
        cmds: list[np.ndarray] = []
        e = et.evaluate_row(env, driver, (4,), (-0.3, 0.3), "offset", 0.4, 0.2, 0.06, commands_out=cmds)
        per_step = cmds[0].reshape(-1, 2)  # (steps sampled, 2 envs)
        assert e.size == per_step.size == 2 * 2 * 7  # 2 holds x (10 steps - 3 settle), both envs
        for w in range(2):
            first, second = per_step[:7, w], per_step[7:, w]
            assert np.all(first == first[0]) and np.all(second == second[0]), per_step[:, w]
            assert first[0] != second[0]
