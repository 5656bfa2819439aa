"""helom.eval.push_rollout: the planner rollout loop records what Table I and the figures read.

Two worlds on the CPU, a few control steps: world 0 starts with its object on the target (it succeeds
on the first step), world 1 has a target 1 m away (it times out / runs out of budget)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from helom import REPO_ROOT
from helom.eval import push_rollout
from helom.eval.push_episodes import first_episodes
from helom.eval.push_rollout import Rollout, rollout, run_push, trace_end
from helom.eval.push_scenarios import Scenario, setup_scenarios

CONTROLLER = REPO_ROOT / "assets/checkpoints/controller/policy.pt"
PLANNER = REPO_ROOT / "assets/checkpoints/planner/export/policy.pt"
SCENARIOS = [Scenario("on_target", "on target", target=(0.0, 0.0, 0.0)), Scenario("far", "far")]
BAND = (0.05, math.radians(5.0))  # the success band: kernels/planner_rewards.py defaults
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")


@pytest.fixture(scope="module")
def policies():
    from helom.envs.planner_train import load_frozen_policy

    return load_frozen_policy(PLANNER, "cpu"), load_frozen_policy(CONTROLLER, "cpu")


@pytest.fixture
def host_copies(monkeypatch):
    calls = []
    orig = push_rollout._to_host

    def counted(tensors):
        calls.append(sorted(tensors))
        return orig(tensors)

    monkeypatch.setattr(push_rollout, "_to_host", counted)
    return calls


def test_trace_end_cases():
    done = np.zeros(10, bool)
    reached = np.zeros(10, bool)
    assert trace_end(done, reached, 3) == (10, -1, -1)  # the budget ran out
    reached[2:] = True
    assert trace_end(done, reached, 3) == (6, 2, -1)  # steps 0..5: success at 2, held 3 more
    done[4] = True
    assert trace_end(done, reached, 3) == (4, 2, 4)  # ended inside the hold: its reset state left out
    done[4], done[5] = False, True
    assert trace_end(done, reached, 3) == (5, 2, 5)  # the end comes first on the step the hold is over
    done[5], done[6] = False, True
    assert trace_end(done, reached, 3) == (6, 2, 6)  # held, then ended: the end is not reached
    assert trace_end(done, np.zeros(10, bool), 3) == (6, -1, 6)


def test_first_episodes_picks_each_worlds_first_end():
    s, n = 4, 3
    done = torch.zeros((s, n), dtype=torch.bool)
    done[1, 0] = done[3, 0] = done[2, 1] = True  # world 2 never ends
    ramp = torch.arange(s * n, dtype=torch.float32).reshape(s, n)
    r = Rollout(
        dt=0.02,
        done=done,
        outcome=(ramp % 4).to(torch.int32),
        end_time=ramp,
        reached=torch.zeros((s, n), dtype=torch.bool),
        disturbed=ramp > 5,
        distance=ramp + 100,
        yaw_error=ramp + 200,
        object_type=torch.zeros(n, dtype=torch.int32),
        object_params=torch.zeros((n, 18)),
        object_size=torch.zeros((n, 3)),
        target=torch.zeros((n, 3)),
        foot_contact_steps=torch.tensor([[1.0, 0.0], [3.0, 1.0], [0.0, 2.0]]),
    )
    ep = first_episodes(r)
    # shares of each first episode's steps: 2, 3 and (never ended) all 4 of them
    torch.testing.assert_close(ep.foot_contact_share, torch.tensor([[0.5, 0.0], [1.0, 1 / 3], [0.0, 0.5]]))
    assert ep.outcome.tolist() == [int(ramp[1, 0]) % 4, int(ramp[2, 1]) % 4, -1]
    assert ep.time[:2].tolist() == [ramp[1, 0], ramp[2, 1]] and math.isnan(ep.time[2])
    assert ep.final_distance.tolist() == [ramp[1, 0] + 100, ramp[2, 1] + 100, ramp[0, 2] + 100]
    assert ep.final_yaw_error.tolist() == [ramp[1, 0] + 200, ramp[2, 1] + 200, 0.0]
    assert ep.start_distance.tolist() == (ramp[0] + 100).tolist()
    assert ep.disturbed.tolist() == [False, True, False]


def test_table_episodes_success_and_time_match_the_record(policies, host_copies):
    from helom.envs.planner import OUTCOME_SUCCESS, OUTCOME_TIMEOUT
    from helom.eval.push import make_env

    planner, controller = policies
    env = make_env(controller, 2, "cpu", 3, episode_seconds=0.2, friction_combine="max")
    setup = lambda e: setup_scenarios(e, SCENARIOS)  # noqa: E731
    r = rollout(env, planner, env.max_episode_length + 1, setup=setup, record_states=True)
    assert len(host_copies) == 1  # one copy to the host for the whole batch
    ep = first_episodes(r)
    first_end = r.done.to(torch.int8).argmax(0)
    for w in range(2):  # the contact count is the recorded flags' sum over the first episode
        torch.testing.assert_close(r.foot_contact_steps[w], r.contact[1 : int(first_end[w]) + 2, w].sum(0))
    assert bool(r.done.any(0).all())
    assert ep.outcome.tolist() == [OUTCOME_SUCCESS, OUTCOME_TIMEOUT]
    assert first_end.tolist() == [0, env.max_episode_length - 1]
    assert ep.time[0].item() == pytest.approx((first_end[0].item() + 1) * env.dt)  # the first success
    assert ep.time[1].item() == -1.0  # no success time for a failed episode
    assert ep.start_distance[0] < BAND[0] and ep.start_distance[1] > 0.9
    # a time-out ends outside the band; its final distance is the row it ended on
    assert ep.final_distance[1] == r.distance[first_end[1], 1] and ep.final_distance[1] > BAND[0]
    assert not bool(r.reached[:, 1].any())
    # the parts that touched the object in the episode's last 0.5 s: a front foot seen by the contact
    # flags is a foot there too (the same contact test), and a height comes with any contact
    from kernels.object_contacts import HEIGHT, PARTS

    assert r.end_contact.shape == r.onset_contact.shape == (2, len(PARTS) + 2)
    for w in range(2):
        last = r.contact[max(1, int(first_end[w]) + 2 - 25) : int(first_end[w]) + 2, w]
        assert bool(last.any()) <= bool(r.end_contact[w, PARTS.index("foot")] > 0)
        assert bool((r.end_contact[w, : len(PARTS)] > 0).any()) == bool(r.end_contact[w, HEIGHT] > 0)
    # the largest tilt: over the recorded states after the first episode's steps before its last one
    # (row i + 1 is the state after step i; the last step's state is the next episode's start)
    oq = env.object_qposadr + 3
    for w in range(2):
        q = r.qpos[1 : int(first_end[w]) + 1, w]
        cos = torch.cat([torch.ones(1), 1.0 - 2.0 * (q[:, oq + 1] ** 2 + q[:, oq + 2] ** 2)])
        expected = torch.rad2deg(torch.arccos(cos.min().clamp(-1.0, 1.0)))
        assert ep.max_tilt_deg[w].item() == pytest.approx(expected.item(), abs=1e-4)
    assert ep.max_tilt_deg[0].item() == 0.0 and ep.max_tilt_deg[1].item() > 0.0  # ended on step 0 / ran


def test_traces_hold_after_success_and_match_the_distances(policies, host_copies):
    from helom.eval.push_scenarios import make_env

    planner, controller = policies
    env = make_env(controller, 2, "cpu", 3)
    hold_s, seconds = 0.1, 0.3
    recs = run_push(env, planner, SCENARIOS, seconds, hold_after_success=hold_s, progress_bar=False)
    assert len(host_copies) == 1
    hold, steps = round(hold_s / env.dt), round(seconds / env.dt)
    on, far = recs
    assert on.success_step == 1 and on.end == "success"
    assert on.qpos.shape[0] == on.success_step + hold + 1  # the start, the success step, the hold
    assert far.success_step == -1 and far.end == "budget" and far.qpos.shape[0] == steps + 1
    for w, rec in enumerate(recs):
        # the recorded states agree with the env's success flag (evaluated after each step: rows 1..)
        inside = (rec.distance[1:] < BAND[0]) & (rec.yaw_error[1:] < BAND[1])
        assert (int(np.argmax(inside)) + 1 if inside.any() else -1) == rec.success_step
        assert rec.contact.shape == (rec.qpos.shape[0], 2) and not rec.contact[0].any()
        np.testing.assert_array_equal(rec.target, env.target.numpy()[w])  # no reset: the same target


def test_per_object_groups_count_every_episode():
    from helom.envs.planner import OUTCOME_SUCCESS, OUTCOME_TIMEOUT
    from helom.eval.push_episodes import FirstEpisodes
    from helom.eval.push_summaries import contact_summary, per_object
    from helom.objects import BOX, CYLINDER

    n = 6
    params = torch.zeros((n, 18))
    params[:, 3] = torch.tensor([5.0, 6.0, 9.0, 10.0, 14.0, 15.0])  # mass column
    params[:, -1] = torch.linspace(0.3, 1.0, n)  # surface friction column
    ok = torch.tensor([True, True, True, False, False, False])
    ep = FirstEpisodes(
        outcome=torch.where(ok, OUTCOME_SUCCESS, OUTCOME_TIMEOUT).to(torch.int32),
        time=torch.where(ok, 2.0, -1.0),
        disturbed=torch.zeros(n, dtype=torch.bool),
        start_distance=torch.linspace(1.0, 2.0, n),
        final_distance=torch.linspace(0.0, 1.0, n),
        final_yaw_error=torch.zeros(n),
        start_yaw_error=torch.zeros(n),
        object_type=torch.tensor([BOX, CYLINDER] * 3, dtype=torch.int32),
        object_params=params,
        object_size=torch.tensor([[0.4, 0.4, h] for h in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8)]),
        foot_contact_share=torch.tensor([[0.5, 0.1]] * 3 + [[0.0, 0.0]] * 2 + [[0.0, 0.2]]),
    )
    c = contact_summary(ep)
    assert c["share_pct_success"] == [50.0, 10.0] and c["share_pct_failure"] == [0.0, pytest.approx(6.67)]
    assert c["no_foot_contact_pct"] == pytest.approx(100 / 3) and c["feet"] == ["left front", "right front"]
    out = per_object(ep, primitive=True)
    assert {k: v["episodes"] for k, v in out["shape"].items()} == {"box": 3, "cylinder": 3}
    assert out["shape"]["box"]["success_rate"] == pytest.approx(200 / 3)
    mass = out["mass_kg"]
    assert [b["episodes"] for b in mass] == [2, 2, 2] and mass[0]["range"][0] == 5.0
    assert [b["success_rate"] for b in mass] == [100.0, 50.0, 0.0]  # the light objects succeed
    assert mass[0]["avg_time_s"] == 2.0 and mass[2]["avg_time_s"] is None
    assert sum(b["episodes"] for b in out["friction"]) == n
    assert [b["outcomes"] for b in out["height_m"]][2] == {"success": 0, "timeout": 2, "tilt": 0, "fall": 0}
    assert out["height_m"][0]["range"] == [pytest.approx(0.3), pytest.approx(0.4667, abs=1e-3)]
    assert per_object(ep, primitive=False)["shape"]["irregular"]["episodes"] == n


def test_end_contact_summary_per_outcome_and_at_the_tilt_onset():
    from helom.envs.planner import OUTCOME_SUCCESS, OUTCOME_TILT
    from helom.eval.push_episodes import FirstEpisodes
    from helom.eval.push_summaries import end_contact_summary
    from kernels.object_contacts import HEIGHT, NORMAL_Z, PARTS

    n, k = 4, len(PARTS)
    end = torch.zeros((n, k + 2))
    end[:2, PARTS.index("femur")], end[:2, HEIGHT], end[:2, NORMAL_Z] = 1.0, 0.4, 0.05  # two successes
    end[2:, PARTS.index("foot")], end[2:, HEIGHT], end[2:, NORMAL_Z] = 1.0, torch.tensor([0.16, 0.2]), 0.6
    onset = torch.zeros_like(end)
    onset[2, PARTS.index("tibia")], onset[2, HEIGHT], onset[2, NORMAL_Z] = 1.0, 0.1, 0.3  # one touched
    z = torch.zeros(n)
    ep = FirstEpisodes(
        outcome=torch.tensor([OUTCOME_SUCCESS] * 2 + [OUTCOME_TILT] * 2, dtype=torch.int32),
        time=z, disturbed=z.bool(), start_distance=z, final_distance=z, final_yaw_error=z,
        start_yaw_error=z, object_type=z.int(), object_params=torch.zeros((n, 18)),
        object_size=torch.zeros((n, 3)), foot_contact_share=torch.zeros((n, 2)),
        end_contact=end, onset_contact=onset, max_tilt_deg=torch.tensor([3.0, 12.0, 41.0, 45.0]),
    )  # fmt: skip
    out = end_contact_summary(ep)
    assert set(out) == {"success", "tilt"} and out["success"]["touching_pct"]["femur"] == 100.0
    assert out["success"]["max_height_m_median"] == pytest.approx(0.4) and "at_onset" not in out["success"]
    assert out["tilt"]["touching_pct"]["foot"] == 100.0 and out["tilt"][
        "max_normal_z_median"
    ] == pytest.approx(0.6)
    at = out["tilt"]["at_onset"]  # medians over the tilt episodes that touched the object then
    assert at["touching_pct"]["tibia"] == 50.0 and at["no_contact_pct"] == 50.0
    assert at["max_height_m_median"] == pytest.approx(0.1) and at["max_normal_z_median"] == pytest.approx(0.3)
    # how far the successes' objects tilted (3 and 12 deg); not for the tilts (>= 40 by definition)
    t = out["success"]["max_tilt"]
    assert t["median_deg"] == pytest.approx(7.5) and t["over_deg_pct"] == {"5": 50.0, "10": 50.0, "20": 0.0}
    assert t["p90_deg"] == pytest.approx(11.1) and "max_tilt" not in out["tilt"]


def test_evaluate_names_a_planner_whose_controller_is_not_here(tmp_path):
    # Without --controller each planner runs with the controller its sidecar names; a sidecar that
    # names none (or one not in this checkout) is an error naming the planner, before any episode runs.
    import json

    from helom.eval.push import evaluate
    from helom.figures.checkpoints import UntrainedPlanner

    torch.jit.script(UntrainedPlanner(seed=1)).save(str(tmp_path / "policy.pt"))
    info = {"policy": {"obs_dim": 81, "num_actions": 9, "inputs": {"history": ["batch", 1, 81]}}}
    info["env"] = {"controller": {"source": "assets/checkpoints/no_such_controller/export/policy.pt"}}
    (tmp_path / "policy.json").write_text(json.dumps(info))
    with pytest.raises(ValueError, match=r"policy.pt: its sidecar names no controller that is here"):
        evaluate({"helom": tmp_path / "policy.pt"}, None, episodes=1, device="cpu")


def test_evaluate_names_a_variant_in_helom_place_by_its_label(tmp_path, capsys):
    # A named variant evaluated through --policy keeps its name in Table I, the robustness rows and the
    # JSON, beside the paper's HeLoM numbers.
    from helom.eval.push import evaluate

    res = evaluate(
        {"helom": PLANNER}, CONTROLLER, episodes=2, device="cpu", episode_seconds=0.1, label="HeLoM + tilt"
    )
    row = res["table_i"]["helom"]
    assert row["method"] == "HeLoM + tilt" and row["paper_success_rate"] == 95.6
    assert res["config"]["label"] == "HeLoM + tilt" and row["episodes"] == 2
    out = capsys.readouterr().out
    assert "  HeLoM + tilt " in out and "\nHeLoM + tilt " in out  # the method line and the table row
    default = evaluate({"helom": PLANNER}, CONTROLLER, episodes=1, device="cpu", episode_seconds=0.1)
    assert default["table_i"]["helom"]["method"] == default["config"]["label"] == "HeLoM"


def test_timeout_goal_error_tells_near_misses_from_far_ones():
    from helom.envs.planner import OUTCOME_SUCCESS, OUTCOME_TIMEOUT
    from helom.eval.push_episodes import FirstEpisodes
    from helom.eval.push_summaries import timeout_goal_error
    from kernels.planner_termination import PlannerTerminationConfig

    band = PlannerTerminationConfig()  # 0.05 m, 5 deg
    n = 4
    z = torch.zeros(n)
    ep = FirstEpisodes(
        outcome=torch.tensor([OUTCOME_SUCCESS] + [OUTCOME_TIMEOUT] * 3, dtype=torch.int32),
        time=z, disturbed=z.bool(), start_distance=z + 1.0,
        final_distance=torch.tensor([0.01, 0.08, 0.5, 0.09]),
        final_yaw_error=torch.tensor([0.0, math.radians(6.0), math.radians(2.0), math.radians(12.0)]),
        start_yaw_error=z, object_type=z.int(), object_params=torch.zeros((n, 18)),
        object_size=torch.zeros((n, 3)), foot_contact_share=torch.zeros((n, 2)),
    )  # fmt: skip
    out = timeout_goal_error(ep, band)
    # only the time-outs: 0.08 m / 6 deg is within twice the band, 0.5 m and 12 deg are not
    assert out["episodes"] == 3 and out["near_miss_pct"] == pytest.approx(33.3)
    assert out["final_distance_m_median"] == pytest.approx(0.09)
    assert out["final_yaw_error_deg_median"] == pytest.approx(6.0)
    ep.outcome[:] = OUTCOME_SUCCESS
    assert timeout_goal_error(ep, band) is None


def test_sampled_actions_follow_the_checkpoint_noise_and_are_named(tmp_path):
    # --action-std-from: the planner's actions sampled around its mean with the training checkpoint's
    # std (a diagnostic of the mean action); the rows say so, a zero std gives the mean's own episodes
    import math

    from helom.eval.push import action_std_of, evaluate

    # a training checkpoint's layout (runner.save: alg.actor_critic holds the actor's state-independent
    # log-std); the committed planners' light checkpoints leave the tree when their runs finish
    light = tmp_path / "model_light.pt"
    log_std = torch.log(torch.linspace(0.1, 0.5, 9))
    torch.save({"alg": {"actor_critic": {"actor.log_std": log_std}}}, light)
    std = action_std_of(light, 9)
    assert std.shape == (9,) and torch.allclose(std, torch.linspace(0.1, 0.5, 9))
    with pytest.raises(ValueError, match="the planner 5 actions"):
        action_std_of(light, 5)
    torch.save(
        {"alg": {"actor_critic": {"actor.log_std": torch.full((9,), -math.inf)}}}, tmp_path / "zero.pt"
    )
    torch.save({"config": {}}, tmp_path / "none.pt")
    with pytest.raises(ValueError, match="none.pt: not a training checkpoint"):
        action_std_of(tmp_path / "none.pt", 9)
    kw = dict(episodes=2, device="cpu", episode_seconds=0.4)
    mean = evaluate({"helom": PLANNER}, CONTROLLER, **kw)
    zero = evaluate({"helom": PLANNER}, CONTROLLER, action_std_from=tmp_path / "zero.pt", **kw)
    row = zero["table_i"]["helom"]
    assert row["method"] == "HeLoM, sampled actions" and row["action_std"] == [0.0] * 9
    assert zero["config"]["action_std_from"] == str(tmp_path / "zero.pt")
    assert row["goal_error"] == mean["table_i"]["helom"]["goal_error"]
    sampled = evaluate({"helom": PLANNER}, CONTROLLER, action_std_from=light, **kw)
    assert sampled["table_i"]["helom"]["goal_error"] != mean["table_i"]["helom"]["goal_error"]
