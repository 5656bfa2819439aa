"""Command-line choice of the actuator model a script simulates: nominal PD (default), the
measured-robot stand-in (--standin, helom/sim/standin.py) or a trained actuator network
(--actuator-net, helom/sim/actuator_net.py). Shared by scripts/train.py (where the flags set the
controller tree's `actuator` fields: ActuatorConfig, helom/sim/actuator_config.py) and
scripts/eval_tracking.py.

Parsing imports nothing heavy (the simulator modules load in from_args / attach), so a script's
argument errors come before the slow imports.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
from dataclasses import dataclass
from typing import TYPE_CHECKING

from helom.sim.actuator_config import JOINT_SETS, ActuatorConfig, StandInConfig

if TYPE_CHECKING:
    from helom.sim.actuator_net import ActuatorNetConfig
    from helom.sim.batched import BatchedSim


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


def actuator_assignments(a: argparse.Namespace, prefix: str = "actuator.") -> list[str]:
    """The ActuatorConfig field assignments (PATH=VALUE, helom.rl.config.apply_overrides) that --standin,
    --actuator-net and --acnet-joints stand for; raises ValueError for a --standin that is no JSON object."""
    if a.standin is not None:
        try:
            fields = json.loads(a.standin)
        except json.JSONDecodeError as e:
            raise ValueError(
                f"--standin {a.standin!r}: expected a JSON object of StandInConfig fields ({e})"
            ) from e
        if not isinstance(fields, dict):
            raise ValueError(f"--standin {a.standin!r}: expected a JSON object of StandInConfig fields")
        sets = [f"{prefix}model=standin"]
        return sets + [f"{prefix}standin.{k}={json.dumps(v)}" for k, v in fields.items()]
    if a.actuator_net is not None:
        sets = [f"{prefix}model=actuator_net", f"{prefix}actuator_net={json.dumps(str(a.actuator_net))}"]
        if a.acnet_joints is not None:
            sets.append(f"{prefix}acnet_joints={a.acnet_joints}")
        return sets
    return []


@dataclass
class ActuatorModel:
    """The chosen actuator model, parsed and checked before any (slow) simulator is built."""

    standin: StandInConfig | None = None
    actuator_net: ActuatorNetConfig | None = None

    @staticmethod
    def from_config(
        cfg: ActuatorConfig, where: str = "actuator", net_where: str | None = None
    ) -> ActuatorModel:
        """Raises ValueError naming the field (`where`.FIELD; the network file as `net_where`, default
        `where`.actuator_net) on a bad choice or an unreadable network file."""
        from helom.sim.actuator_net import ActuatorNetConfig, ActuatorNetFile

        cfg.check(where)
        if cfg.model == "standin":
            return ActuatorModel(standin=copy.deepcopy(cfg.standin))
        if cfg.model == "actuator_net":
            net = ActuatorNetConfig(cfg.actuator_net, joints=cfg.acnet_joints)
            try:
                ActuatorNetFile.load(net.path)
            except ValueError as e:
                raise ValueError(f"{net_where or where + '.actuator_net'}: {e}") from e
            return ActuatorModel(actuator_net=net)
        return ActuatorModel()

    @staticmethod
    def from_args(a: argparse.Namespace) -> ActuatorModel:
        """The model --standin / --actuator-net / --acnet-joints choose (ValueError naming the option)."""
        from helom.rl.config import apply_overrides

        cfg = apply_overrides(ActuatorConfig(), actuator_assignments(a, prefix=""), what="--standin")
        return ActuatorModel.from_config(cfg, net_where="--actuator-net")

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
