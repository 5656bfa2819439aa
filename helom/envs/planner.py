"""The Planner task (paper III-A, III-C.2): push an object to a target pose by commanding the Controller.

One Planner step (50 Hz, dt = 0.02 s) is

    a_p (9, normalized)  --planner_command-->  u_cmd written into the Controller's command buffer
    inner.observe()      -> o_t^c (69)  -> controller history (rows restart on a new episode)
    frozen controller    -> joint actions (18), torch inference mode
    inner step kernels   -> action mapping, 4 physics substeps, Controller bookkeeping
    robot fall, push success / tilt / timeout, Planner rewards, curriculum, resets, o_{t+1}^p, x_{t+1}^p

Everything but the controller network is Warp; on a GPU the part before and the part after the
network are each captured once into a CUDA graph. Torch sees the buffers through views made once.
No host round trip happens in the step (the simulator's buffer check runs every
`overflow_check_every` steps, as in the Controller env).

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

from __future__ import annotations

import dataclasses
import json
import math
import tempfile
import warnings
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch
import warp as wp

from helom.envs import kernels as K
from helom.envs.controller import FRONT_FEET, ControllerEnv, ControllerEnvConfig
from helom.model.scene import OBJECT_CONAFFINITY, OBJECT_CONTYPE, SceneConfig, load_spec
from helom.objects import (
    IrregularObject,
    ObjectRanges,
    add_irregular_to_spec,
    apply_object_batch,
    object_batch_arrays,
    sample_object_params,
)
from helom.rl.history import ObservationHistory
from helom.sim.device import cuda_graphs_enabled
from kernels.commands import COMMAND_LAYOUT, P_LF_Y, P_RF_Y
from kernels.curriculum import PLANNER_TARGET_HI, PLANNER_TARGET_LO, Curriculum, CurriculumConfig
from kernels.domain_rand import DomainRandomizer
from kernels.geometry import yaw_quat
from kernels.math import free_quat, quat_yaw, wrap_to_pi
from kernels.planner_obs import (
    NOBJECT_PARAM,
    PlannerObs,
    PlannerPrivilegedObs,
    pack_object_params,
    planner_privileged_obs,
)
from kernels.planner_rewards import (
    PLANNER_REWARD_TERMS,
    PlannerReward,
    PlannerRewardConfig,
    PlannerTermination,
    PlannerTerminationConfig,
)
from kernels.rewards import Termination, TerminationConfig

wp.set_module_options({"enable_backward": False})

REWARD_GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("interaction", ("r_foot_obj", "r_foot_contact")),
    ("goal", ("r_obj_tar", "r_obj_dir", "r_obj_yaw", "r_obj_turn")),
    ("regularization_terminal", ("r_obj_tilt", "r_action_rate", "r_action_limits", "r_termination")),
)
"""Reward column k of the env = the weighted terms of group k (one critic each, module doc)."""

OUTCOME_SUCCESS = wp.constant(0)
OUTCOME_TIMEOUT = wp.constant(1)
OUTCOME_TILT = wp.constant(2)
OUTCOME_FALL = wp.constant(3)
OUTCOME_NAMES = ("success", "timeout", "tilt", "fall")
"""`last_outcome` codes of a finished episode (success = reached the band at least once)."""

PLANNER_OBS_LAYOUT = (
    ("p_object", 3),
    ("R_object", 3),
    ("p_object_cmd", 3),
    ("R_object_cmd", 3),
    ("controller_obs", 69),
)

_UNUSED_SIZE = 1e-3  # size of the unused object geom (helom.objects.batch default)
_NEVER = TerminationConfig(min_base_height=-1.0e9, max_gravity_xy=2.0, max_episode_steps=2**30)
"""Inner Controller terminations switched off: the Planner decides when an episode ends."""


@dataclass
class FrozenPolicy:
    """A policy with the exported signature forward(obs (N, D), history (N, H, D)) -> actions (N, A)."""

    module: Any
    """TorchScript or nn.Module on the env's device, in eval mode."""
    obs_dim: int
    num_actions: int
    history_length: int
    info: dict = field(default_factory=dict)
    """The JSON sidecar ({"policy": ..., "env": ...}) when there is one, else {}."""
    source: str = ""
    """Where it was loaded from (for logs and the Planner's sidecar)."""


@dataclass
class PlannerEnvConfig:
    num_envs: int = 64
    """Parallel environments (worlds)."""
    device: str = "cpu"
    """'cpu', 'cuda' or 'cuda:N'."""
    seed: int = 0
    """Seed of every Warp random stream (robot, object, target, curriculum)."""
    controller: ControllerEnvConfig = field(default_factory=ControllerEnvConfig)
    """The inner Controller task (its domain randomization, initial joint noise, action mapping).
    num_envs, device, seed, external_commands, termination, nconmax and njmax are set by PlannerEnv;
    action_scale / action_clip come from the controller's sidecar when it has them."""
    robot_fall: TerminationConfig = field(default_factory=lambda: TerminationConfig(max_episode_steps=2**30))
    """The robot has fallen (episode over, failure) below min_base_height or beyond max_gravity_xy
    (the Controller's thresholds); its time-out is unused (the Planner's 25 s applies)."""
    rewards: PlannerRewardConfig = field(default_factory=PlannerRewardConfig)
    """Planner reward table (weights, sigmas, ablation switches use_turn_reward / use_phase_weights)."""
    termination: PlannerTerminationConfig = field(default_factory=PlannerTerminationConfig)
    """Success band, tilt reset, 25 s episode."""
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    """Target curriculum: 5 levels of y displacement and yaw, EMA of success (seed set by the env)."""
    use_curriculum: bool = True
    """False: the paper's "w/o curriculum" ablation, every target from the full range."""
    objects: ObjectRanges = field(default_factory=ObjectRanges)
    """Object table ranges (defaults: the paper's), ground friction included."""
    friction_combine: str = "max"
    """How the object-ground contact's sliding friction follows from the two sampled coefficients:
    "max" (MuJoCo's rule for geoms of equal priority) or "average" (PhysX's default combine mode, so
    Isaac Gym's and the paper's): the object geoms get priority 1 and friction (mu_object + mu_ground)/2,
    which then also applies where the robot touches the object. The privileged observation keeps
    mu_object either way."""
    irregular_object: str | None = None
    """Folder of a cached irregular object (helom.objects.get_irregular): the scene's object is that
    mesh body instead of the box/cylinder; only its friction and the ground's are randomized."""
    end_on_success: bool = False
    """End the episode at the first success (evaluation); False: hold until 25 s (module doc)."""
    workspace_size: float = 6.0
    """Side of the square workspace centred at the origin (m) that holds the object and the target."""
    workspace_margin: float = 0.3
    """Object centres and targets stay this far inside the workspace edge (m)."""
    target_x_max: float = 1.0
    """Our choice: |dx| <= f * target_x_max (m), f = (y level + 1) / nlevel (1 without curriculum)."""
    reach_gap: tuple[float, float] = (0.05, 0.30)
    """Our choice: gap (m) between the robot's front-most point and the object's near side at reset."""
    reach_lateral: tuple[float, float] = (-0.15, 0.15)
    """Our choice: lateral offset (m) of the object centre from the robot's heading line at reset."""
    drop_height: float = 0.002
    """The object starts this far above the ground (m), so it never starts in penetration."""
    nconmax: int = 48
    """Contacts per world (robot feet and links, object on the ground, feet on the object)."""
    njmax: int = 256
    """Constraint rows per world."""
    overflow_check_every: int = 50
    """Check the simulator's contact/constraint buffers every N steps (one host sync)."""
    log_stats: bool = True
    """Return success/outcome/curriculum statistics in extras (a few device reductions per step)."""


# ------------------------------------------------------------------------------------------------
# Warp kernels (launched inside the captured step).


