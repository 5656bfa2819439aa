"""kernels/ is a package of its own: every module imports in a fresh interpreter without loading helom,
so another project can `import kernels` (README: the reusable kernels)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

CODE = """
import importlib, pkgutil, sys
import kernels
names = sorted(m.name for m in pkgutil.iter_modules(kernels.__path__))
for name in names:
    importlib.import_module("kernels." + name)
print(len(names), " ".join(m for m in sys.modules if m == "helom" or m.startswith("helom.")))
"""


def test_every_kernels_module_imports_without_helom():
    out = subprocess.run([sys.executable, "-c", CODE], cwd=ROOT, capture_output=True, text=True, check=True)
    count, *helom_modules = out.stdout.split()
    assert int(count) == len(list((ROOT / "kernels").glob("[a-z]*.py")))
    assert helom_modules == []
