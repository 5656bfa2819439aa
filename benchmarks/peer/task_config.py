"""The Go1 flat velocity task of mjlab 1.6.0 (`Mjlab-Velocity-Flat-Unitree-Go1`), as this project runs it.

Pure Python (no Warp, no MuJoCo), so that `export_go1.py` can import it in mjlab's own environment and
check every number here against mjlab's configuration (mjlab/tasks/velocity/velocity_env_cfg.py and
mjlab/tasks/velocity/config/go1/env_cfgs.py). The physics (timestep, solver, contacts, actuators) lives
in the exported MJCF, assets/go1/go1_velocity_flat.xml; the action scale, default pose and soft joint
limits are derived from that model at load time, as mjlab derives them (go1_model.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class ObsNoise:
    """Uniform noise U(-n, n) added to the actor observation (mjlab: enable_corruption=True)."""

    base_lin_vel: float = 0.5
    """imu_lin_vel (velocimeter at the IMU site), m/s."""
    base_ang_vel: float = 0.2
    """imu_ang_vel (gyro at the IMU site), rad/s."""
    projected_gravity: float = 0.05
    """Gravity direction in the trunk frame (unit vector)."""
    joint_pos: float = 0.01
    """Joint position minus default, with the encoder bias (rad)."""
    joint_vel: float = 1.5
    """Joint velocity (rad/s)."""


@dataclass(frozen=True)
class CommandConfig:
    """mjlab's UniformVelocityCommand 'twist' (base-frame v_x, v_y, yaw rate)."""

    resampling_time: tuple[float, float] = (3.0, 8.0)
    """A new command after U(lo, hi) seconds."""
    lin_vel_x: tuple[float, float] = (-1.0, 1.0)
    """Forward velocity range (m/s); the curriculum widens it (`curriculum`)."""
    lin_vel_y: tuple[float, float] = (-1.0, 1.0)
    """Lateral velocity range (m/s)."""
    ang_vel_z: tuple[float, float] = (-0.5, 0.5)
    """Yaw-rate range (rad/s); also the clip of the heading controller."""
    heading: tuple[float, float] = (-math.pi, math.pi)
    """Heading target range of heading envs (rad)."""
    rel_standing_envs: float = 0.1
    """Probability that a resampled command is zero (standing)."""
    rel_heading_envs: float = 0.3
    """Probability that the yaw rate follows a heading target: clip(k (heading_target - heading))."""
    rel_forward_envs: float = 0.2
    """Probability of a pure forward command: v_x = max(|v_x|, 0.3), v_y = yaw rate = 0."""
    heading_control_stiffness: float = 0.5
    """k of the heading controller (1/s)."""
    seed: int = 1
    """Seed of the command stream."""


@dataclass(frozen=True)
class CurriculumStage:
    """One stage of mjlab's command_vel curriculum (from `step` common env steps on)."""

    step: int
    """Common step counter (env steps, not samples) at which the stage starts."""
    lin_vel_x: tuple[float, float]
    """Forward velocity range of the stage."""
    ang_vel_z: tuple[float, float]
    """Yaw-rate range of the stage."""


def _default_curriculum() -> tuple[CurriculumStage, ...]:
    return (
        CurriculumStage(0, (-1.0, 1.0), (-0.5, 0.5)),
        CurriculumStage(5000 * 24, (-1.5, 2.0), (-0.7, 0.7)),
        CurriculumStage(10000 * 24, (-2.0, 3.0), (-0.7, 0.7)),
    )


@dataclass(frozen=True)
class RewardConfig:
    """mjlab's active velocity reward terms (weights x dt; mjlab skips its weight-0 terms, so do we)."""

    w_track_linear_velocity: float = 2.0
    """exp(-(|v_cmd_xy - v_xy|^2 + v_z^2) / std^2), base frame."""
    std2_track_linear_velocity: float = 0.25
    """std^2 of track_linear_velocity."""
    w_track_angular_velocity: float = 2.0
    """exp(-((w_cmd_z - w_z)^2 + |w_xy|^2) / std^2), base frame."""
    std2_track_angular_velocity: float = 0.5
    """std^2 of track_angular_velocity."""
    w_upright: float = 1.0
    """exp(-|g_xy|^2 / std^2) of the trunk's projected gravity."""
    std2_upright: float = 0.2
    """std^2 of upright."""
    w_pose: float = 1.0
    """exp(-mean_j (q_j - q0_j)^2 / std_j^2), std_j by command speed (standing / walking / running)."""
    pose_std_standing: tuple[float, float] = (0.05, 0.1)
    """(hip and thigh, calf) std below `walking_threshold`."""
    pose_std_walking: tuple[float, float] = (0.3, 0.6)
    """(hip and thigh, calf) std from `walking_threshold` to `running_threshold`."""
    pose_std_running: tuple[float, float] = (0.3, 0.6)
    """(hip and thigh, calf) std from `running_threshold` on."""
    walking_threshold: float = 0.05
    """Command speed |v_cmd_xy| + |w_cmd_z| where walking starts."""
    running_threshold: float = 1.5
    """Command speed where running starts."""
    w_dof_pos_limits: float = -1.0
    """Sum of joint-position excursions beyond the soft limits (rad)."""
    w_action_rate_l2: float = -0.1
    """|a_t - a_{t-1}|^2 of the raw actions."""
    w_foot_clearance: float = -2.0
    """sum_f |h_f - target| |v_f,xy| while the command is active."""
    w_foot_swing_height: float = -0.25
    """sum over landing feet of (peak swing height / target - 1)^2 while the command is active."""
    w_foot_slip: float = -0.1
    """sum over feet in contact of |v_f,xy|^2 while the command is active."""
    w_soft_landing: float = -1e-5
    """sum over landing feet of |contact force| while the command is active."""
    target_height: float = 0.1
    """Foot clearance and swing-height target (m above the ground)."""
    command_threshold: float = 0.05
    """The foot terms count only where |v_cmd_xy| + |w_cmd_z| > this."""