@wp.kernel
def planner_command(
    # Model:
    cmd_offset: wp.array[float],
    cmd_scale: wp.array[float],
    cmd_low: wp.array[float],
    cmd_high: wp.array[float],
    sep_left_col: int,
    sep_right_col: int,
    min_sep: float,
    # Data in:
    action_in: wp.array2d[float],
    # Data out:
    command_raw_out: wp.array2d[float],
    command_out: wp.array2d[float],
):
    """u_raw = offset + scale * a_p; u_cmd = clip(u_raw), foot separation enforced; launch (nworld,)."""
    worldid = wp.tid()
    for k in range(action_in.shape[1]):
        u = cmd_offset[k] + cmd_scale[k] * action_in[worldid, k]
        command_raw_out[worldid, k] = u
        command_out[worldid, k] = wp.clamp(u, cmd_low[k], cmd_high[k])
    if sep_left_col < 0:
        return
    yl = command_out[worldid, sep_left_col]
    yr = command_out[worldid, sep_right_col]
    if yr >= yl - min_sep:
        mid = 0.5 * (yl + yr)
        half = 0.5 * min_sep + 0.001
        command_out[worldid, sep_left_col] = mid + half
        command_out[worldid, sep_right_col] = mid - half


@wp.func
def object_contact_friction(mu: float, mu_ground: float, average: int) -> float:
    """Friction the object geoms carry: mu ("max": MuJoCo combines it with the ground's by max), or
    the object-ground contact's (mu + mu_ground) / 2 ("average", the geoms having priority)."""
    if average != 0:
        return 0.5 * (mu + mu_ground)
    return mu


@wp.kernel
def sample_primitive_object(
    # Model:
    seed: int,
    body_id: int,
    box_geom: int,
    cylinder_geom: int,
    ground_geom: int,
    dof_adr: int,
    length: wp.vec2,
    width: wp.vec2,
    height: wp.vec2,
    mass_range: wp.vec2,
    friction_range: wp.vec2,
    ground_friction_range: wp.vec2,
    friction_average: int,
    com_lo: wp.vec3,
    com_hi: wp.vec3,
    restitution_range: wp.vec2,
    cylinder_fraction: float,
    unused_size: float,
    world_subtree_base: float,
    # Data in:
    mask_in: wp.array[int],
    # Data out:
    rng_counter_out: wp.array[int],
    object_type_out: wp.array[int],
    object_size_out: wp.array[wp.vec3],
    object_params_out: wp.array2d[float],
    geom_size_out: wp.array2d[wp.vec3],
    geom_rbound_out: wp.array2d[float],
    geom_aabb_out: wp.array3d[wp.vec3],
    geom_friction_out: wp.array2d[wp.vec3],
    body_mass_out: wp.array2d[float],
    body_inertia_out: wp.array2d[wp.vec3],
    body_ipos_out: wp.array2d[wp.vec3],
    body_subtreemass_out: wp.array2d[float],
    body_invweight0_out: wp.array2d[wp.vec2],
    dof_invweight0_out: wp.array2d[float],
):
    """New box/cylinder in the masked worlds: per-world Model fields as `object_batch_arrays`; (nworld,).

    Sizes are full extents (a cylinder keeps the width as its diameter), inertia is the uniform
    solid's about the (shifted) COM, derived fields (rbound, aabb, subtree mass, invweight0) in
    closed form; object_params_out gets the packed x_t^p row (OBJECT_PARAM_LAYOUT).
    """
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    episode = rng_counter_out[worldid]
    rng = wp.rand_init(seed, worldid + episode * mask_in.shape[0])
    rng_counter_out[worldid] = episode + 1
    # Exactly 1:1 at fraction 0.5: alternate per world and episode; otherwise a Bernoulli draw.
    u_type = wp.randf(rng)
    if cylinder_fraction == 0.5:
        u_type = 0.25 + 0.5 * float((worldid + episode) % 2)
    is_cyl = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if u_type < cylinder_fraction:
        is_cyl = 1
    sx = wp.randf(rng, length[0], length[1])
    sy = wp.randf(rng, width[0], width[1])
    sz = wp.randf(rng, height[0], height[1])
    m = wp.randf(rng, mass_range[0], mass_range[1])
    mu = wp.randf(rng, friction_range[0], friction_range[1])
    mu_ground = wp.randf(rng, ground_friction_range[0], ground_friction_range[1])
    com = wp.vec3(
        wp.randf(rng, com_lo[0], com_hi[0]),
        wp.randf(rng, com_lo[1], com_hi[1]),
        wp.randf(rng, com_lo[2], com_hi[2]),
    )
    e = wp.randf(rng, restitution_range[0], restitution_range[1])
    if is_cyl != 0:
        sx = sy
    size = wp.vec3(sx, sy, sz)
    half = 0.5 * size
    r = half[1]
    hh = half[2]
    inertia = wp.vec3(0.0)
    u = unused_size
    box_size = wp.vec3(u, u, u)
    cyl_size = wp.vec3(u, u, 0.0)
    if is_cyl != 0:
        ixy = m * (3.0 * r * r + sz * sz) / 12.0
        inertia = wp.vec3(ixy, ixy, 0.5 * m * r * r)
        cyl_size = wp.vec3(r, hh, 0.0)
    else:
        inertia = (m / 12.0) * wp.vec3(sy * sy + sz * sz, sx * sx + sz * sz, sx * sx + sy * sy)
        box_size = half
    object_type_out[worldid] = is_cyl
    object_size_out[worldid] = size

    geom_size_out[worldid, box_geom] = box_size
    geom_size_out[worldid, cylinder_geom] = cyl_size
    cyl_half = wp.vec3(cyl_size[0], cyl_size[0], cyl_size[1])
    geom_aabb_out[worldid, box_geom, 0] = wp.vec3(0.0)
    geom_aabb_out[worldid, box_geom, 1] = box_size
    geom_aabb_out[worldid, cylinder_geom, 0] = wp.vec3(0.0)
    geom_aabb_out[worldid, cylinder_geom, 1] = cyl_half
    geom_rbound_out[worldid, box_geom] = wp.length(box_size)
    geom_rbound_out[worldid, cylinder_geom] = wp.sqrt(cyl_size[0] * cyl_size[0] + cyl_size[1] * cyl_size[1])

    mu_contact = object_contact_friction(mu, mu_ground, friction_average)
    for g in range(3):
        gid = box_geom
        val = mu_contact
        if g == 1:
            gid = cylinder_geom
        elif g == 2:
            gid = ground_geom
            val = mu_ground
        f = geom_friction_out[worldid, gid]
        geom_friction_out[worldid, gid] = wp.vec3(val, f[1], f[2])

    body_mass_out[worldid, body_id] = m
    body_inertia_out[worldid, body_id] = inertia
    body_ipos_out[worldid, body_id] = com
    body_subtreemass_out[worldid, body_id] = m
    body_subtreemass_out[worldid, 0] = world_subtree_base + m
    inv_i = wp.vec3(1.0 / inertia[0], 1.0 / inertia[1], 1.0 / inertia[2])
    inv_rot = (inv_i[0] + inv_i[1] + inv_i[2]) / 3.0
    body_invweight0_out[worldid, body_id] = wp.vec2(1.0 / m, inv_rot)
    c0 = com[0] * com[0]
    c1 = com[1] * com[1]
    c2 = com[2] * com[2]
    trans = 1.0 / m + (inv_i[0] * (c1 + c2) + inv_i[1] * (c0 + c2) + inv_i[2] * (c0 + c1)) / 3.0
    for i in range(3):
        dof_invweight0_out[worldid, dof_adr + i] = trans
        dof_invweight0_out[worldid, dof_adr + 3 + i] = inv_rot

    # packed x_t^p parameters: dims (3), mass, com (3), inertia (row-major 3x3), restitution, friction
    for i in range(3):
        object_params_out[worldid, i] = size[i]
        object_params_out[worldid, 4 + i] = com[i]
    object_params_out[worldid, 3] = m
    for i in range(9):
        object_params_out[worldid, 7 + i] = 0.0
    object_params_out[worldid, 7] = inertia[0]
    object_params_out[worldid, 11] = inertia[1]
    object_params_out[worldid, 15] = inertia[2]
    object_params_out[worldid, 16] = e
    object_params_out[worldid, 17] = mu


