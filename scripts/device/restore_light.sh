#!/usr/bin/env bash
# On this machine (not the GPU one): bring a run's light checkpoint back from git history into
# .device/resume/NAME/model_light.pt, where runs.sh (and seed_parent.sh, for a fine-tune of NAME)
# look for a carried one. A run's model_light.pt leaves the working tree when the tree would leave a
# device call too little room (scripts/device/land_run.py warns; the run's README names the commit);
# carry the restored file with the call that trains it or its fine-tune:
#   bash scripts/device/restore_light.sh ctrl_axes_p controller_hybrid
#   -> run(carry=[".device/resume/ctrl_axes_p", ...], command="... VARIANTS=ctrl_axes_p2 bash scripts/device/controllers.sh")
# Takes the newest committed version of assets/checkpoints/NAME/model_light.pt (the one in the tree if
# it is still there: nothing to restore, it travels with the tree). Writes nothing for a name it cannot
# find; exits 2 naming it.
set -uo pipefail
cd "$(git rev-parse --show-toplevel)" || exit 2
dest=${RESUME_ROOT:-.device/resume}
landed=${LANDED_ROOT:-assets/checkpoints}
[ $# -ge 1 ] || { echo "usage: bash scripts/device/restore_light.sh NAME [NAME ...]"; exit 2; }
status=0 carry=()
for name in "$@"; do
  path=$landed/$name/model_light.pt
  if [ -f "$path" ]; then  # tracked or just landed: a call carries the tree's untracked files too
    echo "$name: $path is in the working tree (it travels with every call): nothing to restore"
    continue
  fi
  # the newest commit that changed the path; if it deleted the file, its parent holds the last version
  commit=$(git rev-list -1 HEAD -- "$path")
  if [ -z "$commit" ]; then
    echo "$name: no commit ever held $path"; status=2; continue
  fi
  git cat-file -e "$commit:$path" 2>/dev/null || commit=$(git rev-parse "$commit^")
  if ! git cat-file -e "$commit:$path" 2>/dev/null; then
    echo "$name: $path is in no commit reachable from HEAD"; status=2; continue
  fi
  mkdir -p "$dest/$name" && git show "$commit:$path" >"$dest/$name/model_light.pt.tmp" &&
    mv "$dest/$name/model_light.pt.tmp" "$dest/$name/model_light.pt" &&
    rm -f "$dest/$name/seeded_from"  # the run's own checkpoint now, not a seed from its parent
  echo "$name: $dest/$name/model_light.pt from commit $(git rev-parse --short "$commit")" \
    "($(($(stat -c %s "$dest/$name/model_light.pt") / 1024)) KiB)"
  carry+=("\"$dest/$name\"")
done
[ ${#carry[@]} -gt 0 ] && echo "carry: [$(IFS=,; echo "${carry[*]}")]"
exit $status
