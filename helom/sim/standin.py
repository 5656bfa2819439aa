"""The measured-robot stand-in: Daisy with the X-series actuator effects its nominal model lacks.

Until a real Daisy is at hand (issue 4, part 6), a "measured robot" is the nominal model with every
selected actuator replaced by a series-elastic actuator (kernels/actuator_sea.py): motor-side servo
PD with the model's kp / kd, reflected rotor inertia, motor Coulomb friction, a spring between motor
and link, command latency, and a torque-speed envelope. Nothing changes in the MJCF: the stand-in is
a substep hook on a `BatchedSim`, so any task built on it (ControllerEnv, PolicyDriver scripts) sees
the stand-in through the same ctrl (targets) and actuator_force (now the spring torque).

    sim = BatchedSim(SimConfig(nworld=4))
    standin = attach_standin(sim, StandInConfig())

    env = ControllerEnv(cfg)                       # a task: attach after construction
    standin = attach_standin(env.sim, StandInConfig())

The env's Table IV kp / kd randomization keeps working and is not fought: it writes position-mode
gains at each reset, the SEA kernel reads them as that world's motor-side servo gains and switches
the actuator back to torque mode before the next physics substep. Resets (`sim.reset` or the env's
own reset kernel) are detected in the kernel (qvel and the warm start zeroed), so no wrapping needed.

Parameters and their sources: docs/STANDIN.md.
"""

from __future__ import annotations

import numpy as np
import torch
import warp as wp

from helom.sim.actuator_config import PerJoint, StandInConfig
from helom.sim.actuator_hooks import (
    ServoActuators,
    daisy_actuators,
    install_substep_hook,
    joint_type,
    per_joint,
)
from helom.sim.batched import BatchedSim
from kernels.actuator_sea import sea_substep_kernel

__all__ = ["PerJoint", "StandIn", "StandInConfig", "attach_standin", "joint_type"]

# HEBI's simulator gear ratios (data/hebi_daisy/NOTES.md), per Daisy joint type.
GEAR_RATIO = {"base": 762.22, "shoulder": 1462.22, "elbow": 762.22}  # X8-9, X8-16, X8-9
PEAK_TORQUE = {"base": 20.0, "shoulder": 38.0, "elbow": 20.0}
MAX_SPEED = {"base": 3.142, "shoulder": 1.571, "elbow": 3.142}


def _per_joint(value: PerJoint, names: list[str], what: str) -> np.ndarray:
    return per_joint(value, names, f"StandInConfig.{what}")