@wp.kernel
def sample_object_friction(
    # Model:
    seed: int,
    object_geom: wp.array[int],
    ground_geom: int,
    friction_range: wp.vec2,
    ground_friction_range: wp.vec2,
    friction_average: int,
    # Data in:
    mask_in: wp.array[int],
    # Data out:
    rng_counter_out: wp.array[int],
    object_params_out: wp.array2d[float],
    geom_friction_out: wp.array2d[wp.vec3],
):
    """Object (all its geoms) and ground friction in the masked worlds (irregular objects); (nworld,)."""
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    rng = wp.rand_init(seed, worldid + rng_counter_out[worldid] * mask_in.shape[0])
    rng_counter_out[worldid] = rng_counter_out[worldid] + 1
    mu = wp.randf(rng, friction_range[0], friction_range[1])
    mu_ground = wp.randf(rng, ground_friction_range[0], ground_friction_range[1])
    mu_contact = object_contact_friction(mu, mu_ground, friction_average)
    for i in range(object_geom.shape[0]):
        g = object_geom[i]
        f = geom_friction_out[worldid, g]
        geom_friction_out[worldid, g] = wp.vec3(mu_contact, f[1], f[2])
    f = geom_friction_out[worldid, ground_geom]
    geom_friction_out[worldid, ground_geom] = wp.vec3(mu_ground, f[1], f[2])
    object_params_out[worldid, object_params_out.shape[1] - 1] = mu


@wp.func
def _support_extent(is_cyl: int, half: wp.vec3, object_yaw: float, u: wp.vec2) -> float:
    """Half extent of the upright object along the horizontal unit vector u (support function)."""
    if is_cyl != 0:
        return half[1]
    ex = wp.vec2(wp.cos(object_yaw), wp.sin(object_yaw))
    ey = wp.vec2(-ex[1], ex[0])
    return wp.abs(wp.dot(u, ex)) * half[0] + wp.abs(wp.dot(u, ey)) * half[1]


@wp.kernel
def place_episode(
    # Model:
    seed: int,
    base_qposadr: int,
    object_qposadr: int,
    nlevel: int,
    workspace: float,
    target_x_max: float,
    front_reach: float,
    gap: wp.vec2,
    lateral: wp.vec2,
    drop_height: float,
    cmd_default: wp.array[float],
    # Data in:
    mask_in: wp.array[int],
    curriculum_target_in: wp.array2d[float],
    curriculum_level_in: wp.array2d[int],
    object_type_in: wp.array[int],
    object_size_in: wp.array[wp.vec3],
    # Data out:
    rng_counter_out: wp.array[int],
    qpos_out: wp.array2d[float],
    target_out: wp.array2d[float],
    command_out: wp.array2d[float],
    command_raw_out: wp.array2d[float],
    last_command_raw_out: wp.array2d[float],
    episode_step_out: wp.array[int],
    reached_out: wp.array[int],
    success_time_out: wp.array[float],
    fresh_out: wp.array[int],
):
    """Object pose, target and robot base pose of a new episode (layout: module doc); launch (nworld,).

    Runs after the robot's own reset (home joints, zero velocities) and the object and curriculum
    draws; `workspace` is the half side available to object centres and targets.
    """
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    rng = wp.rand_init(seed, worldid + rng_counter_out[worldid] * mask_in.shape[0])
    rng_counter_out[worldid] = rng_counter_out[worldid] + 1

    f = float(curriculum_level_in[worldid, 0] + 1) / float(nlevel)
    dx = wp.randf(rng, -f * target_x_max, f * target_x_max)
    dy = curriculum_target_in[worldid, 0]
    dyaw = curriculum_target_in[worldid, 1]
    a = workspace
    ox = wp.randf(rng, wp.max(-a, -a - dx), wp.min(a, a - dx))
    oy = wp.randf(rng, wp.max(-a, -a - dy), wp.min(a, a - dy))
    oyaw = wp.randf(rng, -wp.pi, wp.pi)
    size = object_size_in[worldid]

    qo = yaw_quat(oyaw)
    qpos_out[worldid, object_qposadr + 0] = ox
    qpos_out[worldid, object_qposadr + 1] = oy
    qpos_out[worldid, object_qposadr + 2] = 0.5 * size[2] + drop_height
    for i in range(4):
        qpos_out[worldid, object_qposadr + 3 + i] = qo[i]
    target_out[worldid, 0] = ox + dx
    target_out[worldid, 1] = oy + dy
    target_out[worldid, 2] = wrap_to_pi(oyaw + dyaw)

    ryaw = wp.randf(rng, -wp.pi, wp.pi)
    fwd = wp.vec2(wp.cos(ryaw), wp.sin(ryaw))
    left = wp.vec2(-fwd[1], fwd[0])
    dist = front_reach + _support_extent(object_type_in[worldid], 0.5 * size, oyaw, fwd)
    dist = dist + wp.randf(rng, gap[0], gap[1])
    lat = wp.randf(rng, lateral[0], lateral[1])
    qb = yaw_quat(ryaw)
    qpos_out[worldid, base_qposadr + 0] = ox - dist * fwd[0] - lat * left[0]
    qpos_out[worldid, base_qposadr + 1] = oy - dist * fwd[1] - lat * left[1]
    for i in range(4):
        qpos_out[worldid, base_qposadr + 3 + i] = qb[i]

    for k in range(cmd_default.shape[0]):
        command_out[worldid, k] = cmd_default[k]
        command_raw_out[worldid, k] = cmd_default[k]
        last_command_raw_out[worldid, k] = cmd_default[k]
    episode_step_out[worldid] = 0
    reached_out[worldid] = 0
    success_time_out[worldid] = -1.0
    fresh_out[worldid] = 1


@wp.kernel
def clear_controller_rows(
    # Data in:
    mask_in: wp.array[int],
    # Data out:
    episode_step_out: wp.array[int],
    last_action_out: wp.array2d[float],
):
    """The inner Controller's step counter and previous action restart in the masked worlds; (nworld,)."""
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    episode_step_out[worldid] = 0
    for i in range(last_action_out.shape[1]):
        last_action_out[worldid, i] = 0.0


@wp.kernel
def planner_outcome(
    # Model:
    max_episode_steps: int,
    dt: float,
    end_on_success_in: wp.array[int],
    # Data in:
    episode_step_in: wp.array[int],
    fall_in: wp.array[int],
    success_in: wp.array[int],
    tilt_in: wp.array[int],
    # Data out:
    step_success_out: wp.array[int],
    reached_out: wp.array[int],
    success_time_out: wp.array[float],
    done_out: wp.array[int],
    time_out_out: wp.array[int],
    success2d_out: wp.array2d[float],
):
    """Robot fall + push success/tilt/time -> done, time-out and the episode success; launch (nworld,).

    step_success = in the band this step and the robot standing (feeds r_termination);
    reached / success_time = first success of the episode; done = tilt | fall | 25 s | (success
    if end_on_success); time_out (bootstrap) = the 25 s limit alone ended the episode;
    success2d[w, :] = reached (the curriculum's per-dimension success).
    """
    worldid = wp.tid()
    step = episode_step_in[worldid]
    fell = fall_in[worldid]
    tilt = tilt_in[worldid]
    ok = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if success_in[worldid] != 0 and fell == 0:
        ok = 1
    step_success_out[worldid] = ok
    if ok != 0 and reached_out[worldid] == 0:
        reached_out[worldid] = 1
        success_time_out[worldid] = float(step) * dt
    end_ok = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if ok != 0 and end_on_success_in[0] != 0:
        end_ok = 1
    limit = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if step >= max_episode_steps:
        limit = 1
    done = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if fell != 0 or tilt != 0 or limit != 0 or end_ok != 0:
        done = 1
    timeout = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if limit != 0 and fell == 0 and tilt == 0 and end_ok == 0:
        timeout = 1
    done_out[worldid] = done
    time_out_out[worldid] = timeout
    s = float(reached_out[worldid])
    for d in range(success2d_out.shape[1]):
        success2d_out[worldid, d] = s


