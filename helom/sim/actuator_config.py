"""Configs of the actuator models the simulator can run: nominal PD, the measured-robot stand-in
(helom/sim/standin.py) and a trained actuator network (helom/sim/actuator_net.py).

A leaf module (dataclasses and constants only, no Warp or torch) so that the training config tree
(helom/train/config.py), the command-line options (helom/sim/actuator_options.py) and the simulator
modules can all import it without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

JOINT_SETS = ("walking", "all")
"""ActuatorNetConfig.joints values (helom/sim/actuator_net.py says what they mean)."""

ACTUATOR_MODELS = ("pd", "standin", "actuator_net")
"""ActuatorConfig.model values."""

PerJoint = float | dict[str, float]
"""One value for all selected actuators, or a value per joint type ('base', 'shoulder', 'elbow')."""


@dataclass
class StandInConfig:
    """The measured-robot stand-in (helom/sim/standin.py); parameters and sources: docs/STANDIN.md."""

    actuators: list[str] | None = None
    """Actuator names given the SEA model; None: all 18 Daisy joints."""
    worlds: list[int] | None = None
    """Worlds that are the stand-in; None: all. The others stay nominal PD."""
    spring_k: PerJoint = field(default_factory=lambda: {"base": 100.0, "shoulder": 150.0, "elbow": 100.0})
    """Spring stiffness, Nm/rad: inside HEBI's 70-170 Nm/rad of the (linear) pre-2019 X-series units;
    the shoulder (X8-16, twice the torque) stiffer."""
    spring_damping: PerJoint = 0.3
    """Damping across the spring, Nm s/rad (the elastomer's loss)."""
    rotor_inertia: float = 8.0e-8
    """Rotor inertia at the motor, kg m^2 (assumed, X8 class); reflected J_m = J_rotor N^2 with HEBI's
    gear ratios N: 0.046 (X8-9) and 0.171 (X8-16) kg m^2 at the output."""
    latency_s: PerJoint = 0.01
    """Command latency, s, rounded to physics substeps (0.005 s): 10 ms = 2 substeps."""
    coulomb: PerJoint = field(default_factory=lambda: {"base": 0.4, "shoulder": 0.8, "elbow": 0.4})
    """Motor-side Coulomb friction at the output, Nm (2 % of the peak torque)."""
    stall_factor: float = 2.0
    """Torque-speed curve tau_stall (1 - |v| / qd_max) with tau_stall = stall_factor x peak, clipped at
    the peak (20 / 38 Nm): full torque up to half the rated speed (3.142 / 1.571 rad/s), 0 at it."""
    torque_speed: bool = True
    """False: only the peak-torque clip."""
    kp_scale: float = 1.0
    """Motor-side servo kp relative to the actuator's (possibly randomized) kp."""
    kd_scale: float = 1.0
    """Motor-side servo kd relative to the actuator's kd."""
    effort_gain: PerJoint = 0.0
    """0 (the stand-in of record): the servo PD closes on the motor angle. > 0: HEBI's cascaded
    control_strategy 4 (data/hebi_daisy/daisyLeg-Gains.xml): the PD closes on the joint angle and sets
    an effort target, which an effort loop of this gain on the spring torque makes the spring deliver
    (motor torque = target + gain x (target - spring torque)); HEBI's effort kp of 0.1 PWM per Nm is
    about 3.5 (X8-9) / 6.7 (X8-16) at 35 / 67 Nm of output stall torque per unit PWM (docs/STANDIN.md)."""
    motor_damping: PerJoint = 0.0
    """Damping on the motor velocity, Nm s/rad at the output (a voltage-driven motor's back-EMF,
    kt^2 / R N^2 x efficiency: about 10 (X8-9) and 38 (X8-16) with NOTES.md's motor constants); 0 in the
    stand-in of record."""
    servo_substeps: int = 1
    """Motor integration steps per physics step (the joint held, its mean spring torque applied): > 1
    for a stiff effort loop (effort_gain), whose spring-torque oscillation is faster than the physics
    step; 1 in the stand-in of record."""

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        for k in ("actuators", "worlds"):
            d[k] = None if d[k] is None else list(d[k])
        return d


@dataclass
class ActuatorConfig:
    """Which actuator model the simulator runs (scripts/train.py --standin / --actuator-net set it)."""

    model: str = "pd"
    """'pd': the MJCF's position actuators; 'standin': the measured-robot stand-in (`standin`);
    'actuator_net': the trained network `actuator_net` on the joints `acnet_joints`, PD on the rest."""
    standin: StandInConfig = field(default_factory=StandInConfig)
    """The stand-in's parameters (used when model is 'standin')."""
    actuator_net: str | None = None
    """The network's weights, .npz with its .json beside it (model 'actuator_net')."""
    acnet_joints: str = "walking"
    """With model 'actuator_net': 'walking' (the joints the network was trained on, the walking legs)
    or 'all' 18 (the front legs borrow the middle legs' networks)."""

    def check(self, where: str = "actuator") -> None:
        """Raise ValueError naming the field for an unknown model or an inconsistent choice."""
        if self.model not in ACTUATOR_MODELS:
            raise ValueError(f"{where}.model {self.model!r}: expected one of {list(ACTUATOR_MODELS)}")
        if self.acnet_joints not in JOINT_SETS:
            raise ValueError(
                f"{where}.acnet_joints {self.acnet_joints!r}: expected one of {list(JOINT_SETS)}"
            )
        if self.model == "actuator_net" and not self.actuator_net:
            raise ValueError(f"{where}.model 'actuator_net' needs {where}.actuator_net (the network's .npz)")
        if self.model != "actuator_net" and self.actuator_net:
            raise ValueError(
                f"{where}.actuator_net is set but {where}.model is {self.model!r}: "
                f"set {where}.model=actuator_net (or --actuator-net)"
            )
