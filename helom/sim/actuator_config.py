"""Constants of the actuator models that both the simulator (helom/sim/actuator_net.py) and the
command-line options (helom/sim/actuator_options.py) need; a leaf module so that neither imports the other."""

JOINT_SETS = ("walking", "all")
"""ActuatorNetConfig.joints values (helom/sim/actuator_net.py says what they mean)."""
