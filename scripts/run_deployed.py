"""Run an exported Controller policy in plain MuJoCo (no Warp), as the robot's computer would.

    python scripts/run_deployed.py --policy P.pt [--sidecar P.json] --vx 0.3 --seconds 10 [--video out.mp4]

Commands are constant: velocities from --vx/--vy/--wz, front feet at the sidecar's neutral targets
moved by --foot-offset (the same offset for both feet, base frame, m).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.deploy.runner import run_episode  # noqa: E402
from helom.deploy.sidecar import read_sidecar  # noqa: E402
from helom.model.scene import SceneConfig, build_scene  # noqa: E402


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", type=Path, required=True, help="TorchScript policy (.pt)")
    p.add_argument("--sidecar", type=Path, default=None, help="JSON sidecar (default: the policy's .json)")
    p.add_argument("--vx", type=float, default=0.0, help="forward velocity command (m/s)")
    p.add_argument("--vy", type=float, default=0.0, help="lateral velocity command (m/s)")
    p.add_argument("--wz", type=float, default=0.0, help="yaw rate command (rad/s)")
    p.add_argument("--foot-offset", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("DX", "DY", "DZ"))
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--video", type=Path, default=None, help="write a .mp4 (or .gif) of the rollout")
    p.add_argument("--width", type=int, default=480)
    p.add_argument("--height", type=int, default=360)
    p.add_argument("--log", type=Path, default=None, help="save the episode log as .npz")
    p.add_argument("--no-model-check", action="store_true", help="run even if timestep/gains differ")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    sidecar = read_sidecar(args.sidecar or args.policy.with_suffix(".json"))
    mjm = build_scene(SceneConfig(with_object=False))
    command = np.array(sidecar.command_default, dtype=np.float64)
    layout = sidecar.command_layout
    for name, value in (("vx", args.vx), ("vy", args.vy), ("wz", args.wz)):
        if name in layout:
            command[layout.index(name)] = value
        elif value != 0.0:
            raise SystemExit(f"--{name}: the policy's command layout {layout} has no {name!r}")
    for foot in ("p_lf_", "p_rf_"):
        for axis, off in zip("xyz", args.foot_offset, strict=True):
            if foot + axis in layout:
                command[layout.index(foot + axis)] += off

    log = run_episode(mjm, args.policy, sidecar, command, args.seconds, check_model=not args.no_model_check)
    v = log.base_lin_vel[1:]
    print(f"command: {dict(zip(layout, np.round(command, 4).tolist(), strict=True))}")
    print(f"seconds: {log.time[-1]:.2f}  forward distance: {log.forward_distance():.3f} m")
    print(
        f"mean base-frame velocity: vx {v[:, 0].mean():.3f} vy {v[:, 1].mean():.3f} m/s, "
        f"wz {log.base_ang_vel[1:, 2].mean():.3f} rad/s"
    )
    print(f"fell at t = {log.time[log.fall_step]:.2f} s" if log.fell else "did not fall")
    if args.log is not None:
        args.log.parent.mkdir(parents=True, exist_ok=True)
        fields = ("time", "qpos", "base_pos", "base_quat", "base_lin_vel", "base_ang_vel", "feet_pos")
        np.savez(
            args.log,
            commands=log.commands,
            actions=log.actions,
            obs=log.obs,
            **{k: getattr(log, k) for k in fields},
        )
        print(f"log: {args.log}")
    if args.video is not None:
        from helom.render import render_rollout, save_video

        frames = render_rollout(
            mjm,
            log.qpos,
            camera={"trackbody": "base", "distance": 2.0, "elevation": -20.0},
            width=args.width,
            height=args.height,
        )
        print(f"video: {save_video(args.video, frames, fps=sidecar.control_rate_hz)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
