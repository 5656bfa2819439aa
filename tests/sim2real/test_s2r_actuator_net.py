"""The actuator network learns a servo the ideal PD model does not describe (friction + saturation)."""

import mujoco
import numpy as np
import torch
from s2r_generator import make_case

from helom.sim2real import actuator_net as an
from helom.sim2real.nominal import extract
from helom.sim2real.recording import load_recording
from helom.sim2real.replay import replay


def test_net_beats_ideal_pd(tmp_path):
    truth = {
        "coulomb_friction": {"friction": 0.06},
        "torque_limit": {"tau_max": 0.5},
        "viscous_damping": {"damping": 0.03},
    }
    train, test = make_case(tmp_path, truth, seed=3)
    tr = [load_recording(p) for p in train]
    te = [load_recording(p) for p in test]
    hdt = tr[0].control_dt
    data_tr = an.torque_dataset(tr, 3, hdt)
    data_te = an.torque_dataset(te, 3, hdt)
    assert data_tr.source == "inverse_dynamics"
    net = an.train(data_tr, 3, hidden=(16, 16), steps=400)
    with torch.no_grad():
        pred = net(torch.from_numpy(data_te.x)).numpy()
    nom = extract(mujoco.MjModel.from_xml_path(str(te[0].model_path)), te[0].joint_names).joints[0]
    pd = an.pd_torque(data_te, nom.kp, nom.kvp, nom.kvv)
    rm = lambda a: float(np.sqrt(np.mean((a - data_te.tau) ** 2)))  # noqa: E731
    assert rm(pred) < 0.6 * rm(pd), (rm(pred), rm(pd))
    # the network drives a MuJoCo replay in place of the servo
    m = mujoco.MjModel.from_xml_path(str(te[0].model_path))
    r = te[0]
    tm = an.NetTorqueModel(net, hdt, m.opt.timestep, r.q[0], np.zeros(1), r.q_cmd[0])
    q = replay(m, r, torque_model=tm)
    assert np.isfinite(q).all()
    # and the replay it drives follows the recording more closely than the ideal servo's replay
    q_pd = replay(m, r)
    err = lambda a: float(np.sqrt(np.mean((a - r.q) ** 2)))  # noqa: E731
    assert err(q) < 0.5 * err(q_pd), (err(q), err(q_pd))  # 0.095 vs 0.375 rad when written
    # the numpy evaluation used by the replay is the torch network
    x = data_te.x[:5]
    with torch.no_grad():
        ref = net(torch.from_numpy(x)).numpy()
    got = np.stack([an.mlp_numpy(net.numpy_weights(), xi) for xi in x])
    np.testing.assert_allclose(got, ref, rtol=1e-9)
