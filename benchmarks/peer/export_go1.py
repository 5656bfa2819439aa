"""Write assets/go1/ from mjlab's own Go1 flat velocity scene (run in an environment with mjlab 1.6.0).

    python -m venv .venv_mjlab && .venv_mjlab/bin/pip install mjlab==1.6.0
    .venv_mjlab/bin/python benchmarks/peer/export_go1.py

It builds mjlab's `Mjlab-Velocity-Flat-Unitree-Go1` environment (one world, CPU), takes the scene spec
mjlab compiles (robot with its actuators and collision settings, the ground plane, the foot contact
sensors), writes the simulation options mjlab applies after compiling into its <option>, and saves:

    assets/go1/go1_velocity_flat.xml   that scene (what this project's side of the benchmark loads)
    assets/go1/go1.xml                 mjlab's Go1 MJCF, unchanged
    assets/go1/meshes/*.stl.xz         its meshes, xz-compressed (10 MB -> 2 MB: the GPU calls carry the
                                       repository, 64 MiB a call); go1_model.py decompresses them in memory
    assets/go1/LICENSE                 mjlab's licence (Apache-2.0), under which these files come

Then it recompiles the written XML with mjlab's MuJoCo and compares the model with the one mjlab simulates
(it fails on any difference above float rounding), and checks task_config.py's numbers against mjlab's
configuration. It imports nothing from this project but task_config.py (pure Python).
"""

from __future__ import annotations

import argparse
import lzma
import math
import re
import shutil
import sys
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from task_config import FEET, JOINTS, Go1TaskConfig  # noqa: E402

TASK = "Mjlab-Velocity-Flat-Unitree-Go1"
OPTION_FIELDS = (
    "timestep",
    "impratio",
    "tolerance",
    "ls_tolerance",
    "gravity",
    "integrator",
    "cone",
    "jacobian",
    "solver",
    "iterations",
    "ls_iterations",
    "ccd_iterations",
)
COMPARED = (
    "body_mass",
    "body_ipos",
    "body_iquat",
    "body_inertia",
    "body_pos",
    "body_quat",
    "jnt_range",
    "jnt_type",
    "dof_armature",
    "dof_damping",
    "dof_frictionloss",
    "geom_type",
    "geom_size",
    "geom_pos",
    "geom_quat",
    "geom_friction",
    "geom_solref",
    "geom_solimp",
    "geom_condim",
    "geom_priority",
    "geom_contype",
    "geom_conaffinity",
    "site_pos",
    "actuator_trnid",
    "actuator_gainprm",
    "actuator_biasprm",
    "actuator_forcerange",
    "actuator_forcelimited",
    "sensor_type",
    "sensor_objid",
    "sensor_refid",
    "sensor_adr",
    "sensor_intprm",
    "key_qpos",
    "key_ctrl",
)


def build_mjlab_env():
    import mjlab.tasks  # noqa: F401  (registers the tasks)
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.tasks.registry import load_env_cfg

    cfg = load_env_cfg(TASK)
    cfg.scene.num_envs = 1
    return cfg, ManagerBasedRlEnv(cfg=cfg, device="cpu")


def scene_xml(env) -> str:
    """mjlab's scene spec as MJCF, with the options mjlab sets on the compiled model."""
    spec = env.scene.spec.copy()
    opt = env.sim.mj_model.opt
    for name in OPTION_FIELDS:
        value = getattr(opt, name)
        setattr(spec.option, name, value.copy() if isinstance(value, np.ndarray) else value)
    # MuJoCo 3.11's to_xml writes the scene's unnamed top default as an empty <default/>, which its own
    # parser then rejects ("empty class name"); it holds nothing, so it is dropped.
    xml = spec.to_xml().replace("\n    <default/>\n", "\n", 1)
    xml = _full_precision_gains(xml, env.sim.mj_model)
    header = (
        f"<!-- {TASK} scene of mjlab 1.6.0 (Apache-2.0, see LICENSE beside this file), written by\n"
        "     benchmarks/peer/export_go1.py from the spec mjlab compiles, with the <option> values mjlab\n"
        "     applies to the compiled model. Meshes: meshes/NAME.stl.xz (benchmarks/peer/go1_model.py). -->\n"
    )
    return header + xml


