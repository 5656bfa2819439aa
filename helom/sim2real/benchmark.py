"""The sim-to-real benchmark: random cases of hidden-effect recordings the workflow has never seen.

Every case is drawn from its seed: the plant family and its geometry and servo (plants.py), the
hidden effects (none, one or two of the library, parameters per joint relative to the plant's own
scales), the servo gains of the operating points, the command signals (chirp, multisine, steps,
random holds), the sample rate, the sensor noise, the encoder quantisation and whether the velocity
is logged. Training data: four recordings at two gains (operating points); held-out data: one
recording at a training gain with a new signal and one at a gain not in the training data. The
truth parameters go to `truth.json`, which the workflow never reads; scoring (score_case) compares.

HELDOUT_SEEDS are reported in docs/sim2real/benchmark/ and never used for tuning; tune on others.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np

from helom.sim2real.plants import FAMILIES, ROTOR, Plant, add_floor, apply_truth, draw_plant
from helom.sim2real.recording import save_recording

HELDOUT_SEEDS = tuple(range(1000, 1060))
"""The benchmark's reported cases. Never tune on them."""
FAMILY_P = (0.24, 0.22, 0.2, 0.24, 0.1)
EFFECTS = (
    "delay",
    "coulomb_friction",
    "viscous_damping",
    "armature",
    "torque_limit",
    "gain_scale",
    "series_elasticity",
    "backlash",
    "stribeck_friction",
    "load_friction",
)
EXCLUSIVE = ({"series_elasticity", "backlash"},)
"""Pairs not drawn together (both would sit in one transmission)."""
SIGNALS = ("chirp", "multisine", "steps", "holds")
VISIBLE = 8.0
"""Every hidden effect must move the positions of the training and of the held-out recordings by this
many noise floors (RMS, noise-free truth vs the truth without that effect; the effects are redrawn up
to 4 times, 1.6x larger each time, else the case is kept as drawn and its visibility reported)."""


@dataclass
class Case:
    seed: int
    family: str
    effects: dict  # {joint: {effect: {param: value}}}
    names: list[str]
    control_dt: float
    noise: float
    bits: int
    qd_logged: bool
    gains_train: list[float]
    gains_test: list[float]
    train: list[str]
    test: list[str]
    visibility: (
        float  # least RMS over effects of truth - truth without it, training or held-out / noise floor
    )


def draw_names(rng: np.random.Generator) -> list[str]:
    k = int(rng.choice([0, 1, 2], p=[0.15, 0.55, 0.30]))
    while True:
        names = sorted(str(x) for x in rng.choice(EFFECTS, size=k, replace=False))
        if not any(set(names) >= ex for ex in EXCLUSIVE):
            return names


def signal(kind: str, rng: np.random.Generator, t: np.ndarray, J: int, speed: float) -> np.ndarray:
    """(T, J) command offsets in [-1, 1] (scaled by the caller); `speed` scales the frequencies."""
    T, dur = len(t), t[-1] - t[0]
    out = np.zeros((T, J))
    for j in range(J):
        if kind == "chirp":
            f0, f1 = 0.2 * speed, rng.uniform(1.5, 3.5) * speed
            out[:, j] = np.sin(
                2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / dur * t**2) + rng.uniform(0, 2 * np.pi)
            )
        elif kind == "multisine":
            f = rng.uniform(0.2, 2.5, 5) * speed
            x = sum(np.sin(2 * np.pi * fk * t + rng.uniform(0, 2 * np.pi)) for fk in f)
            out[:, j] = x / np.abs(x).max()
        elif kind == "steps":
            edges = np.cumsum(rng.uniform(0.3, 0.9, int(dur / 0.3) + 2) / speed)
            out[:, j] = rng.uniform(-1, 1, len(edges) + 1)[np.searchsorted(edges, t)]
        elif kind == "holds":
            edges = np.cumsum(rng.uniform(0.15, 0.6, int(dur / 0.15) + 2) / speed)
            lv = rng.uniform(-1, 1, len(edges) + 1)[np.searchsorted(edges, t)]
            # holds with short ramps between them
            k = max(int(0.05 / (t[1] - t[0])), 1)
            out[:, j] = np.convolve(np.pad(lv, (k, 0), mode="edge"), np.ones(k) / k, mode="valid")[:T]
    return out


