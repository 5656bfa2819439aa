"""Nominal bench models: a servo driving a pendulum (BAM benches) and an unloaded HEBI X-series output.

The servo is an ideal MuJoCo position servo: force = kp (q_cmd - q) - kv qdot, no saturation,
no friction, no delay, no rotor inertia. Anything else is for the workflow to find.

kp mapping of voltage-driven hobby servos. Their firmware turns the position error into a PWM duty
cycle, u = G kp e (e in rad, kp in firmware units, G the firmware's scaling); the motor then gives
the output torque tau = (Kt/R) (u Vin) - (Kt Ke / R) qdot. With the datasheet's stall torque
tau_s0 and no-load speed w0 at voltage V0, Kt/R = tau_s0 / V0 and Kt Ke / R = tau_s0 / w0, so

    kp_mujoco = (tau_s0 / V0) Vin G kp_firmware        (Nm/rad)
    kv_mujoco = tau_s0 / w0                             (Nm s/rad, back-EMF damping)

- Dynamixel XL330 (protocol 2, position mode): the position P gain is KPP = kp / 128 in PWM units
  per encoder tick, 4096 ticks per turn, 885 PWM units = 100 % duty:
  G = 4096 / (2 pi) / 128 / 885 = 0.005755 per rad.
- Feetech STS3250: Feetech does not publish its loop; assumed PWM (1000 = 100 %) = kp / 4 per tick,
  G = 4096 / (2 pi) / 4 / 1000 = 0.163 per rad (this is an assumption; gain_mismatch measures it).

The back-EMF term is outside the duty cycle's saturation (|u| <= 1): the bench writes it as its own
velocity actuator (`back_emf`, force -kv qdot: ctrl 0) beside a position actuator with kv = 0, so
that a torque limit the workflow fits (actuator forcerange, model_writer.py / the fitting
simulator's P_TAUMAX) clips the drive kp e alone, as the duty cycle saturates, and the saturated
servo keeps its torque-speed line tau_max - kv qdot (no-load speed tau_max / kv). With kv inside the
position actuator, forcerange clipped kp e - kv qdot as one: a saturated servo then had no
torque-speed slope at all and could not reproduce a speed limit (the STS3250 sin_time_square log
runs at the no-load speed, 7.4-8.1 rad/s). Unsaturated (the nominal model) both forms are the same
force. Torque off (servo_on 0) zeroes both: the motor is disconnected, no back-EMF braking (the
STS3250 lift_and_drop free swing decays with about 0.07 Nm s/rad, not the 0.62 of a shorted motor).

Datasheet values used (from the manufacturers' datasheets, quoted from memory, not re-checked here):
XL330-M288-T stall 0.52 Nm at 5.0 V, no-load 103 rpm at 5.0 V; STS3250 stall 4.9 Nm (50 kg cm)
at 12 V, no-load 0.133 s / 60 deg at 12 V.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from helom import ASSETS

BENCH_DIR = ASSETS / "benches"
TICKS_PER_RAD = 4096 / (2 * np.pi)


@dataclass(frozen=True)
class ServoSpec:
    name: str
    stall_torque: float  # Nm at v0
    no_load_speed: float  # rad/s at v0
    v0: float
    duty_per_rad_per_kp: float  # G

    def kp(self, kp_firmware: float, vin: float) -> float:
        return self.stall_torque / self.v0 * vin * self.duty_per_rad_per_kp * kp_firmware

    def kv(self) -> float:
        return self.stall_torque / self.no_load_speed


SERVOS = {
    "xl330": ServoSpec("xl330", 0.52, 103 * 2 * np.pi / 60, 5.0, TICKS_PER_RAD / 128 / 885),
    "sts3250": ServoSpec("sts3250", 4.9, (np.pi / 3) / 0.133, 12.0, TICKS_PER_RAD / 4 / 1000),
}

PENDULUM_JOINT = "pendulum"
PENDULUM_ACTUATOR = "servo"
BACK_EMF_ACTUATOR = "back_emf"


def pendulum_xml(
    mass: float,
    length: float,
    kp: float,
    kv: float,
    timestep: float = 0.001,
    name: str = "",
    back_emf: bool = False,
) -> str:
    """A point mass `mass` at `length` below a horizontal hinge (q = 0 hangs down), driven by an
    ideal position servo. back_emf: kv is the motor's back-EMF, written as its own velocity actuator
    (module docstring) instead of the position actuator's kv; the same force unsaturated."""
    if back_emf:
        acts = (
            f'<position name="{PENDULUM_ACTUATOR}" joint="{PENDULUM_JOINT}" kp="{kp:.8g}" kv="0"/>\n'
            f'    <velocity name="{BACK_EMF_ACTUATOR}" joint="{PENDULUM_JOINT}" kv="{kv:.8g}"/>'
        )
    else:
        acts = f'<position name="{PENDULUM_ACTUATOR}" joint="{PENDULUM_JOINT}" kp="{kp:.8g}" kv="{kv:.8g}"/>'
    return f"""<mujoco model="{name or "pendulum_bench"}">
  <!-- nominal pendulum bench written by helom.sim2real.benches; q = 0 hangs down -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast"/>
  <worldbody>
    <body name="arm">
      <joint name="{PENDULUM_JOINT}" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 {-length:.6g}" size="0.005" mass="0"
            contype="0" conaffinity="0"/>
      <body name="mass" pos="0 0 {-length:.6g}">
        <inertial pos="0 0 0" mass="{mass:.6g}" diaginertia="1e-7 1e-7 1e-7"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    {acts}
  </actuator>
</mujoco>
"""


