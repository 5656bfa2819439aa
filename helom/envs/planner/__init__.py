"""The Planner task (paper III-A, III-C.2): push an object to a target pose by commanding the Controller.

One Planner step (50 Hz, dt = 0.02 s) on the locomotion core (helom.envs.locomotion) is

    a_p (9, normalized)  --planner_command-->  u_cmd, the Planner's command buffer
    core.observe(u_cmd)  -> o_t^c (69)  -> controller history (rows restart on a new episode)
    frozen controller    -> joint actions (18), torch inference mode
    core step            -> action mapping, 4 physics substeps
    robot fall, push success / tilt / timeout, Planner rewards, curriculum, resets, o_{t+1}^p, x_{t+1}^p

Everything but the controller network is Warp; on a GPU the whole step, network included, is
captured once into one CUDA graph (helom.sim.graph). Torch sees the buffers through views made
once. No host round trip happens in the step (the simulator's buffer check runs every
`overflow_check_every` steps, as in the Controller env).

Modules: `config` (PlannerEnvConfig, REWARD_GROUPS), `env` (PlannerEnv), `frozen_policy` (the
frozen Controller and its sidecar checks), `placement` (where an episode starts), `outcome` (each
step's success / done / time-out and the finished episodes' records), `disturb` (the Fig. 5
disturbance: evaluation hook and training preset), `stats` (logged statistics, checkpoint arrays);
object sampling is helom.objects.sampling, the command mapping, outcome and reward kernels are in
kernels/.

Action mapping (our choice, the paper only says the action is u_cmd within the Controller's
ranges): a_p is in normalized units, a_p = 0 is the default command (zero velocity, front feet at
their default base-frame positions) and a_p = +-1 are the bounds of III-C.1:

    u_raw = u_offset + u_scale * a_p     u_offset = default + (low + high) / 2, u_scale = (high - low) / 2
    u_cmd = clip(u_raw, default + low, default + high)

with (low, high) the offsets of `CommandConfig` (v_x +-0.5 m/s, v_y +-0.3 m/s, w_z +-1 rad/s, each
front foot +-0.25 / +-0.2 / +-0.2 m in x / y / z). Then the Controller's separation constraint
p_rf,y < p_lf,y - 0.15 is enforced by moving both y targets symmetrically about their midpoint to a
separation of 0.152 m (as the command sampler's fallback; with Daisy's default feet at y = +-0.219
the result stays inside the bounds). The rewards see u_raw (command units): r_action_limits is the
unclipped excess over the bounds, r_action_rate is |u_raw,t - u_raw,t-1|^2 (u_raw,0 = default).

Observations: "policy" = o_t^p (81, `kernels.planner_obs`), "critic" = [o_t^p, x_t^p] (81 + 20).
Rewards are (N, 3), one column per critic V_phi_i; the paper names the critics but not their
targets, so each critic learns the return of one group of the paper's reward table (REWARD_GROUPS):
foot-object interaction, goal-directed object motion, and regularization + terminal reward. The
terminal reward rides with the regularization terms rather than alone because a critic whose
reward is zero in every sample of a rollout (no success yet, early in training) gets pure value
noise as advantage, which the per-critic advantage normalization would scale up to unit std.

Episode: done on push success (< 0.05 m and < 5 deg) when `end_on_success`, object tilt > 40 deg,
the robot falling (base below 0.1 m or |g_xy| > 0.8, the Controller's thresholds) or 25 s. The
25 s time-out is bootstrapped by the learner (the time left is not observed). Success with
`end_on_success=False` ("hold", the training default, our choice): the episode goes on after the
first success until 25 s, tilt or a fall, and I_finish (weight 10 dt, the table's value) is paid at
every step inside the success band. With the table's terminal weight, ending the episode at the
first success would pay 0.2 once and forgo the ~0.08 per step the shaped terms pay near the
target (worth ~8 at gamma = 0.99), so the optimal policy would hover just outside the band; the
hold variant makes being in the band worth the most. The first success of an episode counts for
the curriculum and the logs; evaluation sets `end_on_success=True` (completion time = first entry).

Resets (all inside the captured step, Warp RNG; no host work):
- object: box or cylinder alternating per world and episode ((world + episode) % 2, so exactly 1:1
  when cylinder_fraction = 0.5, else Bernoulli), size / mass / friction / COM / ground friction from
  `ObjectRanges` (the paper's table), redrawn at every reset by `sample_primitive_object`, which
  writes the per-world mujoco_warp Model fields exactly as `helom.objects.object_batch_arrays`
  (tested against it) and the packed x_t^p parameters;
- target: displacement (dx, dy, dyaw) with dy and dyaw from the curriculum's current level (y in
  [-3, 3] m, yaw in [-pi, pi], 5 levels) and dx ~ U(-f x_max, f x_max), f = (y level + 1) / 5,
  x_max = `target_x_max` (1 m), all in the world frame; object position uniform over the positions
  for which object and target both lie in the workspace square (6 m side, less `workspace_margin`),
  object yaw U(-pi, pi); target = object + (dx, dy), target yaw = object yaw + dyaw;
- robot: yaw U(-pi, pi), placed so that the object is in front of it within reach: the object's
  near side (support-function bound along the robot's heading) is `reach_gap` = U(0.05, 0.30) m
  beyond the robot's front-most point (0.53 m ahead of the base origin at home, computed from the
  model), lateral offset U(-0.15, 0.15) m; home joint angles with the Controller's noise, Table IV
  randomization of the robot (the robot's bodies and geoms only: the object and the ground get
  their parameters from the object table instead).
`use_curriculum=False` draws every target from the full range (all levels at the top).
"""

from helom.envs.planner.config import (
    FRICTION_COMBINE,
    PLANNER_OBS_LAYOUT,
    REWARD_GROUPS,
    PlannerEnvConfig,
    friction_average,
    trained_controller,
    trained_friction_combine,
)
from helom.envs.planner.env import PlannerEnv
from helom.envs.planner.frozen_policy import FrozenController, FrozenPolicy
from kernels.planner_outcome import (
    OUTCOME_FALL,
    OUTCOME_NAMES,
    OUTCOME_SUCCESS,
    OUTCOME_TILT,
    OUTCOME_TIMEOUT,
)

__all__ = [
    "FRICTION_COMBINE",
    "OUTCOME_FALL",
    "OUTCOME_NAMES",
    "OUTCOME_SUCCESS",
    "OUTCOME_TILT",
    "OUTCOME_TIMEOUT",
    "PLANNER_OBS_LAYOUT",
    "REWARD_GROUPS",
    "FrozenController",
    "FrozenPolicy",
    "PlannerEnv",
    "PlannerEnvConfig",
    "friction_average",
    "trained_controller",
    "trained_friction_combine",
]
