"""USD export of rollouts (usd-core's `pxr`): bodies as time-sampled Xforms, geoms as prims/meshes."""

from helom.usd.exporter import UsdExportError, export_rollout_usd, grid_offsets, kinematics_rollout

__all__ = ["UsdExportError", "export_rollout_usd", "grid_offsets", "kinematics_rollout"]