@wp.kernel
def group_rewards(
    # Model:
    weight: wp.array[float],
    term_dt: wp.array[float],
    term_group: wp.array[int],
    # Data in:
    terms_in: wp.array2d[float],
    # Data out:
    reward_out: wp.array2d[float],
):
    """reward[w, g] = sum over the terms k of group g of weight_k dt_k term_k; launch (nworld,)."""
    worldid = wp.tid()
    for g in range(reward_out.shape[1]):
        reward_out[worldid, g] = 0.0
    for k in range(terms_in.shape[1]):
        g = term_group[k]
        if g >= 0:
            reward_out[worldid, g] = reward_out[worldid, g] + weight[k] * term_dt[k] * terms_in[worldid, k]


@wp.kernel
def finish_planner_episodes(
    # Data in:
    done_in: wp.array[int],
    reached_in: wp.array[int],
    success_time_in: wp.array[float],
    fall_in: wp.array[int],
    tilt_in: wp.array[int],
    episode_step_in: wp.array[int],
    episode_sum_in: wp.array2d[float],
    # Data out:
    last_valid_out: wp.array[float],
    last_outcome_out: wp.array[int],
    last_time_out: wp.array[float],
    last_length_out: wp.array[int],
    last_sum_out: wp.array2d[float],
):
    """Keeps the result of each world's last finished episode (for logs and evaluation); launch (nworld,)."""
    worldid = wp.tid()
    if done_in[worldid] == 0:
        return
    outcome = OUTCOME_TIMEOUT
    if reached_in[worldid] != 0:
        outcome = OUTCOME_SUCCESS
    elif fall_in[worldid] != 0:
        outcome = OUTCOME_FALL
    elif tilt_in[worldid] != 0:
        outcome = OUTCOME_TILT
    last_valid_out[worldid] = 1.0
    last_outcome_out[worldid] = outcome
    last_time_out[worldid] = success_time_in[worldid]
    last_length_out[worldid] = episode_step_in[worldid]
    for k in range(episode_sum_in.shape[1]):
        last_sum_out[worldid, k] = episode_sum_in[worldid, k]


@wp.kernel
def zero_masked_rows(
    # Data in:
    mask_in: wp.array[int],
    # Data out:
    rows_out: wp.array2d[float],
):
    """rows[w, :] = 0 where mask != 0 (e.g. stale contact flags of reset worlds); launch (nworld, ncol)."""
    worldid, i = wp.tid()
    if mask_in[worldid] != 0:
        rows_out[worldid, i] = 0.0


@wp.kernel
def concat_rows(
    # Data in:
    a_in: wp.array2d[float],
    b_in: wp.array2d[float],
    # Data out:
    out: wp.array2d[float],
):
    """out[w] = [a[w], b[w]]; launch (nworld, na + nb)."""
    worldid, i = wp.tid()
    na = a_in.shape[1]
    if i < na:
        out[worldid, i] = a_in[worldid, i]
    else:
        out[worldid, i] = b_in[worldid, i - na]


@wp.func
def _quat_mul(a: wp.quat, b: wp.quat) -> wp.quat:
    """Hamilton product of (w, x, y, z) quaternions."""
    return wp.quat(
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    )


