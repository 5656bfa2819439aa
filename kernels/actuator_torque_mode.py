"""Pieces shared by substep kernels that replace a position servo with a torque they compute.

Such a kernel runs before each physics substep and writes its torque into ctrl, with the actuator
switched to torque mode in its world (gainprm = [1, 0..], biasprm = 0), so MuJoCo applies ctrl as the
actuator force (still clamped by its forcerange). ctrl is shared with whoever writes the targets
(a task, once per control step): the kernel remembers the torque it wrote, and a ctrl value that
differs from it is a new target. A domain randomizer may rewrite the position-mode gains at a reset;
finding an actuator back in position mode (biasprm[1] != 0) tells the kernel to switch it again (and
lets it read the new gains). A world whose actuator joint has qvel == 0 and qacc_warmstart == 0
exactly was just reset (the reset kernels zero both; a physics step essentially never does).
"""

from __future__ import annotations

import warp as wp

from kernels.math import vec10

wp.set_module_options({"enable_backward": False})  # evaluated in the simulator, never differentiated


@wp.func
def in_position_mode(bias: vec10) -> bool:
    return bias[1] != 0.0


@wp.func
def set_torque_mode(worldid: int, a: int, gainprm_out: wp.array2d[vec10], biasprm_out: wp.array2d[vec10]):
    tgain = vec10(0.0)
    tgain[0] = 1.0
    gainprm_out[worldid, a] = tgain
    biasprm_out[worldid, a] = vec10(0.0)


@wp.func
def just_reset(worldid: int, dof: int, qvel: wp.array2d[float], qacc_warmstart: wp.array2d[float]) -> bool:
    return qvel[worldid, dof] == 0.0 and qacc_warmstart[worldid, dof] == 0.0


@wp.func
def latch_target(reset: bool, ctrl: float, written: float, target: float) -> float:
    """The target after this substep's look at ctrl: ctrl itself unless it is the torque last written."""
    if reset or ctrl != written:
        return ctrl
    return target
