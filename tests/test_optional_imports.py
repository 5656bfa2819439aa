"""Training runs where only torch, warp, mujoco and mujoco_warp exist (the GPU machine): the mesh and USD
libraries are imported lazily, by the code paths that need them."""

import subprocess
import sys

BLOCKED = ("trimesh", "coacd", "pxr")


def test_training_and_eval_modules_import_without_mesh_and_usd_libraries() -> None:
    code = (
        "import sys\n"
        f"for name in {BLOCKED!r}:\n"
        "    sys.modules[name] = None  # any import of it raises ImportError\n"
        "import helom.envs.planner, helom.envs.planner_train, helom.envs.controller, helom.rl.runner\n"
        "import runpy\n"
        "for script in ('scripts/train.py', 'scripts/eval_push.py', 'scripts/eval_tracking.py'):\n"
        "    sys.argv = [script, '--help']\n"
        "    try:\n"
        "        runpy.run_path(script, run_name='__main__')\n"
        "    except SystemExit as e:\n"
        "        assert e.code == 0, (script, e.code)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