@dataclass(frozen=True)
class EventConfig:
    """mjlab's reset, interval and startup events of the Go1 flat task."""

    reset_xy: float = 0.5
    """Reset base position offset U(-r, r) in x and y (m)."""
    reset_z: tuple[float, float] = (0.01, 0.05)
    """Reset base height offset above the keyframe's (m)."""
    reset_yaw: float = 3.14
    """Reset yaw U(-r, r) (rad)."""
    push_interval_s: tuple[float, float] = (1.0, 3.0)
    """Seconds between pushes, U(lo, hi) per env."""
    push_lin: tuple[float, float, float] = (0.5, 0.5, 0.4)
    """Push: U(-r, r) added to the world-frame base linear velocity (m/s), per axis."""
    push_ang: tuple[float, float, float] = (0.52, 0.52, 0.78)
    """Push: U(-r, r) added to the base angular velocity (rad/s), per axis."""
    foot_friction: tuple[float, float] = (0.3, 1.5)
    """Startup: slide friction of the four foot geoms, one draw per env shared by the feet."""
    foot_spin_friction: tuple[float, float] = (1e-4, 2e-2)
    """Startup: torsional friction, log-uniform, shared by the feet."""
    foot_roll_friction: tuple[float, float] = (1e-5, 5e-3)
    """Startup: rolling friction, log-uniform, shared by the feet."""
    com_offset: tuple[float, float, float] = (0.025, 0.025, 0.03)
    """Startup: trunk COM offset U(-r, r) per axis (m)."""
    encoder_bias: float = 0.015
    """Startup: joint encoder bias U(-r, r) seen by the actor's joint positions (rad)."""
    seed: int = 2
    """Seed of the event streams."""


@dataclass(frozen=True)
class Go1TaskConfig:
    """Everything of `Mjlab-Velocity-Flat-Unitree-Go1` that is not in the MJCF."""

    decimation: int = 4
    """Physics steps per env step (timestep 0.005 s in the MJCF: 50 Hz control)."""
    episode_length_s: float = 20.0
    """Time limit (s): ceil(20 / 0.02) = 1000 env steps."""
    action_scale_factor: float = 0.25
    """Action scale per joint = factor * effort limit / stiffness (mjlab's GO1_ACTION_SCALE)."""
    soft_joint_pos_limit_factor: float = 0.9
    """Soft limits: the joint range shrunk about its middle by this factor."""
    fell_over_angle: float = math.radians(70.0)
    """Terminate when the trunk tilts more than this (rad)."""
    nconmax: int = 48
    """Contacts allocated per world: mujoco_warp's default for this model, which mjlab uses."""
    njmax: int = 300
    """Constraint rows allocated per world (mjlab: cfg.sim.njmax = 300 for the flat task)."""
    noise: ObsNoise = field(default_factory=ObsNoise)
    """Actor observation noise."""
    commands: CommandConfig = field(default_factory=CommandConfig)
    """Velocity commands."""
    curriculum: tuple[CurriculumStage, ...] = field(default_factory=_default_curriculum)
    """Command-range stages by env step."""
    rewards: RewardConfig = field(default_factory=RewardConfig)
    """Reward weights and parameters."""
    events: EventConfig = field(default_factory=EventConfig)
    """Resets, pushes, startup randomization."""

    @property
    def max_episode_length(self) -> int:
        """Time limit in env steps for a 0.005 s timestep."""
        return math.ceil(self.episode_length_s / (0.005 * self.decimation) - 1e-9)


FEET = ("FR", "FL", "RR", "RL")
"""Foot order of the contact sensors, foot sites and foot geoms (mjlab's)."""
JOINTS = tuple(f"{leg}_{part}_joint" for leg in FEET for part in ("hip", "thigh", "calf"))
"""Joint (and action) order: mjlab's joint order in the MJCF."""
ACTOR_OBS = (
    ("base_lin_vel", 3),
    ("base_ang_vel", 3),
    ("projected_gravity", 3),
    ("joint_pos", 12),
    ("joint_vel", 12),
    ("actions", 12),
    ("command", 3),
)
"""Actor observation terms and sizes in mjlab's order (48)."""
CRITIC_EXTRA_OBS = (
    ("foot_height", 4),
    ("foot_air_time", 4),
    ("foot_contact", 4),
    ("foot_contact_forces", 12),
)
"""Terms the critic sees after the actor's (noise-free, unbiased joint positions): 72 in all."""