def bam_bench(
    motor: str, mass: float, length: float, kp_firmware: float, vin: float, bench_dir: Path = BENCH_DIR
) -> Path:
    """Write (once) the nominal MJCF of one BAM bench configuration; returns its path."""
    servo = SERVOS[motor]
    kp, kv = servo.kp(kp_firmware, vin), servo.kv()
    name = f"bam_{motor}_m{mass:g}_l{length:g}_kp{kp_firmware:g}_v{vin:g}"
    path = Path(bench_dir) / f"{name}.xml"
    path.parent.mkdir(parents=True, exist_ok=True)
    xml = pendulum_xml(mass, length, kp, kv, name=name, back_emf=True)
    header = (
        f"<!-- {motor}: kp_firmware {kp_firmware:g}, Vin {vin:g} V -> kp {kp:.5g} Nm/rad, "
        f"kv {kv:.5g} Nm s/rad back-EMF (mapping in helom/sim2real/benches.py) -->\n"
    )
    text = header + xml
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return path


# HEBI X5-1 (identified from the log: motor_velocity / velocity = 272, the X5-1 gear ratio 272.22).
HEBI_JOINT = "output"
HEBI_KP = 15.0  # Nm/rad: HEBI's shipped Daisy position gain (daisyLeg-Gains.xml, effort-output strategy)
HEBI_PEAK_TORQUE = 2.5  # Nm, X5-1 peak torque
HEBI_VEL_KP = 0.05  # PWM per rad/s, HEBI's shipped velocity gain; x peak torque -> Nm s/rad
HEBI_OUTPUT_INERTIA = 5e-4  # kg m^2, unloaded output: order of magnitude only (assumed)


def hebi_bench(bench_dir: Path = BENCH_DIR) -> Path:
    """Nominal model of the unloaded HEBI X-series actuator of the example log: an ideal servo
    (position kp, velocity actuator on qd_cmd - qd) on a small output inertia."""
    kv = HEBI_VEL_KP * HEBI_PEAK_TORQUE
    inertia = " ".join([f"{HEBI_OUTPUT_INERTIA:g}"] * 3)
    path = Path(bench_dir) / "hebi_x5_1_unloaded.xml"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = f"""<mujoco model="hebi_x5_1_unloaded">
  <!-- nominal unloaded HEBI X5-1 output written by helom.sim2real.benches: ideal servo,
       kp {HEBI_KP:g} Nm/rad (HEBI Daisy position gain), velocity kv {kv:g} Nm s/rad
       (HEBI velocity gain {HEBI_VEL_KP:g} PWM per rad/s x {HEBI_PEAK_TORQUE:g} Nm peak),
       output inertia {HEBI_OUTPUT_INERTIA:g} kg m^2 (assumed). Gravity off: the axis is not loaded. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 0"/>
  <worldbody>
    <body name="output">
      <joint name="{HEBI_JOINT}" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="{inertia}"/>
    </body>
  </worldbody>
  <actuator>
    <position name="position" joint="{HEBI_JOINT}" kp="{HEBI_KP:g}" kv="0"/>
    <velocity name="velocity" joint="{HEBI_JOINT}" kv="{kv:g}"/>
  </actuator>
</mujoco>
"""
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return path