def simulate(
    model: mujoco.MjModel, plant: Plant, q_cmd: np.ndarray, control_dt: float, dyn: dict, cmd_other=None
):
    """Truth model driven by the commands (each held one control period), sampled before each
    command: dict of q, qd (recorded joints) and, for a whole robot, base and other joints. `dyn`:
    {joint: (static, velocity, coefficient)} speed/load-dependent friction, updated every step."""
    d = mujoco.MjData(model)
    jid = {
        n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in plant.joints + plant.other_joints
    }
    qa = {n: int(model.jnt_qposadr[i]) for n, i in jid.items()}
    da = {n: int(model.jnt_dofadr[i]) for n, i in jid.items()}
    act = {}
    for a in range(model.nu):
        j = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(model.actuator_trnid[a, 0])) or ""
        act[j.removesuffix(ROTOR)] = a
    rot = {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n + ROTOR) for n in plant.joints}
    if plant.whole_robot:
        mujoco.mj_resetDataKeyframe(model, d, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home"))
        home = d.ctrl.copy()
        for _ in range(int(round(0.3 / model.opt.timestep))):
            mujoco.mj_step(model, d)
    else:
        home = np.zeros(model.nu)
        for k, n in enumerate(plant.joints):
            d.qpos[qa[n]] = q_cmd[0, k]
            if rot[n] >= 0:
                d.qpos[model.jnt_qposadr[rot[n]]] = q_cmd[0, k]
    for k, n in enumerate(plant.joints):
        a = act[n]
        if model.actuator_history[a, 0] > 0:
            ns = int(model.actuator_history[a, 0])
            mujoco.mj_initCtrlHistory(
                model, d, a, -model.opt.timestep * np.arange(ns, 0, -1.0), np.full(ns, q_cmd[0, k])
            )
    mujoco.mj_forward(model, d)
    sub = int(round(control_dt / model.opt.timestep))
    if abs(sub * model.opt.timestep - control_dt) > 1e-9 * control_dt:
        raise ValueError(f"control_dt {control_dt} is not a multiple of the timestep {model.opt.timestep}")
    base_f = {n: float(model.dof_frictionloss[da[n]]) for n in dyn}
    last = {n: 0.0 for n in dyn}
    keys = ("q", "qd", "base_qpos", "base_qvel", "q_other", "qd_other")
    out = {k: [] for k in keys}
    for i in range(len(q_cmd)):
        out["q"].append([d.qpos[qa[n]] for n in plant.joints])
        out["qd"].append([d.qvel[da[n]] for n in plant.joints])
        if plant.whole_robot:
            out["base_qpos"].append(d.qpos[:7].copy())
            out["base_qvel"].append(d.qvel[:6].copy())
            out["q_other"].append([d.qpos[qa[n]] for n in plant.other_joints])
            out["qd_other"].append([d.qvel[da[n]] for n in plant.other_joints])
        d.ctrl[:] = home
        for k, n in enumerate(plant.joints):
            d.ctrl[act[n]] = q_cmd[i, k]
        for k, n in enumerate(plant.other_joints):
            d.ctrl[act[n]] = cmd_other[i, k]
        for _ in range(sub):
            for n, (fs, vs, kl) in dyn.items():
                v = d.qvel[da[n]]
                model.dof_frictionloss[da[n]] = base_f[n] + fs * np.exp(-((v / vs) ** 2)) + kl * abs(last[n])
            mujoco.mj_step(model, d)
            for n in dyn:
                last[n] = float(d.actuator_force[act[n]])
    return {k: np.asarray(v, np.float64) for k, v in out.items() if v}


def _scales(plant: Plant, nominal: mujoco.MjModel, sim: dict, q_cmd: np.ndarray) -> dict:
    """Per joint: servo torque rms, joint-space inertia, speed std, kp (for effect magnitudes)."""
    d = mujoco.MjData(nominal)
    mujoco.mj_forward(nominal, d)
    M = np.zeros((nominal.nv, nominal.nv))
    out = {}
    for k, n in enumerate(plant.joints):
        j = mujoco.mj_name2id(nominal, mujoco.mjtObj.mjOBJ_JOINT, n)
        a = next(a for a in range(nominal.nu) if nominal.actuator_trnid[a, 0] == j)
        kp, kv = nominal.actuator_gainprm[a, 0], -nominal.actuator_biasprm[a, 2]
        d.qpos[:] = nominal.qpos0
        if not plant.whole_robot:
            d.qpos[nominal.jnt_qposadr[j]] = float(np.median(sim["q"][:, k]))
        mujoco.mj_forward(nominal, d)
        mujoco.mj_fullM(nominal, d, M)
        tau = kp * (q_cmd[:, k] - sim["q"][:, k]) - kv * sim["qd"][:, k]
        out[n] = dict(
            kp=kp,
            inertia=M[int(nominal.jnt_dofadr[j]), int(nominal.jnt_dofadr[j])],
            tau=float(np.sqrt(np.mean(tau**2))),
            tau_peak=float(np.percentile(np.abs(tau), 99)),
            speed=float(max(np.std(sim["qd"][:, k]), 1e-3)),
            zeta=2 * np.sqrt(kp * M[int(nominal.jnt_dofadr[j]), int(nominal.jnt_dofadr[j])]),
        )
    return out


def draw_params(name: str, s: dict, rng: np.random.Generator, mag: float) -> dict:
    """One joint's parameters of effect `name`, relative to its scales; `mag` >= 1 makes it larger."""
    u = rng.uniform
    if name == "delay":
        return {"delay": min(u(0.01, 0.035) * mag, 0.12)}
    if name == "coulomb_friction":
        return {"friction": u(0.06, 0.2) * mag * s["tau"]}
    if name == "viscous_damping":
        return {"damping": u(0.3, 1.0) * mag * s["zeta"]}
    if name == "armature":
        return {"armature": u(0.5, 1.5) * mag * s["inertia"]}
    if name == "torque_limit":
        return {"tau_max": u(0.35, 0.6) / mag * s["tau_peak"]}
    if name == "gain_scale":
        return {"kp_scale": u(0.45, 0.7) ** mag if rng.random() < 0.5 else u(1.5, 2.2) ** mag}
    if name == "series_elasticity":
        return {"stiffness": u(2.0, 5.0) / mag * s["kp"], "rotor_inertia": u(0.15, 0.4) * s["inertia"]}
    if name == "backlash":
        return {"width": min(u(0.02, 0.06) * mag, 0.2), "rotor_inertia": u(0.15, 0.4) * s["inertia"]}
    if name == "stribeck_friction":
        return {"static": u(0.15, 0.4) * mag * s["tau"], "velocity": u(0.1, 0.3) * s["speed"]}
    if name == "load_friction":
        return {"coefficient": min(u(0.06, 0.2) * mag, 0.28)}
    raise KeyError(name)


def _tie_groups(plant: Plant, nominal: mujoco.MjModel) -> list[list[str]]:
    """Joints that share effect parameters in the truth: a whole robot's actuators of one type (same
    nominal servo and joint), else every joint on its own."""
    if not plant.whole_robot:
        return [[n] for n in plant.joints]
    from helom.sim2real.mjfit import actuator_groups

    return actuator_groups(nominal, plant.joints)


def _measure(q: np.ndarray, noise: float, bits: int, rng: np.random.Generator) -> np.ndarray:
    y = q + rng.normal(0.0, noise, q.shape)
    if bits:
        tick = 2 * np.pi / 2**bits
        y = np.round(y / tick) * tick
    return y


def draw_case(seed: int, out: Path, duration: float | None = None) -> Case:
    """Draw case `seed` and write its nominal models, recordings and truth.json to `out`, the truth
    MJCFs to `out`_truth/ (the scoring replays them: what the true parameters achieve); `duration`
    (s) overrides the drawn recording length (the tests' small cases)."""
    rng = np.random.default_rng(seed)
    family = str(rng.choice(FAMILIES, p=FAMILY_P))
    plant = draw_plant(family, rng)
    names = draw_names(rng)
    h = plant.timestep
    if plant.whole_robot:
        control_dt = 0.02
        gains_train, gains_test = [1.0, 1.0], [1.0, 1.0]
    else:
        # a whole number of physics steps per sample (the truth holds each command for them)
        control_dt = float(
            rng.choice([x for x in (0.005, 0.01, 0.02) if x >= 2 * h and abs(x / h - round(x / h)) < 1e-9])
        )
        levels = [1.0, 2.0, 4.0] if family != "daisy_leg" else [0.5, 1.0, 2.0]
        order = rng.permutation(3)
        gains_train = [levels[order[0]], levels[order[1]]]
        gains_test = [gains_train[0], levels[order[2]]]
    noise = float(rng.uniform(0.0, 8e-4))
    bits = int(rng.choice([0, 12, 14]))
    qd_logged = bool(rng.random() < 0.5)
    floor = np.sqrt(noise**2 + ((2 * np.pi / 2**bits) ** 2 / 12 if bits else 0.0))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    J = len(plant.joints)
    # signals: training two per gain (two kinds), held out: a third kind at a training gain + an unseen gain
    kinds = list(rng.permutation(SIGNALS))
    plan = [
        (gains_train[0], kinds[0]),
        (gains_train[0], kinds[1]),
        (gains_train[1], kinds[0]),
        (gains_train[1], kinds[1]),
    ]
    plan += [(gains_test[0], kinds[2]), (gains_test[1], kinds[3 if not plant.whole_robot else 2])]
    dur = float(rng.uniform(4.0, 7.0)) if not plant.whole_robot else 3.0
    dur = duration or dur
    t = np.arange(0.0, dur, control_dt)
    center = plant.center if plant.center is not None else rng.uniform(-0.3, 0.3, J)
    span = plant.span if plant.span is not None else rng.uniform(0.3, 0.9, J)
    speed = float(rng.uniform(0.6, 1.4))
    cmds = []
    for _, kind in plan:
        if plant.whole_robot:
            cmds.append(_walk_commands(plant, t, kind, rng))
        else:
            cmds.append((center + span * signal(kind, rng, t, J, speed), None))
    nominal = {g: plant.build(g) for g in sorted(set(gains_train + gains_test))}
    truth_dir = out.parent / f"{out.name}_truth"  # beside the data: never given to the workflow
    truth_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for g, spec in nominal.items():
        paths[g] = out / f"nominal_g{g:g}.xml"
        paths[g].write_text(spec.to_xml())

    def truth_model(g, effects, write=None):
        spec = plant.build(g)
        if plant.whole_robot:
            add_floor(spec)
        m0 = spec.compile()
        dyn = {}
        for n in plant.joints:
            apply_truth(spec, m0, n, effects.get(n, {}), dyn)
        m = spec.compile()
        if write:
            Path(write).write_text(spec.to_xml())
        return m, dyn

    nom1, _ = truth_model(gains_train[0], {})
    sim0 = simulate(nom1, plant, cmds[0][0], control_dt, {}, cmds[0][1])
    scales = _scales(plant, nom1, sim0, cmds[0][0])
    groups = _tie_groups(plant, nom1)
    effects, sims, vis = {}, None, 0.0
    for attempt in range(5):
        mag = 1.6**attempt
        effects = {n: {} for n in plant.joints}
        for grp in groups:
            for e in names:
                p = draw_params(e, scales[grp[0]], rng, mag)
                for n in grp:
                    effects[n][e] = dict(p)
        sims = []
        for (g, _), (qc, qo) in zip(plan, cmds, strict=True):
            m, dyn = truth_model(g, effects, truth_dir / f"truth_g{g:g}.xml")
            sims.append(simulate(m, plant, qc, control_dt, dyn, qo))
        if not names:
            break
        # every hidden effect must be visible, in the training data (else nothing can be learnt) and
        # in the held-out data: the truth against the truth without it (without all, for one effect)
        vis = np.inf
        for e in names:
            rest = {n: {k: v for k, v in ef.items() if k != e} for n, ef in effects.items()}
            diffs = []
            for (g, _), (qc, qo), s in zip(plan, cmds, sims, strict=True):
                m, dyn = truth_model(g, rest)
                diffs.append(simulate(m, plant, qc, control_dt, dyn, qo)["q"] - s["q"])
            rms = [float(np.sqrt(np.mean(np.concatenate(x) ** 2))) for x in (diffs[:4], diffs[4:])]
            vis = min(vis, min(rms) / max(floor, 1e-4))
        if vis >= VISIBLE and np.isfinite(vis):
            break
    files = []
    for i, ((g, kind), (qc, qo), s) in enumerate(zip(plan, cmds, sims, strict=True)):
        extra = {}
        if qd_logged:
            extra["qd"] = s["qd"] + rng.normal(0.0, 10 * noise + 1e-4, s["qd"].shape)
        meta = {"signal": kind, "gain": g, "benchmark_seed": seed}
        if plant.whole_robot:
            meta.update(floor=True, floor_friction=1.0, other_joints=plant.other_joints)
            extra.update(
                base_qpos=s["base_qpos"],
                base_qvel=s["base_qvel"],
                q_other=s["q_other"],
                qd_other=s["qd_other"],
                q_cmd_other=qo,
            )
        p = out / f"{'train' if i < 4 else 'test'}_{i}_{kind}_g{g:g}.npz"
        save_recording(
            p, t, qc, _measure(s["q"], noise, bits, rng), plant.joints, paths[g], control_dt, meta, **extra
        )
        files.append(str(p))
    case = Case(
        seed,
        family,
        effects,
        names,
        control_dt,
        noise,
        bits,
        qd_logged,
        gains_train,
        gains_test,
        files[:4],
        files[4:],
        vis,
    )
    (out / "truth.json").write_text(json.dumps(asdict(case), indent=1))
    return case


def _walk_commands(plant: Plant, t: np.ndarray, kind: str, rng: np.random.Generator):
    """Walking-in-place servo targets around the home pose (whole robot): the signal kind picks the
    gait frequency and shape; the front legs hold home."""
    from helom.model.daisy import JOINT_NAMES

    spec = plant.build(1.0)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    act = {
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.actuator_trnid[a, 0])): a for a in range(m.nu)
    }
    home = {n: float(d.ctrl[act[n]]) for n in JOINT_NAMES}
    f = {"chirp": 1.0, "multisine": 1.5, "steps": 1.2, "holds": 0.8}[kind] * rng.uniform(0.85, 1.15)
    q = np.zeros((len(t), len(plant.joints)))
    for i, n in enumerate(plant.joints):
        leg = int(n[1])
        amp = (0.25 if n.endswith("J2_shoulder") else 0.15) * rng.uniform(0.8, 1.2)
        ph = 2 * np.pi * f * t + 0.9 * leg + 0.4 * i
        wave = np.sin(ph) if kind in ("chirp", "multisine") else np.tanh(2.5 * np.sin(ph))
        q[:, i] = home[n] + amp * wave * np.minimum(1.0, t / 0.2)
    other = np.array([[home[n] for n in plant.other_joints]] * len(t))
    return q, other
