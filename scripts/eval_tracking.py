"""Controller tracking errors over the paper's Table II command ranges, printed like Table II, per axis too.

    python scripts/eval_tracking.py --policy assets/checkpoints/controller/policy.pt --device cuda \
        [--num-envs 1024 --seconds 20 --no-domain-rand] [--backend sim|mujoco|both] \
        [--out X.json --plot X.png]

Rows (helom/eval/rows.py): the paper's seven (linear velocity with v_x and v_y drawn together and both
errors pooled, yaw rate, left front foot x / y / z) and per axis: v_x alone, v_y alone, yaw alone (the
other two velocity commands exactly zero) over each Table II range, each sign separately and both
signs. Per row the named command components are drawn in the row's range, held `--hold` seconds and
redrawn; e = command - measured (base frame) counts once a world has held its command `--settle`
seconds. Falls (terminations that are not time-outs) are counted per row.

--backend sim (default): the mujoco_warp env, every row in one batched pass (worlds split among the
rows; helom/eval/tracking.py), with Table IV randomization unless --no-domain-rand, optionally the
measured-robot stand-in or an actuator network. --backend mujoco: the exported policy through
helom.deploy in plain MuJoCo (the robot computer's path, nominal model, --episodes per draw;
helom/eval/deployed.py). --backend both: the two side by side (JSON: the MuJoCo result under "mujoco").
`--plot PNG`: error against the commanded value (binned mean, 10-90 % band), one panel per axis.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

CONTROL_DT = 0.02
"""The controller's control period (s): what --seconds / --hold / --settle are checked against."""

from helom.eval.stats import check_timing  # noqa: E402
from helom.sim.actuator_options import (  # noqa: E402
    ActuatorModel,
    add_actuator_model_args,
    check_actuator_model_args,
)
from helom.sim.device import DeviceError, resolve_device  # noqa: E402


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--policy", type=Path, required=True, help="exported controller policy.pt (sidecar beside)"
    )
    p.add_argument("--backend", choices=("sim", "mujoco", "both"), default="sim")
    p.add_argument("--device", default="cpu", help="sim back end: cpu, cuda or cuda:N")
    p.add_argument(
        "--num-envs",
        type=int,
        default=None,
        help="sim worlds, split among the 17 draws (default 17 on the CPU, 1024 on a GPU)",
    )
    p.add_argument("--episodes", type=int, default=4, help="plain-MuJoCo episodes per draw (17 draws)")
    p.add_argument("--seconds", type=float, default=20.0, help="length of the pass / of each episode")
    p.add_argument("--hold", type=float, default=5.0, help="seconds a command is held before a redraw")
    p.add_argument("--settle", type=float, default=1.0, help="seconds under a command before it is sampled")
    p.add_argument("--seed", type=int, default=123)
    p.add_argument(
        "--no-domain-rand", action="store_true", help="sim: nominal simulator (no Table IV randomization)"
    )
    p.add_argument("--out", type=Path, default=None, help="write the result as JSON here")
    p.add_argument("--plot", type=Path, default=None, help="write the error-vs-command figure (PNG) here")
    add_actuator_model_args(p, scope="sim: ")
    a = p.parse_args(argv)
    check_actuator_model_args(p, a)
    if a.backend == "mujoco" and (a.standin is not None or a.actuator_net is not None):
        p.error("--standin / --actuator-net: the plain-MuJoCo back end runs the nominal model only")
    if a.num_envs is not None and a.num_envs < 1 or a.episodes < 1:
        p.error("--num-envs and --episodes must be at least 1")
    try:
        check_timing(a.seconds, a.hold, a.settle, CONTROL_DT)
    except ValueError as e:
        p.error(f"--seconds / --hold / --settle: {e}")
    return a


def main(argv: list[str] | None = None) -> dict:
    a = parse_args(argv)
    try:
        device = resolve_device(a.device)
        actuators = ActuatorModel.from_args(a)
    except (DeviceError, ValueError) as e:
        sys.exit(f"error: {e}")
    from helom.deploy.sidecar import SidecarError
    from helom.eval.report import evaluate, plot_axes, print_table

    try:
        result = evaluate(
            a.policy,
            a.backend,
            device=device,
            num_envs=a.num_envs or (17 if device == "cpu" else 1024),
            seconds=a.seconds,
            hold=a.hold,
            settle=a.settle,
            seed=a.seed,
            domain_rand=not a.no_domain_rand,
            actuators=actuators,
            episodes=a.episodes,
        )
    except (FileNotFoundError, SidecarError) as e:
        sys.exit(f"error: {e}")
    print_table(result)
    if a.plot:
        print(f"error-vs-command figure: {plot_axes(result, a.plot)}")
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
