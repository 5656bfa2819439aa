"""scripts/play.py headless on the CPU: a bounded run of the committed controller and planner, as mp4."""

from __future__ import annotations

import json
import shutil

import imageio.v3 as iio
import numpy as np
import pytest

from helom import ASSETS
from scripts import play

CONTROLLER = ASSETS / "checkpoints" / "controller"
PLANNER = ASSETS / "checkpoints" / "planner" / "export"
SMALL = ["--width", "64", "--height", "48", "--no-viewer"]

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")


@pytest.fixture(autouse=True)
def _no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


def _frames(path) -> int:
    return sum(1 for _ in iio.imiter(path))


def test_controller_steps_to_mp4(tmp_path, capsys):
    out = tmp_path / "walk.mp4"
    assert play.main([str(CONTROLLER), "--steps", "10", "--vx", "0.3", "--video", str(out), *SMALL]) == 0
    assert _frames(out) == 6  # 11 states (start + 10 steps) at 25 of the 50 Hz
    said = capsys.readouterr().out
    assert "10 steps: moved" in said and "fell: False" in said


def test_planner_steps_to_mp4(tmp_path, capsys):
    out = tmp_path / "push.mp4"
    args = [str(PLANNER / "policy.pt"), "--steps", "4", "--object", "cylinder", "--target", "1", "0", "0"]
    assert play.main([*args, "--video", str(out), *SMALL]) == 0
    assert _frames(out) == 3
    said = capsys.readouterr().out
    assert "4 steps" in said and "from its target" in said


def test_no_display_means_no_viewer_and_keys_change_the_command(tmp_path, monkeypatch):
    assert not play.has_display() or play.sys.platform == "darwin"
    monkeypatch.setenv("DISPLAY", ":0")
    assert play.has_display()
    cmd = np.zeros(9)
    keys = play.KeyCommands(cmd, ["vx", "vy", "wz", "a", "b", "c", "d", "e", "f"])
    for key in (play.KEY_UP, play.KEY_UP, play.KEY_LEFT, ord(","), ord("q")):
        keys.press(key)
    np.testing.assert_allclose(keys.command[:3], [0.1, 0.05, 0.1])
    keys.press(play.KEY_HOME)
    assert not keys.command.any() and not cmd.any()  # the caller's array is not changed


def test_bad_policy_paths(tmp_path):
    with pytest.raises(SystemExit, match="no policy file"):
        play.main([str(tmp_path)])
    shutil.copy(CONTROLLER / "policy.pt", tmp_path / "policy.pt")
    with pytest.raises(SystemExit, match="no sidecar beside the policy"):
        play.main([str(tmp_path)])
    (tmp_path / "policy.json").write_text(json.dumps({"format": "helom.policy/1", "env": {}}))
    with pytest.raises(SystemExit, match="neither a Controller nor a Planner"):
        play.main([str(tmp_path)])
