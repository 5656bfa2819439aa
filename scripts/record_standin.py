"""Record the measured-robot stand-in walking under the trained Controller (issue 4, part 6).

    python scripts/record_standin.py --policy assets/checkpoints/controller/policy.pt --seconds 10 --out DIR

A few worlds of ControllerEnv on the CPU with the stand-in attached (helom/sim/standin.py), random
velocity commands redrawn every --hold seconds, front feet at their default (locomotion only, as
the paper's actuator data). One recording per world in docs/LOG_FORMAT.md's format, validated by
helom.sim2real.recording.load_recording: t, q_cmd (the joint targets), q, qd, tau (spring torque
on the link at the last physics substep of each control step) for the walking-leg joints, sampled
at the control rate; meta names the nominal model assets/daisy/daisy.xml. Whole-robot state too, so
that the workflow replays the robot on a floor: base_qpos / base_qvel (free joint), q_other /
qd_other / q_cmd_other for the joints not recorded (meta other_joints), meta floor true with the
scene's ground friction. A world that terminates is cut at its first reset.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mujoco
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.deploy.contract import SidecarError  # noqa: E402
from helom.envs.controller import ControllerEnv, ControllerEnvConfig  # noqa: E402
from helom.envs.policy_driver import PolicyDriver  # noqa: E402
from helom.envs.roles import require_file_role  # noqa: E402
from helom.sim.standin import StandInConfig, attach_standin  # noqa: E402
from helom.sim2real.recording import load_recording, save_recording  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
NOMINAL_MODEL = ROOT / "assets/daisy/daisy.xml"
WALKING_LEGS = ("L3", "L4", "L5", "L6")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", type=Path, default=ROOT / "assets/checkpoints/controller/policy.pt")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--worlds", type=int, default=3)
    ap.add_argument("--hold", type=float, default=2.5, help="seconds between command redraws")
    ap.add_argument("--all-joints", action="store_true", help="record all 18 joints, not the 12 walking ones")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--config", type=str, default="{}", help="StandInConfig overrides as JSON")
    a = ap.parse_args(argv)
    # bad input fails before the env is built, naming the option (nothing is written)
    if not a.policy.is_file():
        sys.exit(f"error: --policy {a.policy}: no such file (an exported controller policy.pt)")
    try:
        require_file_role(a.policy, "controller")
        scfg = StandInConfig(**json.loads(a.config))
    except SidecarError as e:
        sys.exit(f"error: --policy: {e}")
    except (json.JSONDecodeError, TypeError) as e:
        sys.exit(f"error: --config {a.config!r}: expected a JSON object of StandInConfig fields ({e})")

    # domain randomization off: the stand-in is one fixed "robot"; its gains are the nominal ones
    env = ControllerEnv(ControllerEnvConfig(num_envs=a.worlds, device="cpu", seed=a.seed, domain_rand=False))
    standin = attach_standin(env.sim, scfg)
    low, high = np.zeros(env.commands.ncmd, np.float32), np.zeros(env.commands.ncmd, np.float32)
    c = env.commands.cfg
    low[:3] = c.vx_range[0], c.vy_range[0], c.wz_range[0]
    high[:3] = c.vx_range[1], c.vy_range[1], c.wz_range[1]
    env.set_command_ranges(low, high)  # offsets from the default: feet stay at default
    import dataclasses

    env.commands.cfg = dataclasses.replace(c, resample_steps=max(1, int(round(a.hold / env.dt))))
    driver = PolicyDriver(a.policy, a.worlds, env.obs_dims["policy"], env.device)  # its stage checked above
    obs = env.reset()
    driver.reset(obs["policy"])

    from helom.model.daisy import JOINT_NAMES

    names = [j for j in JOINT_NAMES if a.all_joints or j.split("_")[0] in WALKING_LEGS]
    others = [j for j in JOINT_NAMES if j not in names]
    cols = [JOINT_NAMES.index(j) for j in names]  # env joint order = actuator order of JOINT_NAMES
    ocols = [JOINT_NAMES.index(j) for j in others]
    qadr = torch.as_tensor(env.joint_qposadr[cols])
    dadr = torch.as_tensor(env.joint_dofadr[cols])
    oqadr = torch.as_tensor(env.joint_qposadr[ocols], dtype=torch.long)
    odadr = torch.as_tensor(env.joint_dofadr[ocols], dtype=torch.long)
    sa = torch.as_tensor([standin.names.index(j) for j in names])
    sim = env.sim
    mjm = sim.mjm
    root = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_JOINT, "root")
    bq, bd = int(mjm.jnt_qposadr[root]), int(mjm.jnt_dofadr[root])
    ground = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_GEOM, "ground")
    floor_friction = float(mjm.geom_friction[ground, 0])

    def other_targets() -> torch.Tensor:
        # the stand-in's latched targets where it drives the joint, else the PD servo's ctrl
        cols_t = []
        for j, c in zip(others, ocols, strict=True):
            if j in standin.names:
                cols_t.append(standin.t["target"][:, standin.names.index(j)])
            else:
                cols_t.append(sim.t.ctrl[:, c])
        return torch.stack(cols_t, 1) if cols_t else torch.zeros(a.worlds, 0)

    steps = int(round(a.seconds / env.dt))
    keys = ("q_cmd", "q", "qd", "tau", "cmd", "base_qpos", "base_qvel", "q_other", "qd_other", "q_cmd_other")
    rows = {k: [] for k in keys}
    alive = torch.ones(a.worlds, dtype=torch.bool)
    length = torch.full((a.worlds,), steps + 1)

    def sample() -> None:
        rows["q_cmd"].append(standin.t["target"][:, sa].clone())
        rows["q"].append(sim.t.qpos[:, qadr].clone())
        rows["qd"].append(sim.t.qvel[:, dadr].clone())
        rows["tau"].append(standin.t["tau"][:, sa].clone())
        rows["cmd"].append(env.commands.command_torch[:, :3].clone())
        rows["base_qpos"].append(sim.t.qpos[:, bq : bq + 7].clone())
        rows["base_qvel"].append(sim.t.qvel[:, bd : bd + 6].clone())
        rows["q_other"].append(sim.t.qpos[:, oqadr].clone())
        rows["qd_other"].append(sim.t.qvel[:, odadr].clone())
        rows["q_cmd_other"].append(other_targets().clone())

    done = None
    for k in range(steps):
        actions = driver.act(obs["policy"], done)
        obs, _, done, _ = env.step(actions)
        sample()
        new = done.cpu() & alive
        length[new] = k  # keep the samples before the reset
        alive &= ~done.cpu()
    arr = {k: torch.stack(v).numpy() for k, v in rows.items()}
    a.out.mkdir(parents=True, exist_ok=True)
    written = []
    for w in range(a.worlds):
        n = int(min(length[w], steps))
        if n < 10:
            print(f"world {w}: fell after {n} steps, not written")
            continue
        t = env.dt * (np.arange(n) + 1)
        path = save_recording(
            a.out / f"standin_w{w}.npz",
            t,
            arr["q_cmd"][:n, w],
            arr["q"][:n, w],
            names,
            NOMINAL_MODEL,
            env.dt,
            extra_meta={
                "source": "scripts/record_standin.py",
                "policy": str(a.policy),
                "standin": scfg.to_dict(),
                "velocity_commands": arr["cmd"][:n, w].tolist()[:: max(1, int(round(a.hold / env.dt)))],
                "floor": True,
                "floor_friction": floor_friction,
                "other_joints": others,
            },
            qd=arr["qd"][:n, w],
            tau=arr["tau"][:n, w],
            base_qpos=arr["base_qpos"][:n, w],
            base_qvel=arr["base_qvel"][:n, w],
            **({k: arr[k][:n, w] for k in ("q_other", "qd_other", "q_cmd_other")} if others else {}),
        )
        rec = load_recording(path)  # the colleague's validator
        written.append(path)
        err = rec.q - rec.q_cmd
        print(
            f"{path.name}: {n} samples, {rec.n_joints} joints, "
            f"|q - q_cmd| rms {np.sqrt((err**2).mean()):.4f} rad, "
            f"|tau| max {np.abs(rec.tau).max():.1f} Nm, base travelled "
            f"{float(torch.linalg.norm(sim.t.qpos[w, :2])):.2f} m"
        )
    (a.out / "index.json").write_text(json.dumps([p.name for p in written], indent=1))
    return 0 if written else 1


if __name__ == "__main__":
    sys.exit(main())
