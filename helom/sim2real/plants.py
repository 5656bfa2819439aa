"""Plant families of the sim-to-real benchmark (benchmark.py): nominal MJCF, its recorded joints, and
the truth model with hidden effects.

The truth models are built here with MuJoCo's own API, independently of the workflow's model writer
(model_writer.py), so a bug shared by writer and fitting simulator cannot pass unnoticed. Families:

- pendulum: a point mass on a horizontal hinge under a position servo (BAM's bench);
- chain2: a planar two-link arm in a vertical plane;
- chain3: a spatial three-joint arm (yaw, pitch, pitch) with offset anchors and full inertias;
- daisy_leg: one leg of the Daisy hexapod (assets/daisy) on a fixed stand, its three servos recorded;
- whole_robot: Daisy walking in place on a floor (floating base, contacts), its 12 walking joints
  recorded with the base state and the front legs (a whole-robot log).
Each family draws its geometry and servo from the case's random generator; `gain` scales the servo
kp (an operating point, as BAM's benches at firmware kp 100/200/400).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from helom import DAISY_XML

FAMILIES = ("pendulum", "chain2", "chain3", "daisy_leg", "whole_robot")
LEGS = ("L1", "L2", "L3", "L4", "L5", "L6")
ROTOR, SPRING = "_rotor", "_transmission"
"""Names of a truth transmission (the workflow's convention, so that its replay can run a truth model
to show what the true parameters achieve; the truth itself is built here)."""
DYNAMIC_FRICTION = "sim2real_friction:"
"""Custom numeric of a truth joint with speed/load-dependent friction (read by the workflow's replay
when it runs a truth model; the generator's own simulation uses its parameters directly)."""


@dataclass
class Plant:
    """A nominal plant: how to build its MJCF at a servo gain, which joints are recorded."""

    family: str
    joints: list[str]
    build: object  # (gain) -> mujoco.MjSpec of the nominal model
    timestep: float
    whole_robot: bool = False
    other_joints: list[str] = field(default_factory=list)
    center: np.ndarray | None = None  # command centre per joint (mid-range of limited joints)
    span: np.ndarray | None = None  # command amplitude per joint
    info: dict = field(default_factory=dict)


def _servo(
    spec: mujoco.MjSpec, joint: str, kp: float, kv: float, name: str | None = None, tau_max: float = 0.0
):
    a = spec.add_actuator(name=name or f"servo_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    a.set_to_position(kp=kp, kv=kv)
    if tau_max > 0:
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-tau_max, tau_max]
    return a


def _arm_spec(links: list[dict], h: float, gain: float, spatial: bool) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.option.timestep = h
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    parent = spec.worldbody
    for k, L in enumerate(links):
        b = parent.add_body(name=f"link{k}", pos=L["pos"], quat=L["quat"])
        axis = [0, 0, 1] if spatial and k == 0 else [0, 1, 0]
        b.add_joint(name=f"j{k}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis, pos=L["jpos"])
        b.mass, b.ipos, b.fullinertia = L["mass"], L["com"], L["inertia"]
        b.explicitinertial = True
        parent = b
    for k, L in enumerate(links):
        _servo(spec, f"j{k}", gain * L["kp"], L["kv"])
    return spec


def _draw_links(rng: np.random.Generator, n: int, spatial: bool) -> list[dict]:
    links = []
    for k in range(n):
        length = rng.uniform(0.08, 0.25)
        mass = rng.uniform(0.1, 0.8) / (1 + k)
        # a rod about its centre (principal moments valid by construction), turned a little
        c = 0.5 * mass * rng.uniform(0.01, 0.03) ** 2
        a = mass * length**2 / 12 * rng.uniform(1.0, 1.2)
        b = a + rng.uniform(-0.9, 0.9) * c
        Rq = np.zeros(9)
        v = rng.normal(0, 0.15, 3)
        quat = np.zeros(4)
        mujoco.mju_axisAngle2Quat(quat, v / np.linalg.norm(v), np.linalg.norm(v))
        mujoco.mju_quat2Mat(Rq, quat)
        Rq = Rq.reshape(3, 3)
        I3 = Rq @ np.diag([a, b, c]) @ Rq.T
        inertia = [I3[0, 0], I3[1, 1], I3[2, 2], I3[0, 1], I3[0, 2], I3[1, 2]]
        q = np.array([1.0, *rng.normal(0, 0.1, 3)])
        links.append(
            dict(
                pos=[0, 0, 0] if k == 0 else [rng.uniform(-0.02, 0.02), 0, -links[-1]["length"]],
                quat=list(q / np.linalg.norm(q)),
                jpos=[0, 0, 0] if k == 0 else list(rng.uniform(-0.01, 0.01, 3)),
                mass=mass,
                com=[rng.uniform(-0.01, 0.01), rng.uniform(-0.005, 0.005), -0.5 * length],
                inertia=inertia,
                length=length,
            )
        )
    # a servo per joint: natural frequency 2-7 Hz on what it carries, damping ratio 0.15-0.6
    for k, L in enumerate(links):
        inert = sum(
            x["mass"] * (0.5 * x["length"] + sum(y["length"] for y in links[k:i])) ** 2
            for i, x in enumerate(links)
            if i >= k
        )
        inert = max(inert, 1e-4)
        w = 2 * np.pi * rng.uniform(2.0, 7.0)
        grav = 9.81 * sum(x["mass"] for x in links[k:]) * L["length"]
        L["kp"] = max(w * w * inert, 3.0 * grav)
        L["kv"] = 2 * rng.uniform(0.15, 0.6) * np.sqrt(L["kp"] * inert)
    return links


def _daisy_spec(gain: float, free_base: bool) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(DAISY_XML))
    spec.meshdir = str((DAISY_XML.parent / (spec.meshdir or "")).resolve())
    spec.texturedir = str((DAISY_XML.parent / (spec.texturedir or "")).resolve())
    if not free_base:
        base = spec.body("base")
        for j in list(base.joints):
            spec.delete(j)
        base.pos = [0, 0, 0.6]
        for k in list(spec.keys):
            spec.delete(k)
    # MuJoCo's default solver budget, on the stand and on the floor: the walking model's 10 Newton
    # iterations stop early when several joints stick in friction or feet touch down, so the next
    # state depends on the solver's warm start, a state no recording holds. A replay from a logged
    # state (warm start zero) then misses even the truth's own noise-free recording (whole robot,
    # tuning seed 101: 5e-3 rad in 0.5 s windows; 3e-8 with these options), and the benchmark's
    # truth could not cut the gap it was meant to explain.
    spec.option.iterations, spec.option.ls_iterations = 100, 50
    for a in spec.actuators:
        g, b = np.array(a.gainprm), np.array(a.biasprm)
        g[0], b[1] = g[0] * gain, b[1] * gain
        a.gainprm, a.biasprm = g, b
    return spec


def draw_plant(family: str, rng: np.random.Generator) -> Plant:
    if family == "pendulum":
        mass, length = rng.uniform(0.2, 1.5), rng.uniform(0.05, 0.2)
        inertia = mass * length**2
        w = 2 * np.pi * rng.uniform(1.5, 6.0)
        kp = max(w * w * inertia, 2.5 * 9.81 * mass * length)
        kv = 2 * rng.uniform(0.1, 0.6) * np.sqrt(kp * inertia)
        h = float(rng.choice([0.001, 0.002]))

        def build(gain, mass=mass, length=length, kp=kp, kv=kv, h=h):
            from helom.sim2real.benches import pendulum_xml

            return mujoco.MjSpec.from_string(pendulum_xml(mass, length, gain * kp, kv, timestep=h))

        return Plant(family, ["pendulum"], build, h, info=dict(mass=mass, length=length, kp=kp, kv=kv))
    if family in ("chain2", "chain3"):
        n = int(family[-1])
        spatial = n == 3
        links = _draw_links(rng, n, spatial)
        h = float(rng.choice([0.001, 0.002]))
        joints = [f"j{k}" for k in range(n)]
        return Plant(
            family,
            joints,
            lambda gain, links=links, h=h, spatial=spatial: _arm_spec(links, h, gain, spatial),
            h,
            info=dict(kp=[L["kp"] for L in links], kv=[L["kv"] for L in links]),
        )
    if family == "daisy_leg":
        leg = str(rng.choice(LEGS))
        joints = [f"{leg}_J1_base", f"{leg}_J2_shoulder", f"{leg}_J3_elbow"]
        m = _daisy_spec(1.0, False).compile()
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
        rng_ = np.array([m.jnt_range[i] for i in ids])
        return Plant(
            family,
            joints,
            lambda gain: _daisy_spec(gain, False),
            float(m.opt.timestep),
            center=rng_.mean(axis=1),
            span=0.3 * (rng_[:, 1] - rng_[:, 0]) / 2,
            info=dict(leg=leg),
        )
    if family == "whole_robot":
        from helom.model.daisy import JOINT_NAMES

        walking = [j for j in JOINT_NAMES if j.split("_")[0] in ("L3", "L4", "L5", "L6")]
        other = [j for j in JOINT_NAMES if j not in walking]
        m = _daisy_spec(1.0, True).compile()
        return Plant(
            family,
            walking,
            lambda gain: _daisy_spec(gain, True),
            float(m.opt.timestep),
            whole_robot=True,
            other_joints=other,
            info=dict(legs="L3-L6"),
        )
    raise KeyError(family)


def add_floor(spec: mujoco.MjSpec, friction: float = 1.0) -> None:
    """The ground plane helom.model.scene.build_scene adds (the workflow's floor scene has the same)."""
    from helom.model.scene import GROUND_CONAFFINITY, GROUND_CONTYPE

    floor = spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    floor.contype, floor.conaffinity = GROUND_CONTYPE, GROUND_CONAFFINITY
    floor.friction = [friction, 0.005, 0.0001]


def servo_of(spec: mujoco.MjSpec, joint: str):
    for a in spec.actuators:
        if a.target == joint and a.trntype == mujoco.mjtTrn.mjTRN_JOINT and a.biasprm[1] != 0:
            return a
    raise KeyError(joint)


def apply_truth(spec: mujoco.MjSpec, model: mujoco.MjModel, joint: str, effects: dict, dyn: dict) -> None:
    """Put one joint's hidden effects into the truth spec (MuJoCo API only). Speed- and load-dependent
    friction cannot be written as MuJoCo fields: their parameters go to `dyn[joint]` for the truth
    simulation's per-step update (benchmark.simulate)."""
    h = spec.option.timestep
    jt = spec.joint(joint)
    act = servo_of(spec, joint)
    if any(e in effects for e in ("coulomb_friction", "stribeck_friction", "load_friction")):
        # real dry friction holds: a nearly hard friction constraint (MuJoCo's default creeps)
        jt.solref_friction = [2 * h, 1.0]
        jt.solimp_friction = [0.999, 0.999, 0.001, 0.5, 2.0]
    for name, p in effects.items():
        if name == "delay":
            act.delay, act.nsample, act.interp = p["delay"], int(np.ceil(p["delay"] / h)) + 3, 1
        elif name == "coulomb_friction":
            jt.frictionloss += p["friction"]
        elif name == "viscous_damping":
            if np.ndim(jt.damping) == 0:
                jt.damping = float(jt.damping) + p["damping"]
            else:
                d = np.array(jt.damping, dtype=float)
                d[0] += p["damping"]
                jt.damping = d
        elif name == "armature":
            jt.armature += p["armature"]
        elif name == "torque_limit":
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-p["tau_max"], p["tau_max"]]
        elif name == "gain_scale":
            g, b = np.array(act.gainprm), np.array(act.biasprm)
            g[0], b[1] = g[0] * p["kp_scale"], b[1] * p["kp_scale"]
            act.gainprm, act.biasprm = g, b
        elif name == "servo_damping":  # the servo controller's D term (not drawn by the benchmark)
            b = np.array(act.biasprm)
            b[2] -= p["kd"]
            act.biasprm = b
    st, lf = effects.get("stribeck_friction"), effects.get("load_friction")
    if st or lf:
        dyn[joint] = (
            st["static"] if st else 0.0,
            st["velocity"] if st else 1.0,
            lf["coefficient"] if lf else 0.0,
        )
        spec.add_numeric(name=DYNAMIC_FRICTION + joint, data=list(dyn[joint]), size=3)
    se, bl = effects.get("series_elasticity"), effects.get("backlash")
    if se or bl:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        bid = int(model.jnt_bodyid[jid])
        pid = int(model.body_parentid[bid])
        parent = spec.worldbody if pid == 0 else spec.body(model.body(pid).name)
        jm = (se or bl)["rotor_inertia"]
        if se:
            k, w = se["stiffness"], 0.0
        else:
            # backlash: a stiff contact at the dead band's ends (omega h = 0.3, as stiff as stable)
            dof = int(model.jnt_dofadr[jid])
            d = mujoco.MjData(model)
            mujoco.mj_forward(model, d)
            M = np.zeros((model.nv, model.nv))
            mujoco.mj_fullM(model, d, M)
            il = M[dof, dof] + effects.get("armature", {}).get("armature", 0.0)
            k, w = 0.09 * jm * il / (jm + il) / h**2, bl["width"]
        rotor = parent.add_body(
            name=joint + ROTOR, pos=model.body_pos[bid].copy(), quat=model.body_quat[bid].copy()
        )
        rotor.add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1e-3, 0, 0], mass=1e-6, contype=0, conaffinity=0
        )
        rotor.add_joint(
            name=joint + ROTOR,
            type=mujoco.mjtJoint(model.jnt_type[jid]),
            pos=model.jnt_pos[jid].copy(),
            axis=model.jnt_axis[jid].copy(),
            armature=jm,
            damping=0.0,  # a bare rotor, whatever the model's joint defaults
            frictionloss=0.0,
            stiffness=0.0,
        )
        act.target = joint + ROTOR
        if getattr(act, "inheritrange", 0) > 0:
            act.inheritrange = 0
            a = model.actuator(act.name).id
            act.ctrlrange, act.ctrllimited = (
                model.actuator_ctrlrange[a].copy(),
                mujoco.mjtLimited.mjLIMITED_TRUE,
            )
        ten = spec.add_tendon(name=joint + SPRING)
        ten.wrap_joint(joint, 1.0)
        ten.wrap_joint(joint + ROTOR, -1.0)
        ten.stiffness = [k, 0.0, 0.0]
        ten.springlength = [-0.5 * w, 0.5 * w]
