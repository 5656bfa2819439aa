"""scripts/push_feasibility.py: the scripted forward push on the committed controller (short, CPU)."""

import json

import pytest

from scripts import push_feasibility


def test_rows_and_contact_friction(tmp_path):
    """contact_friction is read from the simulator's object-ground contacts: it must follow each rule
    applied to the scenario's two coefficients (object 0.3/0.6/0.8/0.6, ground 0.3/0.8/1.0/0.8)."""
    out = tmp_path / "f.json"
    args = ["--seconds", "0.8", "--friction-combine", "average", "max", "--out", str(out)]
    assert push_feasibility.main(args) == 0
    rows = json.loads(out.read_text())["rows"]
    mu = {"light": (0.3, 0.3), "middle": (0.6, 0.8), "heavy": (0.8, 1.0), "cylinder": (0.6, 0.8)}
    rule = {"average": lambda a, b: 0.5 * (a + b), "max": max}
    for combine in ("average", "max"):
        assert [r["object"] for r in rows[combine]] == list(mu)
        want = [rule[combine](*mu[r["object"]]) for r in rows[combine]]
        assert [r["contact_friction"] for r in rows[combine]] == pytest.approx(want, rel=1e-5), combine
        for r in rows[combine]:
            # the robot walks forward (+x) under vx 0.4 m/s: 0.32 m if it tracked from the first step
            assert 0.08 < r["robot_forward_m"] <= r["robot_moved_m"] + 1e-9 < 0.4, r
            assert 0 <= r["object_moved_m"] < 0.4, r


@pytest.mark.parametrize(
    "args, msg", [(["--seconds", "0"], "--seconds must be > 0"), (["--vx", "2"], "--vx 2.0")]
)
def test_bad_arguments_are_named(args, msg):
    with pytest.raises(SystemExit, match=msg):
        push_feasibility.main([*args, "--friction-combine", "max"])
