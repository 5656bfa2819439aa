"""Land a training run that came back from the GPU machine: runs.sh's archive ($OUT/NAME.tar.gz) into
the committed run folder, so that the next session (any machine) continues it.

    python scripts/device/land_run.py FILES_AT/NAME.tar.gz [--dest assets/checkpoints/NAME]

Copies the light checkpoint (model_light.pt: what `--resume` continues), model.json, train_config.json,
training_curves.png and export/ (policy.pt, policy.json; not policy.onnx, see LEFT_OUT) over the
folder's; appends the archive's train.log lines for iterations the folder's train.log does not hold
yet (a warm machine's log repeats earlier calls, a bare machine's starts at the carried checkpoint);
appends the call's ledger line (ledger_entry.json) to ledger.jsonl unless it is there already, so
landing twice changes nothing. A first landing into a folder that holds another run's export at its
root (STALE) removes those files first.
Rewrites the GPU machine's run paths in the sidecar and configs (/tmp/runs/NAME/) to the committed
folders (assets/checkpoints/NAME/): a planner's sidecar then names its controller as committed.
Refuses an archive whose checkpoint is older than the folder's (it would rewind the run), naming both.
Committed, the folder's model_light.pt is what runs.sh continues on a bare machine (it travels in the tree).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))  # helom from this checkout, as light_checkpoint.py
_IT = re.compile(r"^it (\d+)/\d+ \|")
_DEVICE_RUN = re.compile(r"/tmp/runs/([A-Za-z0-9_.-]+)/")  # runs.sh's run folders on the GPU machine
COPIED = ("model_light.pt", "model.json", "train_config.json", "training_curves.png")
# every device call carries the whole working tree in 64 MiB beside a package chunk: the ONNX twin of
# policy.pt (1.8 MB for the Controller) is left out of runs in progress; scripts/export_onnx.py DEST/export
# writes it for the run that is picked
LEFT_OUT = ("policy.onnx",)


# One device call carries the working tree and its carried paths within 64 MiB: the tree must leave
# room for stage.sh's smallest package chunk (8 MiB) and the Warp kernel cache (env.sh, ~3 MiB).
CALL_MIB, SMALLEST_CHUNK_MIB, CACHE_MIB = 64, 8, 3


def tree_bytes(root: Path = ROOT) -> int | None:
    """Bytes of what a device call copies: tracked files and untracked ones git does not ignore."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", "-co", "--exclude-standard"], cwd=root, capture_output=True, check=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    files = (root / f.decode() for f in out.split(b"\0") if f)
    return sum(f.stat().st_size for f in files if f.is_file())


def tree_warning(tree: int, lights: dict[str, int]) -> str | None:
    """A warning when the tree leaves a device call too little room, naming the committed light
    checkpoints (`lights`: path -> bytes) that could move to git history; None when it fits."""
    room = (CALL_MIB - SMALLEST_CHUNK_MIB - CACHE_MIB) * 2**20
    if tree <= room:
        return None
    listed = ", ".join(f"{p} ({b / 2**20:.1f} MiB)" for p, b in sorted(lights.items(), key=lambda x: -x[1]))
    return (
        f"warning: the working tree is {tree / 2**20:.1f} MiB, over the {room / 2**20:.0f} MiB that leave a "
        f"device call ({CALL_MIB} MiB) room for a package chunk and the kernel cache: the next session's "
        "calls would not fit. Move a finished run's light checkpoint to git history (`git rm` it after "
        "committing, and name that commit in its README, as assets/checkpoints/planner/README.md does). "
        f"Committed light checkpoints: {listed or 'none'}"
    )


STALE = ("policy.pt", "policy.json", "model.json", "train.log", "training_curves.png")
"""An earlier run's files at a run folder's root: a folder never landed into (no ledger.jsonl) that holds
an exported policy.pt there (the 50-iteration smoke runs of 2026-12-13, exported by hand) holds another
run. Its first landing removes them (git history keeps them); kept, its train.log would swallow the new
run's first iterations (their numbers are "already there") and its policy.pt would sit beside export/."""


def stale_run_files(dest: Path) -> list[Path]:
    """The earlier run's files at `dest` that a first landing replaces (STALE); [] for a landed folder."""
    if (dest / "ledger.jsonl").is_file() or not (dest / "policy.pt").is_file():
        return []
    return [dest / f for f in STALE if (dest / f).is_file()]


def checkpoint_iteration(path: Path) -> int:
    """The iteration a (light) checkpoint was saved at (read without running code from the file)."""
    from helom.rl.checkpoint_io import load_checkpoint

    return int(
        load_checkpoint(path, "a light training checkpoint (scripts/device/light_checkpoint.py)")["iteration"]
    )


def new_log_lines(old: list[str], new: list[str]) -> list[str]:
    """The lines of `new` after its last iteration line that `old` already holds (all of `new` if none)."""
    done = max((int(m.group(1)) for m in map(_IT.match, old) if m), default=0)
    start = 0
    for i, line in enumerate(new):
        m = _IT.match(line)
        if m and int(m.group(1)) <= done:
            start = i + 1
    return new[start:]


