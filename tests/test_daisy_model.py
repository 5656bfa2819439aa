"""The Daisy MJCF against HEBI's descriptions (plain MuJoCo, no Warp)."""

import math
import re

import mujoco
import numpy as np
import pytest

from helom import DAISY_XML
from helom.model.daisy import JOINT_NAMES, build_daisy_xml
from helom.model.scene import ModelError, SceneConfig, build_scene, load_spec

HEBI_ORDER = [f"L{n}_{j}" for n in range(1, 7) for j in ("J1_base", "J2_shoulder", "J3_elbow")]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(DAISY_XML))


def test_mass_and_joints(model):
    assert 20.0 <= model.body_subtreemass[1] <= 21.0
    hinges = [
        model.joint(j).name for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    ]
    assert hinges == HEBI_ORDER == list(JOINT_NAMES)
    assert [model.actuator(i).name for i in range(model.nu)] == HEBI_ORDER
    # each actuator drives the joint of its name, kp=100, kd=2, HEBI torque limits
    for i in range(model.nu):
        assert model.joint(model.actuator_trnid[i, 0]).name == model.actuator(i).name
        assert model.actuator_gainprm[i, 0] == pytest.approx(100.0)
        assert model.actuator_biasprm[i, 2] == pytest.approx(-2.0)
        limit = 38.0 if "shoulder" in model.actuator(i).name else 20.0
        np.testing.assert_allclose(model.actuator_forcerange[i], [-limit, limit])
    speed = model.numeric("joint_speed_limit").data
    np.testing.assert_allclose(speed, [1.571 if "shoulder" in n else 3.142 for n in HEBI_ORDER])


def test_joint_limits(model):
    for n in range(1, 7):
        left = n % 2 == 1
        np.testing.assert_allclose(model.joint(f"L{n}_J1_base").range, [-math.pi / 2, math.pi / 2], atol=1e-5)
        sh = [-math.pi / 2, math.pi / 4] if left else [-math.pi / 4, math.pi / 2]
        el = [-math.pi, 0.0] if left else [0.0, math.pi]
        np.testing.assert_allclose(model.joint(f"L{n}_J2_shoulder").range, sh, atol=1e-5)
        np.testing.assert_allclose(model.joint(f"L{n}_J3_elbow").range, el, atol=1e-5)


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    t = np.eye(4)
    t[:2, :2] = [[c, -s], [s, c]]
    return t


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    t = np.eye(4)
    t[1:3, 1:3] = [[c, -s], [s, c]]
    return t


def _tr(x, y, z):
    t = np.eye(4)
    t[:3, 3] = [x, y, z]
    return t


def hrdf_foot(leg: int, q: np.ndarray) -> np.ndarray:
    """Foot position in the body frame by chaining the HRDF elements of Daisy.hrdf / daisyLeg-*.hrdf."""
    yaw = {1: 1, 2: -1, 3: 3, 4: -3, 5: 5, 6: -5}[leg] * math.pi / 6
    radius = 0.1875 if leg in (3, 4) else 0.2375
    roll = -math.pi / 2 if leg % 2 == 1 else math.pi / 2  # X5HeavyLeftInside / RightInside
    bracket_y = -0.0225 if leg % 2 == 1 else 0.0225

    def x8(angle):  # actuator: rotate about local z, output 0.045 m along z
        return _rz(angle) @ _tr(0, 0, 0.045)

    def x5_link(ext, twist):
        return _tr(ext, -0.02 * math.sin(twist), 0.02 * (1 + math.cos(twist))) @ _rx(twist)

    t = _rz(yaw) @ _tr(radius, 0, 0)
    t = t @ x8(q[0]) @ _tr(0, bracket_y, 0.055) @ _rx(roll)
    t = t @ x8(q[1]) @ x5_link(0.325, math.pi) @ x8(q[2]) @ x5_link(0.325, 0.0)
    return t[:3, 3]


def test_forward_kinematics_matches_hrdf(model):
    d = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for trial in range(4):
        d.qpos[:] = 0
        d.qpos[3] = 1
        if trial == 0:  # the home stance
            d.qpos[7:] = model.key_ctrl[0]
        else:
            lo, hi = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
            d.qpos[7:] = rng.uniform(lo, hi)
        mujoco.mj_kinematics(model, d)
        for leg in range(1, 7):
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"L{leg}_foot")
            q = d.qpos[7 + 3 * (leg - 1) : 10 + 3 * (leg - 1)]
            np.testing.assert_allclose(d.site_xpos[sid], hrdf_foot(leg, q), atol=1e-6)


