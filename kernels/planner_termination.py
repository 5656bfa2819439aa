"""The push task's success, tilt reset and time-out (HeLoM III-A.2 and IV-A).

`planner_termination` tests each world's object against its target; `PlannerTermination` owns the
flags. kernels/planner_outcome.py combines them with the robot's fall into the episode's outcome.
"""

import dataclasses
import math

import torch
import warp as wp

from kernels.geometry import object_tilt
from kernels.math import free_quat
from kernels.planner_reward_terms import target_delta_xy, target_yaw_error

wp.set_module_options({"enable_backward": False})


@dataclasses.dataclass(frozen=True)
class PlannerTerminationConfig:
    """Success, reset and timeout thresholds (paper III-A.2 and IV-A)."""

    dt: float = 0.02
    """Planner control period (s): episode time = episode_step * dt."""
    success_dist: float = 0.05
    """Success needs the horizontal object-target distance < this (m)."""
    success_yaw: float = math.radians(5.0)
    """... and theta_z < this (rad; 5 deg)."""
    max_tilt: float = math.radians(40.0)
    """Reset (failure) when the object's tilt from upright exceeds this (rad; 40 deg)."""
    episode_length_s: float = 25.0
    """Failure (timeout) when the episode reaches this time (s) without success."""

    @property
    def max_episode_steps(self) -> int:
        """Control steps of one episode: round(episode_length_s / dt) (1250)."""
        return int(round(self.episode_length_s / self.dt))


@wp.kernel
def planner_termination(
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    object_qposadr: int,
    success_dist: float,
    success_yaw: float,
    max_tilt: float,
    max_episode_steps: int,
    dt: float,
    target_in: wp.array2d[float],
    episode_step_in: wp.array[int],
    # Out:
    success_out: wp.array[int],
    tilt_out: wp.array[int],
    timeout_out: wp.array[int],
    done_out: wp.array[int],
    success_time_out: wp.array[float],
    distance_out: wp.array[float],
    yaw_error_out: wp.array[float],
):
    """Success / failure of the push task, launch (nworld,).

    tilt:    object tilt from upright > max_tilt (reset, failure);
    success: |p_obj - p_tar|_xy < success_dist and theta_z < success_yaw, and not tilt;
    timeout: episode_step >= max_episode_steps without success (failure; the learner bootstraps);
    done = success | tilt | timeout; success_time = episode_step * dt where success, else -1.
    episode_step counts the control steps taken in the episode, including the current one.
    distance / yaw_error = |p_obj - p_tar|_xy (m) and theta_z (rad) this step, kept for the logs.
    """
    worldid = wp.tid()
    q = free_quat(qpos_in, worldid, object_qposadr)
    d = wp.length(target_delta_xy(qpos_in, target_in, worldid, object_qposadr))
    theta_z = wp.abs(target_yaw_error(qpos_in, target_in, worldid, object_qposadr))
    step = episode_step_in[worldid]
    tilt = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if object_tilt(q) > max_tilt:
        tilt = 1
    success = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if d < success_dist and theta_z < success_yaw and tilt == 0:
        success = 1
    timeout = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if success == 0 and step >= max_episode_steps:
        timeout = 1
    success_out[worldid] = success
    tilt_out[worldid] = tilt
    timeout_out[worldid] = timeout
    done_out[worldid] = wp.max(success, wp.max(tilt, timeout))
    t = float(-1.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if success != 0:
        t = float(step) * dt
    success_time_out[worldid] = t
    distance_out[worldid] = d
    yaw_error_out[worldid] = theta_z


def check_shape(owner: str, name: str, arr: wp.array, shape: tuple[int, ...]) -> None:
    """Raises naming `owner` and `name` unless `arr` has `shape`."""
    if tuple(arr.shape) != shape:
        raise ValueError(f"{owner}: {name} must have shape {shape}, got {arr.shape}")


class PlannerTermination:
    """Owns `success`, `tilt`, `timeout`, `done` (nworld,) int and `success_time`, `distance`,
    `yaw_error` (nworld,) float buffers (with `*_torch` views) written by `planner_termination`."""

    def __init__(
        self,
        nworld: int,
        cfg: PlannerTerminationConfig,
        *,
        object_qposadr: int,
        device: wp.DeviceLike = None,
    ) -> None:
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.cfg = cfg
        self.object_qposadr = int(object_qposadr)
        self.success = wp.zeros(nworld, dtype=int, device=self.device)
        self.tilt = wp.zeros(nworld, dtype=int, device=self.device)
        self.timeout = wp.zeros(nworld, dtype=int, device=self.device)
        self.done = wp.zeros(nworld, dtype=int, device=self.device)
        self.success_time = wp.full(nworld, -1.0, dtype=float, device=self.device)
        self.distance = wp.zeros(nworld, dtype=float, device=self.device)
        self.yaw_error = wp.zeros(nworld, dtype=float, device=self.device)
        self.success_torch: torch.Tensor = wp.to_torch(self.success)
        self.tilt_torch: torch.Tensor = wp.to_torch(self.tilt)
        self.timeout_torch: torch.Tensor = wp.to_torch(self.timeout)
        self.done_torch: torch.Tensor = wp.to_torch(self.done)
        self.success_time_torch: torch.Tensor = wp.to_torch(self.success_time)

    def compute(self, qpos: wp.array, target: wp.array, episode_step: wp.array) -> None:
        """Writes the flags from the object pose, `target` (nworld, 3) and the step counter (nworld,) int."""
        check_shape("kernels/planner_termination.py PlannerTermination", "target", target, (self.nworld, 3))
        c = self.cfg
        wp.launch(
            planner_termination,
            dim=self.nworld,
            inputs=[
                qpos,
                self.object_qposadr,
                c.success_dist,
                c.success_yaw,
                c.max_tilt,
                c.max_episode_steps,
                c.dt,
                target,
                episode_step,
            ],
            outputs=[
                self.success,
                self.tilt,
                self.timeout,
                self.done,
                self.success_time,
                self.distance,
                self.yaw_error,
            ],
            device=self.device,
        )
