"""scripts/push_feasibility.py: the scripted forward push on the committed controller (short, CPU)."""

import json

import pytest

from scripts import push_feasibility


def test_rows_and_contact_friction(tmp_path):
    out = tmp_path / "f.json"
    assert (
        push_feasibility.main(["--seconds", "0.3", "--friction-combine", "average", "--out", str(out)]) == 0
    )
    rows = json.loads(out.read_text())["rows"]["average"]
    assert [r["object"] for r in rows] == ["light", "middle", "heavy", "cylinder"]
    assert [r["contact_friction"] for r in rows] == pytest.approx([0.3, 0.7, 0.9, 0.7])
    for r in rows:  # the robot walks forward under the constant command; nothing is NaN
        assert 0.005 < r["robot_moved_m"] < 0.5 and 0 <= r["object_moved_m"] < 0.5, r


@pytest.mark.parametrize(
    "args, msg", [(["--seconds", "0"], "--seconds must be > 0"), (["--vx", "2"], "--vx 2.0")]
)
def test_bad_arguments_are_named(args, msg):
    with pytest.raises(SystemExit, match=msg):
        push_feasibility.main([*args, "--friction-combine", "max"])