def test_home_stance_is_hebi_demo_stance(model):
    d = mujoco.MjData(model)
    d.qpos[:] = 0.0
    d.qpos[3], d.qpos[7:] = 1.0, model.key_ctrl[0]
    mujoco.mj_kinematics(model, d)
    for leg in range(1, 7):
        p = d.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"L{leg}_foot")]
        assert np.linalg.norm(p[:2]) == pytest.approx(0.55, abs=1e-5)
        assert p[2] == pytest.approx(-0.21, abs=1e-5)


def test_stands_five_seconds_under_pd():
    m = build_scene(SceneConfig(with_object=False))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    h0 = d.qpos[2]
    kp, kd = 100.0, 2.0
    limits = np.abs(m.actuator_forcerange[:, 1])
    worst = 0.0
    for _ in range(int(5.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
        # the unclamped PD torque, so saturation cannot hide a violation
        tau = kp * (d.ctrl - d.qpos[7:]) - kd * d.qvel[6:]
        worst = max(worst, float(np.max(np.abs(tau) / limits)))
    assert abs(d.qpos[2] - h0) < 0.02
    assert worst < 1.0
    feet = {m.geom(c.geom[i]).name for c in d.contact[: d.ncon] for i in (0, 1)}
    assert {f"L{n}_foot" for n in range(1, 7)} <= feet and "chassis" not in feet


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def mjcf_diff(a: str, b: str, rel: float = 1e-5, abs_: float = 1e-6) -> str | None:
    """Where two MJCF texts differ beyond `rel`/`abs_` in a number or at all in the text around them.

    The settled `home` keyframe comes from 3 s of simulation: its last printed digits (and values
    near 0, e.g. -2.3e-16 vs -1.4e-16) depend on the CPU's floating point, so numbers are compared
    with a tolerance and everything else exactly.
    """
    text_a, text_b = _NUMBER.split(a), _NUMBER.split(b)
    num_a, num_b = _NUMBER.findall(a), _NUMBER.findall(b)
    if len(num_a) != len(num_b):
        return f"{len(num_a)} vs {len(num_b)} numbers"
    if text_a != text_b:
        i = next(i for i, (x, y) in enumerate(zip(text_a, text_b, strict=True)) if x != y)
        return f"text differs: {text_a[i][:60]!r} vs {text_b[i][:60]!r}"
    for i, (x, y) in enumerate(zip(num_a, num_b, strict=True)):
        if not math.isclose(float(x), float(y), rel_tol=rel, abs_tol=abs_):
            return f"number {i} differs: {x} vs {y} after {text_a[i][-60:]!r}"
    return None


def test_mjcf_diff_tolerates_digits_only():
    base = '<key qpos="0 0 0.218981 -2.34954e-16"/>'
    assert mjcf_diff(base, '<key qpos="0 0 0.218982 -1.36855e-16"/>') is None
    assert "number 2" in mjcf_diff(base, '<key qpos="0 0 0.2191 -1.36855e-16"/>')
    assert "text differs" in mjcf_diff(base, '<key qvel="0 0 0.218981 -2.34954e-16"/>')


def test_scene_xml_stands_five_seconds():
    """assets/daisy/scene.xml (Menagerie convention: includes daisy.xml) with plain MuJoCo only."""
    m = mujoco.MjModel.from_xml_path(str(DAISY_XML.parent / "scene.xml"))
    assert m.nlight >= 1 and mujoco.mjtTexture.mjTEXTURE_SKYBOX in list(m.tex_type)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    h0 = d.qpos[2]
    for _ in range(int(5.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert abs(d.qpos[2] - h0) < 0.02 and np.abs(d.qvel).max() < 0.05
    pairs = {tuple(sorted((m.geom(c.geom[0]).name, m.geom(c.geom[1]).name))) for c in d.contact[: d.ncon]}
    assert {(f"L{n}_foot", "floor") for n in range(1, 7)} <= pairs
    assert all("chassis" not in p for p in pairs)


def test_committed_xml_is_generated(tmp_path):
    from scripts.build_daisy import generate

    diff = mjcf_diff(generate(), DAISY_XML.read_text())
    assert diff is None, f"assets/daisy/daisy.xml is stale ({diff}): run scripts/build_daisy.py"


def test_bad_mjcf_names_the_file(tmp_path):
    missing = tmp_path / "nope.xml"
    with pytest.raises(ModelError, match="nope.xml: MJCF file not found"):
        load_spec(missing)
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><geom type='sphere'/></body></worldbody")
    with pytest.raises(ModelError, match="bad.xml: not a valid MJCF"):
        build_scene(SceneConfig(robot_xml=bad))
    nokey = tmp_path / "nokey.xml"
    nokey.write_text(build_daisy_xml())
    with pytest.raises(ModelError, match="keyframe named 'home'"):
        build_scene(SceneConfig(robot_xml=nokey))
