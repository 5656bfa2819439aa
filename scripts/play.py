"""Watch a trained policy: a Controller (velocity and front-foot commands) or a Planner (object, target).

    python scripts/play.py assets/checkpoints/controller --vx 0.3 --wz 0.2
    python scripts/play.py assets/checkpoints/planner --object box --size 0.4 0.35 0.5 --target 1 0.5 45
    python scripts/play.py assets/checkpoints/controller --steps 250 --video runs/play/walk.mp4

POLICY is an export folder or its policy.pt; the sidecar beside it (policy.json) says which kind it
is. With a display (DISPLAY or WAYLAND_DISPLAY set, or macOS) the MuJoCo viewer opens; without one,
or with --video / --no-viewer, the rollout is rendered to an mp4 (helom.render: EGL, OSMesa or
Warp's renderer). --steps bounds the run (control steps of 20 ms; the viewer otherwise runs until
closed, a video is 10 s).

Controller: plain MuJoCo (helom.deploy, as on the robot's computer) on assets/daisy/scene.xml,
from the home stance. In the viewer the keyboard changes the command: Up / Down arrows v_x
+-0.05 m/s, Left / Right arrows w_z +-0.1 rad/s, ',' / '.' v_y +-0.05 m/s, Home: stop (zero
velocities); the front feet stay at --foot-offset from their neutral targets.
Planner: the batched simulator (Warp, one world, --device) pushing the object of --object / --size /
--mass to --target (dx forward, dy left in m, dyaw in deg, in the robot's start frame), driven by
its Controller (the planner sidecar's, or --controller); the viewer replays the recorded rollout.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom import REPO_ROOT  # noqa: E402

SCENE_XML = REPO_ROOT / "assets" / "daisy" / "scene.xml"
VIDEO_FPS = 25.0
KEY_UP, KEY_DOWN, KEY_LEFT, KEY_RIGHT, KEY_HOME = 265, 264, 263, 262, 268  # GLFW key codes


def has_display() -> bool:
    return sys.platform == "darwin" or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def resolve_policy(path: Path) -> tuple[Path, dict, str]:
    """(policy.pt, its sidecar as a dict, "controller" or "planner")."""
    pt = path
    if path.is_dir():  # an export folder, or a run folder with export/ (a landed training run)
        pt = path / "policy.pt" if (path / "policy.pt").is_file() else path / "export" / "policy.pt"
    side = pt.with_suffix(".json")
    if not pt.is_file():
        raise SystemExit(f"play.py: {pt}: no policy file")
    if not side.is_file():
        raise SystemExit(f"play.py: {side}: no sidecar beside the policy (it says which kind it is)")
    info = json.loads(side.read_text())
    env = info.get("env", {})
    if "controller" in env and "action_layout" in env:
        return pt, info, "planner"
    if "joint_names" in env and "command_layout" in env:
        return pt, info, "controller"
    raise SystemExit(f"play.py: {side}: neither a Controller nor a Planner sidecar (env fields)")


class KeyCommands:
    """The Controller command, changed by viewer key presses (GLFW codes)."""

    STEPS = {
        KEY_UP: ("vx", 0.05),
        KEY_DOWN: ("vx", -0.05),
        ord(","): ("vy", 0.05),
        ord("."): ("vy", -0.05),
        KEY_LEFT: ("wz", 0.1),
        KEY_RIGHT: ("wz", -0.1),
    }

    def __init__(self, command: np.ndarray, layout: list[str]) -> None:
        self.command = np.array(command, dtype=np.float64)
        self.col = {name: layout.index(name) for name in ("vx", "vy", "wz")}

    def press(self, key: int) -> None:
        if key == KEY_HOME:
            self.command[list(self.col.values())] = 0.0
        elif key in self.STEPS:
            name, step = self.STEPS[key]
            self.command[self.col[name]] = round(self.command[self.col[name]] + step, 6)
        else:
            return
        print(
            "command v_x {:+.2f} v_y {:+.2f} w_z {:+.2f}".format(
                *(self.command[c] for c in self.col.values())
            )
        )


def controller_command(sidecar, args) -> np.ndarray:
    cmd = np.array(sidecar.command_default, dtype=np.float64)
    lay = list(sidecar.command_layout)
    for name in ("vx", "vy", "wz"):
        cmd[lay.index(name)] = getattr(args, name)
    for foot in ("lf", "rf"):
        for axis, off in zip("xyz", args.foot_offset, strict=True):
            cmd[lay.index(f"p_{foot}_{axis}")] += off
    return cmd


def play_controller(pt: Path, args, viewer: bool):
    import mujoco

    from helom.deploy.runner import DeployedController, load_policy, run_episode
    from helom.deploy.sidecar import read_sidecar

    sidecar = read_sidecar(pt.with_suffix(".json"))
    mjm = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    command = controller_command(sidecar, args)
    if not viewer:
        steps = args.steps if args.steps is not None else int(10 * sidecar.control_rate_hz)
        log = run_episode(mjm, pt, sidecar, command, steps / sidecar.control_rate_hz)
        print(f"{len(log.actions)} steps: moved {log.forward_distance():.2f} m forward, fell: {log.fell}")
        cam = dict(trackbody="base", distance=1.8, azimuth=135.0, elevation=-20.0)
        return write_video(mjm, log.qpos, sidecar.control_rate_hz, cam, args)

    import mujoco.viewer

    ctrl = DeployedController(mjm, load_policy(pt), sidecar)
    keys = KeyCommands(command, list(sidecar.command_layout))
    d = mujoco.MjData(mjm)
    mujoco.mj_resetDataKeyframe(mjm, d, mjm.key("home").id)
    mujoco.mj_forward(mjm, d)
    with mujoco.viewer.launch_passive(mjm, d, key_callback=keys.press) as v:
        k = 0
        while v.is_running() and (args.steps is None or k < args.steps):
            t0 = time.monotonic()
            with v.lock():
                ctrl.step(d, keys.command)
            v.sync()
            k += 1
            time.sleep(max(0.0, sidecar.control_dt - (time.monotonic() - t0)))
    return None


def play_planner(pt: Path, info: dict, args, viewer: bool):
    from helom.envs.planner import trained_friction_combine
    from helom.envs.planner_train import load_frozen_policy
    from helom.figures.push import CYLINDER_SHAPE, Scenario, make_env, run_push

    ctl_path = args.controller or REPO_ROOT / info["env"]["controller"]["source"]
    planner = load_frozen_policy(pt, args.device, "planner")
    controller = load_frozen_policy(ctl_path, args.device, "controller")
    size = tuple(args.size)
    if args.object == CYLINDER_SHAPE:
        size = (size[0], size[0], size[2])  # (diameter, diameter, height)
    scenario = Scenario(
        "play",
        f"{args.object}, play.py",
        shape=args.object,
        size=size,
        mass=args.mass,
        target=tuple(args.target),
    )
    env = make_env(controller, 1, args.device, args.seed, friction_combine=trained_friction_combine(planner))
    steps = args.steps if args.steps is not None else int(round(10.0 / env.dt))
    rec = run_push(env, planner, [scenario], steps * env.dt, progress_bar=False, desc="play")[0]
    s = rec.summary()
    dist = f"{s['start_distance_m']:.2f} -> {s['final_distance_m']:.2f} m"
    print(
        f"{len(rec.qpos) - 1} steps ({s['end']}): object {dist} from its target, yaw error "
        f"{s['final_yaw_error_deg']:.0f} deg"
    )
    mjm = env.inner.sim.mjm
    if not viewer:
        from helom.figures.marks import framing_camera, render_states

        frames = render_states(
            mjm,
            rec,
            list(_video_rows(len(rec.qpos), 1 / env.dt)),
            args.width,
            args.height,
            cam=framing_camera(rec),
            paths=False,
        )
        return _save(np.stack(frames), args, "planner")
    _replay(mjm, rec, env.dt)
    return None


def _replay(mjm, rec, dt: float) -> None:
    """The recorded planner rollout in the viewer, in real time, with the target drawn on the floor."""
    import mujoco
    import mujoco.viewer

    from helom.figures.marks import model_for, target_mark

    m = model_for(mjm, rec)
    d = mujoco.MjData(m)
    mark = target_mark(rec)
    with mujoco.viewer.launch_passive(m, d) as v:
        g = v.user_scn.geoms[0]
        kind = mujoco.mjtGeom.mjGEOM_CYLINDER if mark.kind == "cylinder" else mujoco.mjtGeom.mjGEOM_BOX
        c, sn = np.cos(mark.yaw), np.sin(mark.yaw)
        rot = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]]).ravel()
        mujoco.mjv_initGeom(
            g, kind, np.array(mark.size), np.array(mark.pos), rot, np.array(mark.rgba, np.float32)
        )
        v.user_scn.ngeom = 1
        for q in rec.qpos:
            if not v.is_running():
                break
            d.qpos[:] = q
            mujoco.mj_forward(m, d)
            v.sync()
            time.sleep(dt)


def _video_rows(n: int, rate_hz: float) -> range:
    return range(0, n, max(int(round(rate_hz / VIDEO_FPS)), 1))


def write_video(mjm, qpos: np.ndarray, rate_hz: float, camera, args) -> Path:
    from helom.render import render_rollout

    rows = list(_video_rows(len(qpos), rate_hz))
    frames = render_rollout(mjm, qpos[rows], camera=camera, width=args.width, height=args.height)
    return _save(frames, args, "controller", rate_hz / max(int(round(rate_hz / VIDEO_FPS)), 1))


def _save(frames: np.ndarray, args, kind: str, fps: float = VIDEO_FPS) -> Path:
    from helom.render import save_video

    out = args.video or REPO_ROOT / "runs" / "play" / f"{kind}.mp4"
    path = save_video(out, frames, fps=fps)
    print(f"wrote {path} ({len(frames)} frames)")
    return path


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("policy", type=Path, help="export folder or policy.pt (with policy.json beside it)")
    p.add_argument(
        "--steps",
        type=int,
        default=None,
        help="control steps to run (default: viewer until closed, video 10 s)",
    )
    p.add_argument("--video", type=Path, default=None, help="write this mp4 instead of opening the viewer")
    p.add_argument("--no-viewer", action="store_true", help="never open the viewer (mp4 to runs/play/)")
    p.add_argument("--width", type=int, default=480)
    p.add_argument("--height", type=int, default=360)
    g = p.add_argument_group("controller commands (base frame)")
    g.add_argument("--vx", type=float, default=0.0, help="forward velocity (m/s)")
    g.add_argument("--vy", type=float, default=0.0, help="leftward velocity (m/s)")
    g.add_argument("--wz", type=float, default=0.0, help="yaw rate (rad/s)")
    g.add_argument(
        "--foot-offset",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("DX", "DY", "DZ"),
        help="both front feet moved from their neutral targets (m)",
    )
    g = p.add_argument_group("planner scene")
    g.add_argument("--object", choices=("box", "cylinder"), default="box")
    g.add_argument(
        "--size",
        type=float,
        nargs=3,
        default=(0.40, 0.35, 0.50),
        metavar=("X", "Y", "Z"),
        help="full extents (m); a cylinder uses X as its diameter",
    )
    g.add_argument("--mass", type=float, default=8.0, help="object mass (kg)")
    g.add_argument(
        "--target",
        type=float,
        nargs=3,
        default=(1.0, 0.0, 0.0),
        metavar=("DX", "DY", "DYAW"),
        help="object displacement in the robot's start frame (m, m, deg)",
    )
    g.add_argument("--controller", type=Path, default=None, help="controller policy (default: the planner's)")
    g.add_argument("--device", default="cpu", help="Warp/torch device of the planner's simulator")
    g.add_argument("--seed", type=int, default=0)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    pt, info, kind = resolve_policy(args.policy)
    viewer = args.video is None and not args.no_viewer and has_display()
    if kind == "controller":
        play_controller(pt, args, viewer)
    else:
        play_planner(pt, info, args, viewer)
    return 0


if __name__ == "__main__":
    sys.exit(main())
