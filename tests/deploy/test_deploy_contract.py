"""docs/DEPLOY.md implemented from the document alone, run on the committed Controller in plain MuJoCo.

`DocController` uses only json, numpy, mujoco and torch and the sidecar's fields, as DEPLOY.md
describes them (it must not import helom.deploy); its trajectory must match helom.deploy's runner.
"""

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")
ROOT = Path(__file__).resolve().parents[2]
POLICY = ROOT / "assets" / "checkpoints" / "controller" / "policy.pt"
SCENE = ROOT / "assets" / "daisy" / "scene.xml"


class DocController:
    """DEPLOY.md, sections "Observation", "History", "Action" and "Start"."""

    def __init__(self, model: mujoco.MjModel, sidecar: dict, policy) -> None:
        env = sidecar["env"]
        self.m, self.env, self.policy = model, env, policy
        base = model.joint(env["base_joint"])
        self.qa, self.da = int(base.qposadr[0]), int(base.dofadr[0])
        jids = [model.joint(n).id for n in env["joint_names"]]
        self.jq = model.jnt_qposadr[jids]
        self.jd = model.jnt_dofadr[jids]
        # the position actuator of each joint (transmission = that joint)
        self.act = np.array([int(np.flatnonzero(model.actuator_trnid[:, 0] == j)[0]) for j in jids])
        self.q0 = np.array(env["default_joint_pos"])
        self.scale = np.concatenate([np.broadcast_to(t["scale"], (t["size"],)) for t in env["observation"]])
        self.a_scale = np.broadcast_to(env["action_scale"], (len(jids),))
        self.H = env["history_length"]

    def start(self, d: mujoco.MjData) -> None:
        st = self.env["start"]
        mujoco.mj_resetData(self.m, d)
        d.qpos[self.qa : self.qa + 3] = st["base_pos"]
        d.qpos[self.qa + 3 : self.qa + 7] = st["base_quat"]
        d.qpos[self.jq] = st["joint_pos"]
        d.qvel[:] = 0.0
        d.ctrl[self.act] = self.q0  # targets = default_joint_pos
        self.last_action = np.zeros(len(self.jq))
        self.history = None  # filled with the first observation
        mujoco.mj_forward(self.m, d)

    def observation(self, d: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        quat = d.qpos[self.qa + 3 : self.qa + 7] / np.linalg.norm(d.qpos[self.qa + 3 : self.qa + 7])
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, quat)  # world from base
        raw = {
            "base_ang_vel": d.qvel[self.da + 3 : self.da + 6],
            "projected_gravity": R.reshape(3, 3).T @ np.array([0.0, 0.0, -1.0]),
            "joint_pos": d.qpos[self.jq] - self.q0,
            "joint_vel": d.qvel[self.jd],
            "last_action": self.last_action,
            "command": command,
        }
        obs = np.concatenate([raw[t["name"]] for t in self.env["observation"]]) * self.scale
        if self.env["obs_clip"] > 0:
            obs = np.clip(obs, -self.env["obs_clip"], self.env["obs_clip"])
        return obs.astype(np.float32)

    def step(self, d: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        obs = self.observation(d, command)
        if self.history is None:
            self.history = np.repeat(obs[None], self.H, axis=0)
        else:
            self.history = np.concatenate([self.history[1:], obs[None]])  # oldest first, newest last
        with torch.inference_mode():
            a = self.policy(torch.from_numpy(obs)[None], torch.from_numpy(self.history)[None])
        a = np.clip(a.numpy()[0].astype(np.float64), -self.env["action_clip"], self.env["action_clip"])
        d.ctrl[self.act] = self.q0 + self.a_scale * a  # held for physics_substeps steps
        self.last_action = a
        for _ in range(self.env["physics_substeps"]):
            mujoco.mj_step(self.m, d)
        return a


@pytest.fixture(scope="module")
def setup():
    if not POLICY.is_file():
        pytest.skip(f"{POLICY} not committed")
    sidecar = json.loads(POLICY.with_suffix(".json").read_text())
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    policy = torch.jit.load(str(POLICY), map_location="cpu").eval()
    return model, sidecar, policy


def test_sidecar_says_what_the_doc_names(setup):
    model, sidecar, _ = setup
    env = sidecar["env"]
    doc = (ROOT / "docs" / "DEPLOY.md").read_text()
    for key in (*env, *env["start"], *sidecar["policy"]):
        assert f"`{key}`" in doc, f"docs/DEPLOY.md does not describe sidecar field {key!r}"
    assert model.opt.timestep == env["physics_dt"]
    assert env["control_rate_hz"] * env["physics_substeps"] * env["physics_dt"] == pytest.approx(1.0)
    # command_default: the commanded feet relative to the base body origin, in the base frame, with the
    # joints at default_joint_pos and the base at its start pose (DEPLOY.md "Command")
    ctl = DocController(model, sidecar, None)
    d = mujoco.MjData(model)
    ctl.start(d)
    d.qpos[ctl.jq] = env["default_joint_pos"]
    mujoco.mj_kinematics(model, d)
    body = model.jnt_bodyid[model.joint(env["base_joint"]).id]
    assert model.body(body).name == env["base_body"]
    R = d.xmat[body].reshape(3, 3)
    feet = [R.T @ (d.site_xpos[model.site(s).id] - d.xpos[body]) for s in env["commanded_feet"]]
    layout = env["command_layout"]
    got = [env["command_default"][layout.index(f"p_{f}_{x}")] for f in ("lf", "rf") for x in "xyz"]
    np.testing.assert_allclose(got, np.concatenate(feet), atol=1e-6)


def test_doc_implementation_matches_deployed_trajectory(setup):
    model, sidecar, policy = setup
    env = sidecar["env"]
    command = np.array(env["command_default"])
    layout = env["command_layout"]
    command[layout.index("vx")] = 0.25
    command[layout.index("wz")] = 0.3
    command[layout.index("p_lf_z")] += 0.05
    seconds, steps = 2.0, int(2.0 * env["control_rate_hz"])

    ctl = DocController(model, sidecar, policy)
    d = mujoco.MjData(model)
    ctl.start(d)
    qpos, actions = [d.qpos.copy()], []
    for _ in range(steps):
        actions.append(ctl.step(d, command))
        qpos.append(d.qpos.copy())
    qpos, actions = np.array(qpos), np.array(actions)

    from helom.deploy.runner import run_episode  # the reference; the implementation above does not use it

    ref = run_episode(model, POLICY, POLICY.with_suffix(".json"), command, seconds)
    assert ref.qpos.shape == qpos.shape and not ref.fell
    np.testing.assert_allclose(actions, ref.actions, atol=1e-5)
    np.testing.assert_allclose(qpos, ref.qpos, atol=1e-5)
    # and it walked: forward and turning left (0.25 m/s and 0.3 rad/s for 2 s)
    w, x, y, z = qpos[-1, ctl.qa + 3 : ctl.qa + 7]
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    assert ref.forward_distance() > 0.15 and yaw > 0.3