@wp.kernel
def disturb_object_midway(
    # Model:
    seed: int,
    object_qposadr: int,
    object_dofadr: int,
    fraction: float,
    latest_step: int,
    shift: wp.vec2,
    turn: wp.vec2,
    # Data in:
    target_in: wp.array2d[float],
    d_task_in: wp.array[float],
    episode_step_in: wp.array[int],
    # Data out:
    disturbed_out: wp.array[int],
    qpos_out: wp.array2d[float],
    qvel_out: wp.array2d[float],
):
    """Paper Fig. 5 disturbance, once per world (disturbed == 0): launch (nworld,).

    Fires when the object has covered (1 - fraction) of its start distance to the target, or at
    `latest_step`: the object jumps sideways (perpendicular to object -> target, random side) by
    U(shift) m and turns by +-U(turn) rad about world z, and stops.
    """
    worldid = wp.tid()
    if disturbed_out[worldid] != 0 or episode_step_in[worldid] < 1:
        return
    a = object_qposadr
    delta = wp.vec2(
        target_in[worldid, 0] - qpos_out[worldid, a], target_in[worldid, 1] - qpos_out[worldid, a + 1]
    )
    d = wp.length(delta)
    if d > fraction * d_task_in[worldid] and episode_step_in[worldid] < latest_step:
        return
    rng = wp.rand_init(seed, worldid)
    side = float(1.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if wp.randf(rng) < 0.5:
        side = -1.0
    sign = float(1.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if wp.randf(rng) < 0.5:
        sign = -1.0
    mag = wp.randf(rng, shift[0], shift[1])
    dyaw = sign * wp.randf(rng, turn[0], turn[1])
    n = wp.vec2(1.0, 0.0)
    if d > 1.0e-6:
        n = delta / d
    perp = wp.vec2(-n[1], n[0])
    qpos_out[worldid, a] = qpos_out[worldid, a] + side * mag * perp[0]
    qpos_out[worldid, a + 1] = qpos_out[worldid, a + 1] + side * mag * perp[1]
    q = _quat_mul(yaw_quat(dyaw), free_quat(qpos_out, worldid, a))
    for i in range(4):
        qpos_out[worldid, a + 3 + i] = q[i]
    for i in range(6):
        qvel_out[worldid, object_dofadr + i] = 0.0
    disturbed_out[worldid] = 1


@wp.kernel
def object_yaw_kernel(
    # Model:
    object_qposadr: int,
    # Data in:
    qpos_in: wp.array2d[float],
    # Data out:
    yaw_out: wp.array[float],
):
    """World yaw of the object (for tests and evaluation); launch (nworld,)."""
    worldid = wp.tid()
    yaw_out[worldid] = quat_yaw(free_quat(qpos_in, worldid, object_qposadr))


# ------------------------------------------------------------------------------------------------
# The environment.


class PlannerEnv:
    """Batched Planner task implementing helom.rl.env.VecEnv (module doc)."""

    def __init__(self, cfg: PlannerEnvConfig, controller: FrozenPolicy):
        self.cfg = cfg
        self.controller = controller
        n = int(cfg.num_envs)
        seed = int(cfg.seed)
        if abs(cfg.rewards.dt - cfg.termination.dt) > 1e-12:
            raise ValueError(
                f"PlannerEnvConfig: rewards.dt {cfg.rewards.dt} != termination.dt {cfg.termination.dt}"
            )
        self.primitive = cfg.irregular_object is None
        self.irregular: IrregularObject | None = None
        ccfg = replace(
            cfg.controller,
            num_envs=n,
            device=cfg.device,
            seed=seed,
            external_commands=True,
            termination=_NEVER,
            nconmax=cfg.nconmax,
            njmax=cfg.njmax,
        )
        ccfg = _controller_config_from_sidecar(ccfg, controller)
        with tempfile.TemporaryDirectory(prefix="helom_scene_") as tmp:
            self.inner = ControllerEnv(ccfg, self._scene(Path(tmp)))
        inner, sim = self.inner, self.inner.sim
        _check_controller(controller, inner)
        mjm, dev = sim.mjm, sim.device
        self.num_envs = n
        self.num_actions = len(COMMAND_LAYOUT)
        self.device = inner.device
        self.dt = inner.dt
        if abs(self.dt - cfg.termination.dt) > 1e-9:
            raise ValueError(
                f"PlannerEnvConfig.termination.dt {cfg.termination.dt} differs from the control period "
                f"{self.dt} of the simulator"
            )
        self.max_episode_length = cfg.termination.max_episode_steps

        obj = mujoco.mjtObj
        self.object_body = sim.name2id(obj.mjOBJ_BODY, "object")
        jnt = int(mjm.body_jntadr[self.object_body])
        if mjm.body_jntnum[self.object_body] != 1 or mjm.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError("PlannerEnv: the scene's body 'object' needs exactly one free joint")
        self.object_qposadr, self.object_dofadr = int(mjm.jnt_qposadr[jnt]), int(mjm.jnt_dofadr[jnt])
        self.object_geoms = np.nonzero(mjm.geom_bodyid == self.object_body)[0].astype(np.int32)
        self.ground_geom = sim.name2id(obj.mjOBJ_GEOM, "ground")
        self._friction_average = _friction_average(cfg.friction_combine)
        if self._friction_average:  # the object's friction (the combined value) wins in its contacts
            priority = sim.m.geom_priority.numpy()
            priority[self.object_geoms] = 1
            sim.m.geom_priority.assign(priority)
        base = sim.name2id(obj.mjOBJ_BODY, "base")
        foot_sites = [sim.name2id(obj.mjOBJ_SITE, f) for f in FRONT_FEET]
        foot_geoms = [sim.name2id(obj.mjOBJ_GEOM, f) for f in FRONT_FEET]
        self.front_reach = _front_reach(mjm, sim.home_key, inner.joint_qposadr, inner.actuator_id)

        # Table IV randomization of the robot only (the inner env's default lists every geom and body,
        # which would overwrite the object's and the ground's parameters at each robot reset).
        robot_bodies = np.nonzero(mjm.body_rootid == base)[0].astype(np.int32)
        robot_geoms = np.nonzero(np.isin(mjm.geom_bodyid, robot_bodies))[0].astype(np.int32)
        if self.primitive:
            self.box_geom = sim.name2id(obj.mjOBJ_GEOM, "object_box")
            self.cylinder_geom = sim.name2id(obj.mjOBJ_GEOM, "object_cylinder")
            # Makes every object field per-world (before any step or graph capture); the rows are
            # redrawn by `sample_primitive_object` at every reset.
            params = sample_object_params(n, seed=seed, ranges=cfg.objects)
            apply_object_batch(
                sim.m,
                object_batch_arrays(
                    params,
                    mjm,
                    self.object_body,
                    self.box_geom,
                    self.cylinder_geom,
                    self.ground_geom,
                    friction_average=bool(self._friction_average),
                ),
            )
            self.world_subtree_base = float(mjm.body_subtreemass[0] - mjm.body_mass[self.object_body])
        inner.randomizer = DomainRandomizer(
            sim.m,
            n,
            inner.cfg.randomization,
            com_bodyid=base,
            geom_id=robot_geoms,
            body_id=robot_bodies,
            device=dev,
        )

        low, high = inner.cfg.commands.low_high()
        default = np.concatenate([np.zeros(3, np.float32), inner.default_foot_pos[:2].reshape(6)])
        self.command_default = default.astype(np.float32)
        self.command_low = (default + low).astype(np.float32)
        self.command_high = (default + high).astype(np.float32)
        self.command_offset = (default + 0.5 * (low + high)).astype(np.float32)
        self.command_scale = (0.5 * (high - low)).astype(np.float32)
        self.min_foot_sep = float(inner.cfg.commands.min_foot_sep_y)

        with wp.ScopedDevice(dev):
            self.action_in = wp.zeros((n, self.num_actions), dtype=float)
            self.command_raw = wp.zeros((n, self.num_actions), dtype=float)
            self.last_command_raw = wp.zeros((n, self.num_actions), dtype=float)
            self.cmd_default_wp = wp.array(self.command_default, dtype=float)
            self.cmd_offset_wp = wp.array(self.command_offset, dtype=float)
            self.cmd_scale_wp = wp.array(self.command_scale, dtype=float)
            self.cmd_low_wp = wp.array(self.command_low, dtype=float)
            self.cmd_high_wp = wp.array(self.command_high, dtype=float)
            self.target = wp.zeros((n, 3), dtype=float)
            self.episode_step = wp.zeros(n, dtype=int)
            self.reached = wp.zeros(n, dtype=int)
            self.success_time = wp.full(n, -1.0, dtype=float)
            self.step_success = wp.zeros(n, dtype=int)
            self.done = wp.zeros(n, dtype=int)
            self.time_out = wp.zeros(n, dtype=int)
            self.success2d = wp.zeros((n, 2), dtype=float)
            self.fresh = wp.ones(n, dtype=int)
            self.end_on_success_flag = wp.array([int(cfg.end_on_success)], dtype=int)
            self.object_rng = wp.zeros(n, dtype=int)
            self.place_rng = wp.zeros(n, dtype=int)
            self.object_type = wp.zeros(n, dtype=int)
            self.object_size = wp.zeros(n, dtype=wp.vec3)
            self.object_params = wp.zeros((n, NOBJECT_PARAM), dtype=float)
            self.rewards = wp.zeros((n, len(REWARD_GROUPS)), dtype=float)
            self.last_valid = wp.zeros(n, dtype=float)
            self.last_outcome = wp.zeros(n, dtype=int)
            self.last_time = wp.full(n, -1.0, dtype=float)
            self.last_length = wp.zeros(n, dtype=int)
            self.last_sum = wp.zeros((n, len(PLANNER_REWARD_TERMS)), dtype=float)
            self.disturbed = wp.zeros(n, dtype=int)
            self._object_yaw = wp.zeros(n, dtype=float)
            group = np.full(len(PLANNER_REWARD_TERMS), -1, np.int32)
            for g, (_, names) in enumerate(REWARD_GROUPS):
                for name in names:
                    group[PLANNER_REWARD_TERMS.index(name)] = g
            if (group < 0).any():
                missing = [PLANNER_REWARD_TERMS[k] for k in np.nonzero(group < 0)[0]]
                raise ValueError(f"helom/envs/planner.py REWARD_GROUPS: terms {missing} belong to no group")
            self.term_group = wp.array(group, dtype=int)
            self.object_geoms_wp = wp.array(self.object_geoms, dtype=int)
        if not self.primitive:
            self._init_irregular_params()

        self.robot_fall = Termination(n, cfg.robot_fall, base_qposadr=inner.base_qposadr, device=dev)
        self.termination = PlannerTermination(
            n, cfg.termination, object_qposadr=self.object_qposadr, device=dev
        )
        self.reward = PlannerReward(
            n,
            cfg.rewards,
            object_qposadr=self.object_qposadr,
            object_dofadr=self.object_dofadr,
            foot_siteid=foot_sites,
            object_geomid=self.object_geoms,
            action_low=self.command_low,
            action_high=self.command_high,
            device=dev,
        )
        self.obs = PlannerObs(
            n,
            base_qposadr=inner.base_qposadr,
            object_qposadr=self.object_qposadr,
            ncontroller_obs=inner.obs.nobs,
            device=dev,
        )
        self.priv = PlannerPrivilegedObs(
            n, ngeom=mjm.ngeom, foot_geomid=foot_geoms, object_geomid=self.object_geoms, device=dev
        )
        ccur = replace(cfg.curriculum, seed=seed * 7919 + 11)
        self.curriculum = Curriculum(
            n, ccur, range_lo=np.array(PLANNER_TARGET_LO), range_hi=np.array(PLANNER_TARGET_HI), device=dev
        )
        if not cfg.use_curriculum:
            self.curriculum.level.fill_(ccur.nlevel - 1)
        self._seed_object = seed * 7919 + 12
        self._seed_place = seed * 7919 + 13
        with wp.ScopedDevice(dev):
            self.critic = wp.zeros((n, self.obs.nobs + self.priv.npriv), dtype=float)

        self.history = ObservationHistory(n, controller.history_length, inner.obs.nobs, self.device)
        t = wp.to_torch
        self.action_in_t = t(self.action_in)
        self.rewards_t = t(self.rewards)
        self.done_t = t(self.done)
        self.time_out_t = t(self.time_out)
        self.fresh_t = t(self.fresh)
        self.target_t = t(self.target)
        self.command_raw_t = t(self.command_raw)
        self.reached_t = t(self.reached)
        self.success_time_t = t(self.success_time)
        self.episode_step_t = t(self.episode_step)
        self.object_type_t = t(self.object_type)
        self.object_size_t = t(self.object_size)
        self.object_params_t = t(self.object_params)
        self.last_valid_t = t(self.last_valid)
        self.last_outcome_t = t(self.last_outcome)
        self.last_time_t = t(self.last_time)
        self.last_length_t = t(self.last_length)
        self.last_sum_t = t(self.last_sum)
        self.critic_t = t(self.critic)
        self.obs_dims = {"policy": self.obs.nobs, "critic": self.obs.nobs + self.priv.npriv}
        self.reward_names = [name for name, _ in REWARD_GROUPS]
        self._graphs: dict[str, Any] = {}
        self._use_graph = cuda_graphs_enabled(dev)
        self._steps = 0

    # ---- scene -------------------------------------------------------------------------------------
    def _scene(self, tmp: Path) -> SceneConfig:
        """Box/cylinder scene, or Daisy + the irregular mesh body named 'object' (written to `tmp`)."""
        if self.primitive:
            return SceneConfig(with_object=True)
        folder = Path(self.cfg.irregular_object)
        manifest = folder / "manifest.json"
        if not manifest.is_file():
            raise FileNotFoundError(
                f"PlannerEnvConfig.irregular_object: {manifest} not found (a helom.objects cache folder)"
            )
        self.irregular = IrregularObject(folder, json.loads(manifest.read_text()))
        base = SceneConfig(with_object=False)
        spec = load_spec(base.robot_xml)
        size = self.irregular.size
        add_irregular_to_spec(
            spec,
            self.irregular,
            name="object",
            pos=(3.0, 0.0, 0.5 * float(size[2])),
            contype=OBJECT_CONTYPE,
            conaffinity=OBJECT_CONAFFINITY,
        )
        xml = tmp / "daisy_irregular.xml"
        xml.write_text(spec.to_xml())
        return replace(base, robot_xml=xml)

    def _init_irregular_params(self) -> None:
        obj = self.irregular
        n = self.num_envs
        size = np.tile(np.asarray(obj.size, np.float32), (n, 1))
        packed = pack_object_params(
            size,
            np.full(n, obj.mass),
            np.tile(obj.com, (n, 1)),
            np.tile(obj.inertia, (n, 1, 1)),
            np.zeros(n),
            np.full(n, self.cfg.objects.friction[0]),
        )
        self.object_params.assign(packed)
        self.object_size.assign(size)
        self.object_type.zero_()  # placement treats the mesh as its bounding box

    # ---- VecEnv ------------------------------------------------------------------------------------
    def reset(self) -> dict[str, torch.Tensor]:
        """New episodes in every world."""
        with wp.ScopedDevice(self.inner.sim.device):
            self.done.fill_(1)
            self._reset_masked(self.done)
            self._observe()
            self.done.zero_()
        return self._obs_dict()

    def step(self, actions: torch.Tensor):
        self.action_in_t.copy_(actions)
        self._run("pre", self._pre_kernels)
        with torch.inference_mode():
            obs_c = self.inner.obs.obs_torch
            self.history.push(obs_c, self.fresh_t.bool())
            self.fresh_t.zero_()
            joint_actions = self.controller.module(obs_c, self.history.get())
            self.inner.action_in_t.copy_(joint_actions)
        self._run("post", self._post_kernels)
        self._steps += 1
        if self._steps % self.cfg.overflow_check_every == 0:
            self.inner.sim.check_overflow()
        extras: dict[str, Any] = {"time_outs": self.time_out_t.bool()}
        if self.cfg.log_stats:
            extras["episode"], extras["log"] = self._stats()
        return self._obs_dict(), self.rewards_t, self.done_t.bool(), extras

    def _run(self, name: str, fn) -> None:
        with wp.ScopedDevice(self.inner.sim.device):
            if not self._use_graph:
                fn()
                return
            graph = self._graphs.get(name)
            if graph is None:
                fn()  # compiles every kernel first; it is also this step's work (a capture only records)
                try:
                    with wp.ScopedCapture() as capture:
                        fn()
                except Exception as e:  # noqa: BLE001 - a failed capture must not cost a GPU run: go eager
                    self._use_graph = False
                    self._graphs.clear()
                    warnings.warn(
                        f"PlannerEnv: CUDA graph capture of the {name!r} step failed "
                        f"({type(e).__name__}: {e}); running without CUDA graphs "
                        "(slower; HELOM_CUDA_GRAPH=0 skips the attempt)",
                        RuntimeWarning,
                        stacklevel=3,
                    )
                    return
                self._graphs[name] = capture.graph
            else:
                wp.capture_launch(graph)

    # ---- the step, as Warp launches only (captured on the GPU) ---------------------------------------
    def _pre_kernels(self) -> None:
        inner = self.inner
        wp.launch(
            planner_command,
            dim=self.num_envs,
            inputs=[
                self.cmd_offset_wp,
                self.cmd_scale_wp,
                self.cmd_low_wp,
                self.cmd_high_wp,
                P_LF_Y,
                P_RF_Y,
                self.min_foot_sep,
                self.action_in,
            ],
            outputs=[self.command_raw, inner.commands.command],
        )
        inner._observe()

    def _post_kernels(self) -> None:
        inner, n = self.inner, self.num_envs
        d, m = inner.sim.d, inner.sim.m
        inner._step_kernels()
        wp.launch(K.episode_step_count, dim=n, outputs=[self.episode_step])
        self.robot_fall.compute(d.qpos, self.episode_step)
        self.termination.compute(d.qpos, self.target, self.episode_step)
        wp.launch(
            planner_outcome,
            dim=n,
            inputs=[
                self.cfg.termination.max_episode_steps,
                self.dt,
                self.end_on_success_flag,
                self.episode_step,
                self.robot_fall.done,
                self.termination.success,
                self.termination.tilt,
            ],
            outputs=[
                self.step_success,
                self.reached,
                self.success_time,
                self.done,
                self.time_out,
                self.success2d,
            ],
        )
        self.priv.compute_contact(d)
        self.reward.compute(m, d, self.target, self.command_raw, self.last_command_raw, self.step_success)
        wp.launch(
            group_rewards,
            dim=n,
            inputs=[self.reward.weight, self.reward.term_dt, self.term_group, self.reward.terms],
            outputs=[self.rewards],
        )
        wp.launch(
            K.copy_rows, dim=(n, self.num_actions), inputs=[self.command_raw], outputs=[self.last_command_raw]
        )
        wp.launch(
            finish_planner_episodes,
            dim=n,
            inputs=[
                self.done,
                self.reached,
                self.success_time,
                self.robot_fall.done,
                self.termination.tilt,
                self.episode_step,
                self.reward.episode_sum,
            ],
            outputs=[self.last_valid, self.last_outcome, self.last_time, self.last_length, self.last_sum],
        )
        if self.cfg.use_curriculum:
            self.curriculum.update(self.done, self.success2d)
        self._reset_masked(self.done)
        self._observe()

    def _reset_masked(self, mask: wp.array) -> None:
        inner, n, cfg = self.inner, self.num_envs, self.cfg
        sim = inner.sim
        inner._reset_worlds(mask)
        wp.launch(
            clear_controller_rows, dim=n, inputs=[mask], outputs=[inner.episode_step, inner.last_action]
        )
        self._sample_objects(mask)
        self.curriculum.sample(mask)
        half = 0.5 * cfg.workspace_size - cfg.workspace_margin
        wp.launch(
            place_episode,
            dim=n,
            inputs=[
                self._seed_place,
                inner.base_qposadr,
                self.object_qposadr,
                int(self.curriculum.cfg.nlevel),
                half,
                cfg.target_x_max,
                self.front_reach,
                wp.vec2(*cfg.reach_gap),
                wp.vec2(*cfg.reach_lateral),
                cfg.drop_height,
                self.cmd_default_wp,
                mask,
                self.curriculum.target,
                self.curriculum.target_level,
                self.object_type,
                self.object_size,
            ],
            outputs=[
                self.place_rng,
                sim.d.qpos,
                self.target,
                inner.commands.command,
                self.command_raw,
                self.last_command_raw,
                self.episode_step,
                self.reached,
                self.success_time,
                self.fresh,
            ],
        )
        self.reward.reset(mask, sim.d.qpos, self.target)
        wp.launch(zero_masked_rows, dim=(n, self.priv.nfoot), inputs=[mask], outputs=[self.priv.contact])

    def _sample_objects(self, mask: wp.array) -> None:
        m, r, n = self.inner.sim.m, self.cfg.objects, self.num_envs
        if not self.primitive:
            wp.launch(
                sample_object_friction,
                dim=n,
                inputs=[
                    self._seed_object,
                    self.object_geoms_wp,
                    self.ground_geom,
                    wp.vec2(*r.friction),
                    wp.vec2(*r.ground_friction),
                    self._friction_average,
                    mask,
                ],
                outputs=[self.object_rng, self.object_params, m.geom_friction],
            )
            return
        com_lo = wp.vec3(*(c[0] for c in r.com_offset))
        com_hi = wp.vec3(*(c[1] for c in r.com_offset))
        wp.launch(
            sample_primitive_object,
            dim=n,
            inputs=[
                self._seed_object,
                self.object_body,
                self.box_geom,
                self.cylinder_geom,
                self.ground_geom,
                self.object_dofadr,
                wp.vec2(*r.length),
                wp.vec2(*r.width),
                wp.vec2(*r.height),
                wp.vec2(*r.mass),
                wp.vec2(*r.friction),
                wp.vec2(*r.ground_friction),
                self._friction_average,
                com_lo,
                com_hi,
                wp.vec2(*r.restitution),
                float(r.cylinder_fraction),
                _UNUSED_SIZE,
                self.world_subtree_base,
                mask,
            ],
            outputs=[
                self.object_rng,
                self.object_type,
                self.object_size,
                self.object_params,
                m.geom_size,
                m.geom_rbound,
                m.geom_aabb,
                m.geom_friction,
                m.body_mass,
                m.body_inertia,
                m.body_ipos,
                m.body_subtreemass,
                m.body_invweight0,
                m.dof_invweight0,
            ],
        )

    def _observe(self) -> None:
        inner = self.inner
        inner._observe()
        wp.launch(
            planner_privileged_obs,
            dim=(self.num_envs, self.priv.npriv),
            inputs=[self.object_params, self.priv.contact],
            outputs=[self.priv.priv],
        )
        self.obs.compute(inner.sim.d.qpos, self.target, inner.obs.obs)
        wp.launch(
            concat_rows,
            dim=(self.num_envs, self.critic.shape[1]),
            inputs=[self.obs.obs, self.priv.priv],
            outputs=[self.critic],
        )

    def _obs_dict(self) -> dict[str, torch.Tensor]:
        return {"policy": self.obs.obs_torch, "critic": self.critic_t}

    def _stats(self) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        """Device-side statistics of each world's last finished episode (no host sync)."""
        valid = self.last_valid_t
        count = valid.sum().clamp(min=1.0)
        outcome = self.last_outcome_t
        log: dict[str, torch.Tensor] = {}
        for code, name in enumerate(OUTCOME_NAMES):
            log[f"{name}_rate"] = ((outcome == code).float() * valid).sum() / count
        ok = (outcome == OUTCOME_SUCCESS).float() * valid
        log["success_time_s"] = (self.last_time_t * ok).sum() / ok.sum().clamp(min=1.0)
        levels = self.curriculum.level_torch.float()
        log["curriculum_level_y"] = levels[:, 0].mean()
        log["curriculum_level_yaw"] = levels[:, 1].mean()
        seconds = (self.last_length_t.float() * self.dt).clamp(min=self.dt)[:, None]
        per_second = ((self.last_sum_t / seconds) * valid[:, None]).sum(0) / count
        episode = {name: per_second[k] for k, name in enumerate(PLANNER_REWARD_TERMS)}
        return episode, log

    # ---- evaluation helpers -------------------------------------------------------------------------
    def set_end_on_success(self, value: bool) -> None:
        """End episodes at the first success (evaluation) or hold (training); graph-safe."""
        self.end_on_success_flag.fill_(int(bool(value)))

    def disturb_midway(
        self,
        seed: int = 0,
        fraction: float = 0.6,
        latest_step: int = 400,
        shift: tuple[float, float] = (0.2, 0.4),
        turn: tuple[float, float] = (math.radians(20.0), math.radians(45.0)),
    ) -> None:
        """Apply the Fig. 5 disturbance (kernel `disturb_object_midway`) where not yet applied.

        Call after `step()`; clear `disturbed` (e.g. `env.disturbed.zero_()`) to arm it again.
        """
        d = self.inner.sim.d
        wp.launch(
            disturb_object_midway,
            dim=self.num_envs,
            inputs=[
                int(seed),
                self.object_qposadr,
                self.object_dofadr,
                float(fraction),
                int(latest_step),
                wp.vec2(*shift),
                wp.vec2(*turn),
                self.target,
                self.reward.d_task,
                self.episode_step,
            ],
            outputs=[self.disturbed, d.qpos, d.qvel],
            device=self.inner.sim.device,
        )

    def object_yaw(self) -> torch.Tensor:
        """(N,) world yaw of the objects (a fresh tensor)."""
        wp.launch(
            object_yaw_kernel,
            dim=self.num_envs,
            inputs=[self.object_qposadr, self.inner.sim.d.qpos],
            outputs=[self._object_yaw],
            device=self.inner.sim.device,
        )
        return wp.to_torch(self._object_yaw).clone()

    # ---- checkpoints, export --------------------------------------------------------------------------
    def _state_arrays(self) -> dict[str, wp.array]:
        c = self.curriculum
        out = {
            "target": self.target,
            "episode_step": self.episode_step,
            "reached": self.reached,
            "success_time": self.success_time,
            "fresh": self.fresh,
            "command_raw": self.command_raw,
            "last_command_raw": self.last_command_raw,
            "object_rng": self.object_rng,
            "place_rng": self.place_rng,
            "object_type": self.object_type,
            "object_size": self.object_size,
            "object_params": self.object_params,
            "reward_episode_sum": self.reward.episode_sum,
            "reward_d_task": self.reward.d_task,
            "contact": self.priv.contact,
            "curriculum_level": c.level,
            "curriculum_ema": c.ema,
            "curriculum_count": c.count,
            "curriculum_success_sum": c.success_sum,
            "curriculum_target": c.target,
            "curriculum_target_level": c.target_level,
            "curriculum_rng": c.rng_counter,
            "last_valid": self.last_valid,
            "last_outcome": self.last_outcome,
            "last_time": self.last_time,
            "last_length": self.last_length,
            "last_sum": self.last_sum,
            "end_on_success": self.end_on_success_flag,
        }
        if self.primitive:
            m = self.inner.sim.m
            for name in (
                "geom_size",
                "geom_rbound",
                "geom_aabb",
                "body_subtreemass",
                "body_invweight0",
                "dof_invweight0",
                "body_iquat",
            ):
                out["model." + name] = getattr(m, name)
        return out

    def state_dict(self) -> dict:
        state = {"inner." + k: v for k, v in self.inner.state_dict().items()}
        state.update({k: wp.to_torch(a).clone().cpu() for k, a in self._state_arrays().items()})
        state["history"] = self.history.state_dict()["buffer"].cpu()
        return state

    def load_state_dict(self, state: dict) -> None:
        self.inner.load_state_dict({k[6:]: v for k, v in state.items() if k.startswith("inner.")})
        for k, a in self._state_arrays().items():
            wp.to_torch(a).copy_(state[k])
        self.history.load_state_dict(
            {
                "buffer": state["history"],
                "history_length": self.history.history_length,
                "obs_dim": self.history.obs_dim,
            }
        )

    def config_dict(self) -> dict:
        out = asdict(self.cfg)
        out["controller_policy"] = self.controller.source
        out["reward_groups"] = {name: list(terms) for name, terms in REWARD_GROUPS}
        return out

    def export_info(self) -> dict:
        """Deployment facts of the Planner policy for its JSON sidecar."""
        tc = self.cfg.termination
        return {
            "obs_layout": [[name, size] for name, size in PLANNER_OBS_LAYOUT],
            "critic_obs": "[o_t^p (81), x_t^p (20)] (training only)",
            "action_layout": list(COMMAND_LAYOUT),
            "action_to_command": "u = clip(command_offset + command_scale * a, command_low, command_high); "
            "then if p_rf_y >= p_lf_y - min_foot_sep_y both move symmetrically about their "
            "midpoint to a separation of min_foot_sep_y + 2 mm",
            "command_offset": self.command_offset.tolist(),
            "command_scale": self.command_scale.tolist(),
            "command_low": self.command_low.tolist(),
            "command_high": self.command_high.tolist(),
            "min_foot_sep_y": self.min_foot_sep,
            "control_dt": self.dt,
            "target": "world (x*, y*, yaw*); o_t^p takes its pose in the base frame (kernels/planner_obs.py)",
            "success_dist": tc.success_dist,
            "success_yaw": tc.success_yaw,
            "episode_length_s": tc.episode_length_s,
            "friction_combine": self.cfg.friction_combine,
            "controller": {
                "source": self.controller.source,
                "history_length": self.controller.history_length,
                "env": self.controller.info.get("env", {}),
            },
            "reward_groups": [[name, list(terms)] for name, terms in REWARD_GROUPS],
        }


# ------------------------------------------------------------------------------------------------
# Helpers.


FRICTION_COMBINE = ("max", "average")


def trained_friction_combine(policy: FrozenPolicy) -> str:
    """The `friction_combine` a planner was trained with (its sidecar; "max" for planners exported
    before the option existed, and for the untrained stand-in): evaluate it under the same physics."""
    return str(policy.info.get("env", {}).get("friction_combine", "max"))


def _friction_average(combine: str) -> int:
    if combine not in FRICTION_COMBINE:
        raise ValueError(
            f"PlannerEnvConfig.friction_combine: {combine!r}, expected one of {FRICTION_COMBINE}"
        )
    return int(combine == "average")


def _front_reach(
    mjm: mujoco.MjModel, home_key: int, joint_qposadr: np.ndarray, actuator_id: np.ndarray
) -> float:
    """Base-frame x of the robot's front-most collision surface at home (joints at their targets)."""
    d = mujoco.MjData(mjm)
    mujoco.mj_resetDataKeyframe(mjm, d, home_key)
    d.qpos[joint_qposadr] = mjm.key_ctrl[home_key][actuator_id]
    mujoco.mj_kinematics(mjm, d)
    base = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, "base")
    rb, pb = d.xmat[base].reshape(3, 3), d.xpos[base]
    best = 0.0
    for g in range(mjm.ngeom):
        if mjm.body_rootid[mjm.geom_bodyid[g]] != base or mjm.geom_contype[g] == 0:
            continue
        r, p, s = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g], mjm.geom_size[g]
        t = mjm.geom_type[g]
        if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            pts, rad = [p + r[:, 2] * s[1], p - r[:, 2] * s[1]], s[0]
        elif t == mujoco.mjtGeom.mjGEOM_SPHERE:
            pts, rad = [p], s[0]
        elif t == mujoco.mjtGeom.mjGEOM_BOX:
            pts, rad = (
                [p + r @ (np.array([a, b, c]) * s) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)],
                0.0,
            )
        else:
            pts, rad = [p], float(mjm.geom_rbound[g])
        for q in pts:
            best = max(best, float((q - pb) @ rb[:, 0]) + float(rad))
    return best


