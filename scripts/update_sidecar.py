"""Bring an exported Controller's policy.json up to the current deploy contract (docs/DEPLOY.md).

    python scripts/update_sidecar.py assets/checkpoints/controller/policy.json [--check]

Rebuilds the sidecar's "env" object from the training scene (Daisy + ground, helom.model.scene) with
the file's own observation scales, action scale / clip, rate, history length, joints and feet, and
refuses when any number already in the file would change (the model is no longer the one the policy
was trained on). What it adds is only what later exporters write: each term's unit / frame /
definition, "command_terms", "action_to_target", "base_frame", "base_body", "commanded_feet" and
"start"; in "policy", the fixed input/output facts (`helom.rl.export.POLICY_IO`). The network and
the rest of "policy" (iteration, ONNX check) are kept. Nothing is retrained. --check: exit 1 if the
file is not up to date, writing nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from helom.deploy.sidecar import SIDECAR_FORMAT, Sidecar, SidecarError, read_sidecar  # noqa: E402
from helom.deploy.sidecar_model import build_sidecar_from_model  # noqa: E402
from helom.model.scene import SceneConfig, build_scene  # noqa: E402
from helom.rl.export import POLICY_IO  # noqa: E402

ADDED = ("base_body", "commanded_feet", "start")
"""Sidecar fields an older file may lack; every other field must come out unchanged."""


def updated_text(path: Path, scene: SceneConfig | None = None) -> str:
    old = read_sidecar(path)
    mjm = build_scene(scene or SceneConfig(with_object=False))
    new = build_sidecar_from_model(
        mjm,
        {t.name: t.scale for t in old.observation},  # the file's numbers as they are (no float32 cast)
        old.action_scale,
        old.action_clip,
        control_rate_hz=old.control_rate_hz,
        history_length=old.history_length,
        history_input=old.history_input,
        joint_names=old.joint_names,
        base_joint=old.base_joint,
        foot_sites=old.foot_sites,
        command_layout=old.command_layout,
        command_default=old.command_default,
        obs_clip=old.obs_clip,
    )
    for f in dataclasses.fields(Sidecar):
        if f.name in ADDED or f.name == "policy":
            continue
        if getattr(new, f.name) != getattr(old, f.name):
            raise SidecarError(
                f"{path}: env.{f.name} from the model ({getattr(new, f.name)!r}) differs from the file's "
                f"({getattr(old, f.name)!r}): this model is not the one the policy was trained on"
            )
    for key in ADDED:  # what the file already says must agree too
        if getattr(old, key) not in ((), "", None) and getattr(old, key) != getattr(new, key):
            raise SidecarError(f"{path}: env.{key} in the file differs from the model's")
    policy = {**dict(old.policy), **POLICY_IO}
    return json.dumps({"format": SIDECAR_FORMAT, "policy": policy, "env": new.env_info()}, indent=2)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sidecar", type=Path, nargs="+")
    ap.add_argument("--check", action="store_true", help="exit 1 when a file is not up to date")
    a = ap.parse_args(argv)
    stale = []
    for path in a.sidecar:
        try:
            text = updated_text(path)
        except SidecarError as e:  # names the file and the field; this file is left as it was
            print(f"error: {e}", file=sys.stderr)
            return 2
        if text == path.read_text():
            print(f"{path}: up to date")
            continue
        stale.append(path)
        if a.check:
            print(f"{path}: not up to date (run python scripts/update_sidecar.py {path})")
        else:
            path.write_text(text)
            read_sidecar(path)  # what was written reads back
            print(f"{path}: updated")
    return 1 if a.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
