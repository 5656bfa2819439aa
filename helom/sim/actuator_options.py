"""Command-line choice of the actuator model a script simulates: nominal PD (default), the
measured-robot stand-in (--standin, helom/sim/standin.py) or a trained actuator network
(--actuator-net, helom/sim/actuator_net.py). Shared by scripts/train.py and scripts/eval_tracking.py.

Parsing imports nothing heavy (the simulator modules load in from_args / attach), so a script's
argument errors come before the slow imports.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from dataclasses import dataclass
from typing import TYPE_CHECKING

from helom.sim.actuator_config import JOINT_SETS

if TYPE_CHECKING:
    from helom.sim.actuator_net import ActuatorNetConfig
    from helom.sim.batched import BatchedSim
    from helom.sim.standin import StandInConfig


def add_actuator_model_args(p: argparse.ArgumentParser, scope: str = "") -> None:
    """--standin [JSON], --actuator-net NPZ and --acnet-joints; `scope` prefixes the help (e.g. a stage)."""
    p.add_argument(
        "--standin",
        nargs="?",
        const="{}",
        default=None,
        metavar="JSON",
        help=f"{scope}simulate the measured-robot stand-in (series-elastic actuators, latency, friction, "
        "torque-speed; docs/STANDIN.md), optionally with StandInConfig fields as JSON",
    )
    p.add_argument(
        "--actuator-net",
        default=None,
        metavar="NPZ",
        help=f"{scope}the joints' torque from this trained actuator network (.npz, its .json beside it) "
        "instead of PD; the other joints keep PD",
    )
    p.add_argument(
        "--acnet-joints",
        choices=JOINT_SETS,
        default=None,
        help="with --actuator-net: 'walking' (default), the joints the network was trained on (the walking "
        "legs), or 'all' 18 (the front legs use the middle legs' networks)",
    )


def check_actuator_model_args(p: argparse.ArgumentParser, a: argparse.Namespace) -> None:
    """Exit through `p.error` on contradictory choices."""
    if a.standin is not None and a.actuator_net is not None:
        p.error("--standin and --actuator-net are alternative actuator models: give one of them")
    if a.acnet_joints is not None and a.actuator_net is None:
        p.error("--acnet-joints needs --actuator-net")


@dataclass
class ActuatorModel:
    """The chosen actuator model, parsed and checked before any (slow) simulator is built."""

    standin: StandInConfig | None = None
    actuator_net: ActuatorNetConfig | None = None

    @staticmethod
    def from_args(a: argparse.Namespace) -> ActuatorModel:
        """Raises ValueError (with the option's name) on a bad --standin JSON or network file."""
        from helom.sim.actuator_net import ActuatorNetConfig, ActuatorNetFile
        from helom.sim.standin import StandInConfig

        if a.standin is not None:
            try:
                return ActuatorModel(standin=StandInConfig(**json.loads(a.standin)))
            except (json.JSONDecodeError, TypeError) as e:
                raise ValueError(
                    f"--standin {a.standin!r}: expected a JSON object of StandInConfig fields ({e})"
                ) from e
        if a.actuator_net is not None:
            cfg = ActuatorNetConfig(a.actuator_net, joints=a.acnet_joints or "walking")
            try:
                ActuatorNetFile.load(cfg.path)
            except ValueError as e:
                raise ValueError(f"--actuator-net: {e}") from e
            return ActuatorModel(actuator_net=cfg)
        return ActuatorModel()

    def attach(self, sim: BatchedSim) -> dict:
        """Install the model's hook on `sim`; returns what a run records about it (empty for PD)."""
        from helom.sim.actuator_net import attach_actuator_net
        from helom.sim.standin import attach_standin

        if self.standin is not None:
            attach_standin(sim, self.standin)
            print(f"measured-robot stand-in attached: {self.standin}")
            return {"standin": dataclasses.asdict(self.standin)}
        if self.actuator_net is not None:
            hook = attach_actuator_net(sim, self.actuator_net)
            print(
                f"actuator network attached: {self.actuator_net.path} on {len(hook.names)} joints "
                f"({self.actuator_net.joints}), PD on the other {sim.mjm.nu - len(hook.names)} actuators"
            )
            return {"actuator_net": hook.record()}
        return {}