def commit_paths(dest: Path) -> tuple[list[str], list[str]]:
    """Rewrite the GPU machine's run paths (/tmp/runs/NAME/...) in dest's sidecar and configs to the
    committed run folders (assets/checkpoints/NAME/...), so that a planner's sidecar names the
    controller it was trained on as this checkout holds it. Returns (rewritten, left: runs not here)."""
    rewritten: set[str] = set()
    left: set[str] = set()

    def swap(m: re.Match) -> str:
        committed = f"assets/checkpoints/{m.group(1)}/"
        if (ROOT / committed).is_dir():
            rewritten.add(m.group(0) + " -> " + committed)
            return committed
        left.add(m.group(0))
        return m.group(0)

    for f in (dest / "export" / "policy.json", dest / "train_config.json", dest / "model.json"):
        if f.is_file():
            text = f.read_text()
            new = _DEVICE_RUN.sub(swap, text)
            if new != text:
                f.write_text(new)
    return sorted(rewritten), sorted(left)


def land(archive: Path, dest: Path) -> dict:
    """Land `archive` into `dest`; returns what was done (iterations, log lines, ledger)."""
    name = archive.name.removesuffix(".tar.gz")
    with tempfile.TemporaryDirectory() as tmp:
        with tarfile.open(archive) as t:
            t.extractall(tmp, filter="data")
        src = Path(tmp) / name
        if not (src / "model_light.pt").is_file():
            raise SystemExit(f"{archive}: no {name}/model_light.pt inside (runs.sh's archive of run {name}?)")
        it_new = checkpoint_iteration(src / "model_light.pt")
        if (dest / "model_light.pt").is_file():
            it_old = checkpoint_iteration(dest / "model_light.pt")
            if it_new < it_old:
                raise SystemExit(
                    f"{archive}: checkpoint at iteration {it_new} is older than {dest / 'model_light.pt'} "
                    f"(iteration {it_old}); not landed"
                )
        dest.mkdir(parents=True, exist_ok=True)
        stale = stale_run_files(dest)
        for f in stale:
            f.unlink()
        for f in COPIED:
            if (src / f).is_file():
                shutil.copy2(src / f, dest / f)
        if (src / "export").is_dir() and any((src / "export").iterdir()):
            (dest / "export").mkdir(exist_ok=True)
            for f in (src / "export").iterdir():
                if f.name not in LEFT_OUT:
                    shutil.copy2(f, dest / "export" / f.name)
            for name in LEFT_OUT:  # an earlier landing's copy is stale now
                (dest / "export" / name).unlink(missing_ok=True)
        paths, unlanded = commit_paths(dest)
        added: list[str] = []
        if (src / "train.log").is_file():
            old = (dest / "train.log").read_text().splitlines() if (dest / "train.log").is_file() else []
            added = new_log_lines(old, (src / "train.log").read_text().splitlines())
            with (dest / "train.log").open("a") as f:
                f.writelines(line + "\n" for line in added)
        ledger = "none in the archive"
        if (src / "ledger_entry.json").is_file():
            rec = json.loads((src / "ledger_entry.json").read_text())
            path = dest / "ledger.jsonl"
            have = [json.loads(line) for line in path.read_text().splitlines()] if path.is_file() else []
            key = (rec.get("date"), rec.get("iteration_end"))
            if any((r.get("date"), r.get("iteration_end")) == key for r in have):
                ledger = "already there"
            else:
                with path.open("a") as f:
                    f.write(json.dumps(rec, sort_keys=True) + "\n")
                span = f"{rec.get('iteration_start')}->{rec.get('iteration_end')}"
                ledger = f"+ {rec.get('date')} {rec.get('device')} it {span}"
    return {
        "name": name,
        "iteration": it_new,
        "log_lines": len(added),
        "ledger": ledger,
        "paths": paths,
        "unlanded": unlanded,
        "removed": [f.name for f in stale],
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("archive", type=Path, help="runs.sh's NAME.tar.gz as it came back")
    p.add_argument("--dest", type=Path, help="the committed run folder (default assets/checkpoints/NAME)")
    a = p.parse_args(argv)
    if not a.archive.is_file():
        sys.exit(f"scripts/device/land_run.py: {a.archive}: no such archive")
    name = a.archive.name.removesuffix(".tar.gz")
    dest = a.dest or ROOT / "assets" / "checkpoints" / name
    done = land(a.archive, dest)
    print(
        f"{dest}: iteration {done['iteration']}, {done['log_lines']} train.log lines added, "
        f"ledger {done['ledger']}"
    )
    if done["removed"]:
        print(
            f"  removed the earlier run's {', '.join(done['removed'])} from {dest} (a first landing; git "
            f"history keeps them: `git log -- {dest}/policy.pt`); its README.md is yours to rewrite"
        )
    for line in done["paths"]:
        print(f"  sidecar path {line}")
    for path in done["unlanded"]:
        print(f"  warning: the sidecar names {path}, a run not landed here: land it, then land this again")
    print(
        f"commit {dest}: the next call's runs.sh continues run {name} from its model_light.pt "
        "(the working tree travels with every call)"
    )
    tree = tree_bytes()
    if tree is not None:
        lights = {
            str(p.relative_to(ROOT)): p.stat().st_size for p in (ROOT / "assets").glob("**/model_light.pt")
        }
        warning = tree_warning(tree, lights)
        if warning:
            print(warning)


if __name__ == "__main__":
    main()