def _controller_config_from_sidecar(cfg: ControllerEnvConfig, policy: FrozenPolicy) -> ControllerEnvConfig:
    """Takes the action mapping the controller was trained with from its sidecar (when it has one)."""
    env = policy.info.get("env", {}) if policy.info else {}
    updates = {k: float(env[k]) for k in ("action_scale", "action_clip") if k in env}
    return dataclasses.replace(cfg, **updates) if updates else cfg


_SIDECAR_KEYS = (
    "joint_names",
    "default_joint_pos",
    "action_scale",
    "action_clip",
    "observation",
    "obs_scale",
    "obs_clip",
    "control_rate_hz",
    "control_dt",
    "physics_substeps",
    "physics_dt",
    "kp",
    "kd",
    "command_layout",
    "command_default",
)
"""Controller sidecar fields that must equal the inner Controller task's own `export_info()`."""


def _same(a: Any, b: Any) -> bool:
    """Equal JSON-like values, floats to 1e-6 (lists and tuples alike)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, bool | str) or isinstance(b, bool | str) or a is None or b is None:
        return a == b
    return abs(float(a) - float(b)) <= 1e-6 * max(1.0, abs(float(b)))


def _check_controller(policy: FrozenPolicy, inner: ControllerEnv) -> None:
    """Raise naming the field when the frozen controller does not fit the inner Controller task."""
    where = policy.source or "controller policy"
    if policy.obs_dim != inner.obs.nobs or policy.num_actions != inner.num_actions:
        raise ValueError(
            f"{where}: takes obs_dim={policy.obs_dim} and gives {policy.num_actions} actions, the Controller "
            f"task has {inner.obs.nobs} observations and {inner.num_actions} actions"
        )
    env = policy.info.get("env", {}) if policy.info else {}
    if not env:
        return
    ours = inner.export_info()
    for key in _SIDECAR_KEYS:
        if key in env and key in ours and not _same(env[key], ours[key]):
            raise ValueError(
                f"{where}: sidecar env.{key} = {env[key]!r} differs from the Planner's Controller task "
                f"({ours[key]!r}): the controller was trained with another set-up"
            )
    h = env.get("history_length")
    if h is not None and int(h) != policy.history_length:
        raise ValueError(
            f"{where}: sidecar env.history_length {h} differs from the policy's history input "
            f"{policy.history_length}"
        )
