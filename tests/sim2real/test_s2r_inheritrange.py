"""Series elasticity on a robot whose servos use `inheritrange` (Daisy): the updated MJCF compiles."""

import mujoco
import numpy as np

from helom import DAISY_XML
from helom.sim2real import model_writer, nominal


def test_series_elasticity_on_inheritrange_actuator():
    m = mujoco.MjModel.from_xml_path(str(DAISY_XML))
    spec = mujoco.MjSpec.from_file(str(DAISY_XML))
    nom = nominal.extract(m, ["L3_J1_base"]).joints[0]
    model_writer.write_effects(
        spec, m, nom, {"series_elasticity": {"stiffness": 100.0, "rotor_inertia": 0.05}}
    )
    m2 = spec.compile()  # raised "inheritrange used but target 'L3_J1_base_rotor' has no range" before
    act = m2.actuator("L3_J1_base").id
    assert m2.joint(m2.actuator_trnid[act, 0]).name == "L3_J1_base_rotor"
    np.testing.assert_allclose(m2.actuator_ctrlrange[act], m.actuator_ctrlrange[m.actuator("L3_J1_base").id])