class StandIn:
    """State and parameter buffers of the stand-in on one BatchedSim; `hook()` is its substep hook."""

    def __init__(self, sim: BatchedSim, cfg: StandInConfig):
        self.sim, self.cfg = sim, cfg
        mjm, nw = sim.mjm, sim.nworld
        names = list(cfg.actuators) if cfg.actuators is not None else daisy_actuators(mjm)
        self.actuators = ServoActuators.resolve(sim, names, "standin")
        act = self.actuators.act_id
        self.names, self.act_id = names, act
        self.qposadr, self.dofadr = self.actuators.qposadr, self.actuators.dofadr
        n = len(names)
        h = float(mjm.opt.timestep)
        types = [joint_type(x) for x in names]
        gear = np.array([GEAR_RATIO[t] for t in types])
        peak = np.array([PEAK_TORQUE[t] for t in types], np.float32)
        vmax = np.array([MAX_SPEED[t] for t in types], np.float32) if cfg.torque_speed else np.zeros(n)
        delay = np.rint(_per_joint(cfg.latency_s, names, "latency_s") / h).astype(np.int32)
        enabled = np.zeros((nw, n), np.int32)
        worlds = range(nw) if cfg.worlds is None else list(cfg.worlds)
        for w in worlds:
            if not 0 <= w < nw:
                raise ValueError(f"StandInConfig.worlds: world {w} outside 0..{nw - 1}")
            enabled[w] = 1
        self.params = {
            "spring_k": _per_joint(cfg.spring_k, names, "spring_k"),
            "spring_b": _per_joint(cfg.spring_damping, names, "spring_damping"),
            "rotor_inertia": (cfg.rotor_inertia * gear**2).astype(np.float32),
            "coulomb": _per_joint(cfg.coulomb, names, "coulomb"),
            "delay": delay,
            "tau_peak": peak,
            "tau_stall": (cfg.stall_factor * peak).astype(np.float32),
            "qd_max": np.asarray(vmax, np.float32),
            "kp_scale": np.full(n, cfg.kp_scale, np.float32),
            "kd_scale": np.full(n, cfg.kd_scale, np.float32),
            "effort_gain": _per_joint(cfg.effort_gain, names, "effort_gain"),
            "motor_damping": _per_joint(cfg.motor_damping, names, "motor_damping"),
        }
        if np.any(self.params["rotor_inertia"] <= 0):
            raise ValueError("StandInConfig.rotor_inertia: must be positive")
        for key in ("effort_gain", "motor_damping"):
            if np.any(self.params[key] < 0):
                raise ValueError(f"StandInConfig.{key}: must be >= 0")
        self.timestep = h
        self.servo_substeps = int(cfg.servo_substeps)
        if self.servo_substeps < 1:
            raise ValueError(f"StandInConfig.servo_substeps: {cfg.servo_substeps}, expected >= 1")
        ring = int(delay.max()) + 1
        with wp.ScopedDevice(sim.device):
            self.w_act_id = wp.array(act, dtype=int)
            self.w_qposadr = wp.array(self.qposadr, dtype=int)
            self.w_dofadr = wp.array(self.dofadr, dtype=int)
            self.w_enabled = wp.array(enabled, dtype=int)
            self.w_params = {
                k: wp.array(v[None], dtype=int if k == "delay" else float) for k, v in self.params.items()
            }
            z = lambda: wp.zeros((nw, n), dtype=float)  # noqa: E731
            self.motor_pos, self.motor_vel, self.target = z(), z(), z()
            self.tau_last, self.servo_kp, self.servo_kd = z(), z(), z()
            self.ring = wp.zeros((nw, n, ring), dtype=float)
            self.ring_head = wp.zeros((nw, n), dtype=int)
        self.ctrlrange_nominal = self.actuators.widen_ctrlrange(sim)
        self.t = {
            "motor_pos": wp.to_torch(self.motor_pos),
            "motor_vel": wp.to_torch(self.motor_vel),
            "tau": wp.to_torch(self.tau_last),
            "target": wp.to_torch(self.target),
        }

    def hook(self) -> None:
        sim, p = self.sim, self.w_params
        d, m = sim.d, sim.m
        wp.launch(
            sea_substep_kernel,
            dim=(sim.nworld, len(self.names)),
            inputs=[
                self.timestep,
                self.servo_substeps,
                self.w_act_id,
                self.w_qposadr,
                self.w_dofadr,
                self.w_enabled,
                p["spring_k"],
                p["spring_b"],
                p["rotor_inertia"],
                p["coulomb"],
                p["delay"],
                p["tau_peak"],
                p["tau_stall"],
                p["qd_max"],
                p["kp_scale"],
                p["kd_scale"],
                p["effort_gain"],
                p["motor_damping"],
                d.qpos,
                d.qvel,
                d.qacc_warmstart,
                d.ctrl,
                m.actuator_gainprm,
                m.actuator_biasprm,
            ],
            outputs=[
                self.motor_pos,
                self.motor_vel,
                self.target,
                self.ring,
                self.ring_head,
                self.tau_last,
                self.servo_kp,
                self.servo_kd,
                d.ctrl,
                m.actuator_gainprm,
                m.actuator_biasprm,
            ],
            device=sim.device,
        )

    def spring_deflection(self) -> torch.Tensor:
        """theta_m - q per (world, actuator), rad."""
        q = self.sim.t.qpos[:, torch.as_tensor(self.qposadr, device=self.sim.torch_device)]
        return self.t["motor_pos"] - q


def attach_standin(sim: BatchedSim, cfg: StandInConfig | None = None) -> StandIn:
    """Make `sim` (its selected worlds) the measured-robot stand-in; returns the StandIn state.

    Installs the SEA substep hook (first in the list, so later hooks see its torques) and invalidates
    the captured graph. The actuators switch to torque mode at the first substep."""
    standin = StandIn(sim, cfg or StandInConfig())
    install_substep_hook(sim, standin.hook, standin.actuators)
    return standin
