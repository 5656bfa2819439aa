"""Batched MuJoCo Warp simulation of the HeLoM scene: `nworld` worlds on the CPU or a GPU.

One call of `BatchedSim.step()` advances one 50 Hz control step = `decimation` physics substeps.
On a GPU those substeps are captured once into a CUDA graph and replayed (`helom.sim.graph`), so a
control step is a single graph launch with no host round trip. Envs call `substeps()` inside their
own captured step instead. Torch sees the state and controls through zero-copy views
(`BatchedSim.t`) that are created once and never rebound, which keeps the graphs valid.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import mujoco_warp as mjw
import torch
import warp as wp

from helom.model.scene import SceneConfig, build_scene
from helom.sim.device import resolve_device
from helom.sim.graph import CapturedStep, graphs_enabled
from kernels import episode as episode_kernels

# Model fields given one row per world, so that tasks can randomize them (Table IV, object table).
RANDOMIZED_FIELDS = (
    "geom_friction",
    "body_mass",
    "body_ipos",
    "body_inertia",
    "actuator_gainprm",
    "actuator_biasprm",
)
OBJECT_FIELDS = ("geom_size", "geom_rbound", "geom_aabb")  # per-world object shape and type


# Overflow bits that mean lost contacts/constraints (an error); others (e.g. LS_ITERATIONS, the line
# search hitting its cap) only mean the solver stopped early and are counted, not raised.
_BUFFER_OVERFLOWS = tuple(
    getattr(mjw.OverflowType, n)
    for n in ("NEFC", "NJMAX_NNZ", "BROADPHASE", "NARROWPHASE", "CCD", "HFIELD", "CONTACT_MATCH", "NVMAX")
    if hasattr(mjw.OverflowType, n)
)


class SimOverflowError(RuntimeError):
    """Contacts or constraints exceeded the preallocated buffers: results would be wrong."""


@dataclass
class SimConfig:
    nworld: int = 16
    """Number of parallel worlds."""
    device: str = "cpu"
    """'cpu', 'cuda' or 'cuda:N'."""
    decimation: int = 4
    """Physics substeps per control step (timestep 0.005 s x 4 = 50 Hz control)."""
    nconmax: int = 48
    """Contacts allocated per world. Daisy standing: 6; with a box pushed and the body low: ~25."""
    njmax: int = 256
    """Constraint rows allocated per world (pyramidal cone: 4 rows per contact, plus joint limits)."""
    use_graph: bool = True
    """Capture `step()`'s substeps in a CUDA graph (GPU only; envs capture their whole step instead)."""
    scene: SceneConfig = field(default_factory=SceneConfig)
    """What the scene contains."""


class TorchViews:
    """Zero-copy torch views of Warp arrays (same memory; never rebound)."""

    def __init__(self, arrays: dict[str, wp.array]):
        self._names = tuple(arrays)
        for name, arr in arrays.items():
            setattr(self, name, wp.to_torch(arr))

    def __repr__(self) -> str:
        return "TorchViews(" + ", ".join(f"{n}{tuple(getattr(self, n).shape)}" for n in self._names) + ")"