def _full_precision_gains(xml: str, m: mujoco.MjModel) -> str:
    """to_xml prints 6 significant digits; the PD gains (kp from reflected inertia, about 15.895243) then
    differ by 3e-6 relative. Write gainprm / biasprm of every actuator with all digits."""

    def fmt(v: np.ndarray) -> str:
        v = list(v)
        while len(v) > 1 and v[-1] == 0.0:
            v.pop()
        return " ".join(repr(float(x)) for x in v)

    for i in range(m.nu):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i)
        pattern = re.compile(rf'(<general name="{re.escape(name)}"[^>]*?) gainprm="[^"]*" biasprm="[^"]*"')
        repl = rf'\1 gainprm="{fmt(m.actuator_gainprm[i])}" biasprm="{fmt(m.actuator_biasprm[i])}"'
        xml, n = pattern.subn(repl, xml)
        if n != 1:
            raise SystemExit(f"export_go1.py: actuator {name!r} not found once in the written XML ({n})")
    return xml


def mesh_files(xml_dir: Path) -> list[Path]:
    return sorted((xml_dir / "assets").glob("*.stl"))


def compile_written(xml: str, meshes: list[Path]) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(xml, {p.name: p.read_bytes() for p in meshes})


def compare_models(ref: mujoco.MjModel, got: mujoco.MjModel) -> list[str]:
    problems = []
    for name in ("nq", "nv", "nu", "nbody", "ngeom", "nsite", "nsensor", "nsensordata", "nkey"):
        if getattr(ref, name) != getattr(got, name):
            problems.append(f"{name}: mjlab {getattr(ref, name)}, written {getattr(got, name)}")
    if problems:
        return problems
    for name in COMPARED:
        a, b = np.asarray(getattr(ref, name), float), np.asarray(getattr(got, name), float)
        if a.shape != b.shape or not np.allclose(a, b, rtol=2e-6, atol=1e-8):
            err = np.max(np.abs(a - b)) if a.shape == b.shape else "shape"
            problems.append(f"{name}: max difference {err}")
    for name in OPTION_FIELDS:
        a, b = np.asarray(getattr(ref.opt, name), float), np.asarray(getattr(got.opt, name), float)
        if not np.allclose(a, b, rtol=1e-9):
            problems.append(f"opt.{name}: mjlab {a}, written {b}")
    return problems