class BatchedSim:
    """`nworld` copies of the scene stepped together by mujoco_warp."""

    def __init__(self, cfg: SimConfig, mjm: mujoco.MjModel | None = None):
        self.cfg = cfg
        self.device = resolve_device(cfg.device)
        self.torch_device = torch.device(self.device)
        self.mjm = mjm if mjm is not None else build_scene(cfg.scene)
        self.nworld = cfg.nworld
        mjm = self.mjm
        self.home_key = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_KEY, "home")
        mjd = mujoco.MjData(mjm)
        mujoco.mj_resetDataKeyframe(mjm, mjd, self.home_key)
        mujoco.mj_forward(mjm, mjd)
        batch = RANDOMIZED_FIELDS + (OBJECT_FIELDS if cfg.scene.with_object else ())
        with wp.ScopedDevice(self.device):
            self.m = mjw.put_model(mjm, batch_sizes={f: cfg.nworld for f in batch})
            # Solver and line-search iteration caps are routine (we cap them for speed); do not print them.
            self.m.opt.warn_overflow &= ~int(mjw.OverflowType.LS_ITERATIONS | mjw.OverflowType.ITERATIONS)
            self.d = mjw.put_data(mjm, mjd, nworld=cfg.nworld, nconmax=cfg.nconmax, njmax=cfg.njmax)
            self.home_qpos = wp.array(mjm.key_qpos[self.home_key][None], dtype=float)
            self.home_ctrl = wp.array(mjm.key_ctrl[self.home_key][None], dtype=float)
            self.reset_qpos = wp.zeros((cfg.nworld, mjm.nq), dtype=float)
            self.reset_mask = wp.zeros(cfg.nworld, dtype=int)
        d = self.d
        self.t = TorchViews(
            {
                "qpos": d.qpos,
                "qvel": d.qvel,
                "ctrl": d.ctrl,
                "xpos": d.xpos,
                "xquat": d.xquat,
                "site_xpos": d.site_xpos,
                "sensordata": d.sensordata,
                "actuator_force": d.actuator_force,
                "time": d.time,
                "overflow": d.overflow,
                "nefc": d.nefc,
                "reset_qpos": self.reset_qpos,
                "reset_mask": self.reset_mask,
            }
        )
        self.t.reset_qpos[:] = torch.as_tensor(mjm.key_qpos[self.home_key], device=self.torch_device)
        self.substep_hooks: list[Callable[[], None]] = []
        """Launched before every physics substep (e.g. an actuator network writing ctrl); captured."""
        self.graph_version = 0
        """Bumped by `invalidate_graph()`; every graph that holds `substeps()` re-captures on a change."""
        self._step = CapturedStep(
            "BatchedSim.step",
            self.device,
            [self.substeps],
            enabled=cfg.use_graph and graphs_enabled(self.device),
            version=lambda: self.graph_version,
        )

    # ---- stepping ---------------------------------------------------------------------------------
    def substeps(self) -> None:
        """The `decimation` physics substeps (hooks before each) as plain launches: for a caller's graph."""
        for _ in range(self.cfg.decimation):
            for hook in self.substep_hooks:
                hook()
            mjw.step(self.m, self.d)

    def step(self) -> None:
        """Advance every world by one control step (`decimation` physics steps)."""
        self._step()

    def invalidate_graph(self) -> None:
        """Force a re-capture of every graph holding the substeps (after adding substep hooks or
        replacing model arrays)."""
        self.graph_version += 1

    def forward(self) -> None:
        """Recompute derived quantities (positions, sensors) of the current state without stepping."""
        with wp.ScopedDevice(self.device):
            mjw.forward(self.m, self.d)

    # ---- resets -----------------------------------------------------------------------------------
    def reset(self, mask: torch.Tensor | None = None, qpos: torch.Tensor | None = None) -> None:
        """Reset masked worlds (all if None) to `home`, or to per-world `qpos` rows (nworld, nq).

        Velocities and the solver warm start are zeroed and ctrl is set to the home targets.
        Runs as one kernel on the device: no allocation, safe inside a captured region.
        """
        if mask is None:
            self.t.reset_mask.fill_(1)
        else:
            self.t.reset_mask.copy_(mask.to(torch.int32))
        if qpos is None:
            src = self.home_qpos
        else:
            self.t.reset_qpos.copy_(qpos)
            src = self.reset_qpos
        wp.launch(
            episode_kernels.reset_state_kernel,
            dim=self.nworld,
            inputs=[self.mjm.nq, self.mjm.nv, self.mjm.nu, self.reset_mask, src, self.home_ctrl],
            outputs=[self.d.qpos, self.d.qvel, self.d.ctrl, self.d.qacc_warmstart],
            device=self.device,
        )

    # ---- checks -----------------------------------------------------------------------------------
    def check_overflow(self) -> None:
        """Raise if any world overflowed its contact or constraint buffers (one host sync)."""
        flags = 0
        for f in torch.unique(self.t.overflow).tolist():
            flags |= int(f)
        bad = [t for t in _BUFFER_OVERFLOWS if flags & t]
        nacon = int(wp.to_torch(self.d.nacon)[0].item())
        if not bad and nacon <= self.d.naconmax:
            return
        mask = sum(int(t) for t in bad)
        worlds = torch.nonzero(self.t.overflow & mask).flatten().tolist()[:8]
        names = [t.name for t in bad]
        raise SimOverflowError(
            f"simulation buffers overflowed ({', '.join(names) or 'contacts'}) in worlds {worlds}: "
            f"{nacon} contacts for naconmax={self.d.naconmax} (nconmax={self.cfg.nconmax} per world), "
            f"max nefc {int(self.t.nefc.max())} for njmax={self.cfg.njmax}. "
            "Raise SimConfig.nconmax / njmax; contacts past the buffer would be silently dropped."
        )

    # ---- model indices ----------------------------------------------------------------------------
    def name2id(self, obj: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(self.mjm, obj, name)
        if i < 0:
            raise KeyError(f"no {obj.name[6:].lower()} named {name!r} in the scene")
        return i

    def model_view(self, name: str) -> torch.Tensor:
        """Zero-copy torch view of a (batched) model field, e.g. 'body_mass' (nworld, nbody)."""
        return wp.to_torch(getattr(self.m, name))