def check_task_config(cfg, env) -> list[str]:
    """task_config.py against mjlab's configuration of the task."""
    t = Go1TaskConfig()
    problems: list[str] = []

    def same(what: str, ours, theirs) -> None:
        if not np.allclose(np.asarray(ours, float), np.asarray(theirs, float), rtol=1e-6, atol=1e-9):
            problems.append(f"{what}: task_config {ours}, mjlab {theirs}")

    same("decimation", t.decimation, cfg.decimation)
    same("episode_length_s", t.episode_length_s, cfg.episode_length_s)
    same("max_episode_length", t.max_episode_length, env.max_episode_length)
    same("njmax", t.njmax, cfg.sim.njmax)
    same("nconmax", t.nconmax, env.sim.wp_data.naconmax)  # one world
    robot = env.scene["robot"]
    names = tuple(n.split("/")[-1] for n in robot.joint_names)
    if names != JOINTS:
        problems.append(f"joint order: task_config {JOINTS}, mjlab {names}")
    scale = env.action_manager.get_term("joint_pos")._scale[0].cpu().numpy()
    m = env.sim.mj_model
    jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "robot/" + j) for j in JOINTS]
    act = [int(np.nonzero(m.actuator_trnid[:, 0] == j)[0][0]) for j in jid]
    ours = t.action_scale_factor * m.actuator_forcerange[act, 1] / m.actuator_gainprm[act, 0]
    same("action scale", ours, scale)
    lo, hi = m.jnt_range[jid, 0], m.jnt_range[jid, 1]
    mid, half = (lo + hi) / 2, (hi - lo) / 2 * t.soft_joint_pos_limit_factor
    same(
        "soft joint limits", np.stack([mid - half, mid + half], 1), robot.data.soft_joint_pos_limits[0].cpu()
    )
    same("fell_over", t.fell_over_angle, cfg.terminations["fell_over"].params["limit_angle"])
    noise = {k: v.noise.n_max for k, v in cfg.observations["actor"].terms.items() if v.noise is not None}
    for k, v in noise.items():
        same(f"noise.{k}", getattr(t.noise, k), v)
    tw = cfg.commands["twist"]
    c = t.commands
    for k in ("lin_vel_x", "lin_vel_y", "ang_vel_z", "heading"):
        same(f"commands.{k}", getattr(c, k), getattr(tw.ranges, k))
    same("commands.resampling_time", c.resampling_time, tw.resampling_time_range)
    for k in ("rel_standing_envs", "rel_heading_envs", "rel_forward_envs", "heading_control_stiffness"):
        same(f"commands.{k}", getattr(c, k), getattr(tw, k))
    stages = cfg.curriculum["command_vel"].params["velocity_stages"]
    for ours_s, s in zip(t.curriculum, stages, strict=True):
        same(f"curriculum step {s['step']}", ours_s.step, s["step"])
        same(f"curriculum lin_vel_x {s['step']}", ours_s.lin_vel_x, s["lin_vel_x"])
        same(f"curriculum ang_vel_z {s['step']}", ours_s.ang_vel_z, s.get("ang_vel_z", ours_s.ang_vel_z))
    r = t.rewards
    active = {k: v for k, v in cfg.rewards.items() if v.weight != 0.0}
    for k, v in active.items():
        same(f"rewards.w_{k}", getattr(r, f"w_{k}"), v.weight)
    for k in ("track_linear_velocity", "track_angular_velocity", "upright"):
        same(f"rewards.std2_{k}", getattr(r, f"std2_{k}"), active[k].params["std"] ** 2)
    pose = active["pose"].params
    for regime in ("standing", "walking", "running"):
        table = pose[f"std_{regime}"]
        same(f"rewards.pose_std_{regime}", getattr(r, f"pose_std_{regime}"), list(table.values()))
    same("rewards.walking_threshold", r.walking_threshold, pose["walking_threshold"])
    same("rewards.running_threshold", r.running_threshold, pose["running_threshold"])
    for k in ("foot_clearance", "foot_swing_height", "foot_slip", "soft_landing"):
        same(f"rewards.{k} threshold", r.command_threshold, active[k].params["command_threshold"])
    same("rewards.target_height", r.target_height, active["foot_clearance"].params["target_height"])
    ev, e = cfg.events, t.events
    pose_range = ev["reset_base"].params["pose_range"]
    same("events.reset_xy", (-e.reset_xy, e.reset_xy), pose_range["x"])
    same("events.reset_z", e.reset_z, pose_range["z"])
    same("events.reset_yaw", (-e.reset_yaw, e.reset_yaw), pose_range["yaw"])
    same("events.push_interval_s", e.push_interval_s, ev["push_robot"].interval_range_s)
    vr = ev["push_robot"].params["velocity_range"]
    same("events.push_lin", e.push_lin, [vr[k][1] for k in ("x", "y", "z")])
    same("events.push_ang", e.push_ang, [vr[k][1] for k in ("roll", "pitch", "yaw")])
    same("events.foot_friction", e.foot_friction, ev["foot_friction_slide"].params["ranges"])
    same("events.foot_spin_friction", e.foot_spin_friction, ev["foot_friction_spin"].params["ranges"])
    same("events.foot_roll_friction", e.foot_roll_friction, ev["foot_friction_roll"].params["ranges"])
    com = ev["base_com"].params["ranges"]
    same("events.com_offset", e.com_offset, [com[i][1] for i in range(3)])
    same("events.encoder_bias", e.encoder_bias, ev["encoder_bias"].params["bias_range"][1])
    sensor = [s for s in cfg.scene.sensors if s.name == "feet_ground_contact"][0]
    feet = tuple(g.split("_")[0] for g in sensor.primary.pattern)
    if feet != FEET:
        problems.append(f"feet: task_config {FEET}, mjlab {feet}")
    if not math.isclose(env.step_dt, 0.02):
        problems.append(f"step_dt {env.step_dt}")
    return problems


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "assets" / "go1")
    a = p.parse_args(argv)

    import mjlab
    from mjlab.asset_zoo.robots.unitree_go1.go1_constants import GO1_XML

    cfg, env = build_mjlab_env()
    xml = scene_xml(env)
    meshes = mesh_files(GO1_XML.parent)
    problems = compare_models(env.sim.mj_model, compile_written(xml, meshes))
    problems += check_task_config(cfg, env)
    if problems:
        raise SystemExit("export_go1.py: differences from mjlab:\n  " + "\n  ".join(problems))

    out = a.out
    (out / "meshes").mkdir(parents=True, exist_ok=True)
    (out / "go1_velocity_flat.xml").write_text(xml)
    shutil.copyfile(GO1_XML, out / "go1.xml")
    for mesh in meshes:
        (out / "meshes" / (mesh.name + ".xz")).write_bytes(lzma.compress(mesh.read_bytes(), preset=9))
    lic = Path(mjlab.__file__).parent.parent / "mjlab-1.6.0.dist-info" / "licenses" / "LICENSE"
    shutil.copyfile(lic, out / "LICENSE")
    print(f"wrote {out}: scene, go1.xml, {len(meshes)} meshes, LICENSE; model and task config match mjlab")


if __name__ == "__main__":
    main()
