# Sourced by controllers.sh and planners.sh (GPU machine): a fine-tune or named variant that has no
# checkpoint of its own yet (none on this machine, carried in .device/resume or committed) starts from
# its parent's newest: this machine's run of the parent, else the parent's carried (RESUME_ROOT/PARENT) or
# committed light checkpoint,
# copied to where runs.sh looks first for a carried one (RESUME_ROOT/NAME/model_light.pt); runs.sh then
# continues it from the parent's iteration. No parent checkpoint: stop (it would train from scratch).
#   seed_from_parent NAME PARENT WHAT     (WHAT names the list in the error, e.g. VARIANTS)
# (runs.sh sources it too, for resume_source.)
#   resume_source NAME    prints where run NAME continues from (nothing: it has no checkpoint)

# Where a run continues from, in runs.sh's order: its newest checkpoint on this machine, else a light one
# carried in (RESUME_ROOT/NAME), else the committed one (LANDED_ROOT/NAME, scripts/device/land_run.py).
resume_source() {
  local f
  f=$(ls -t "${RUNS_ROOT:-/tmp/runs}/$1"/model_*.pt 2>/dev/null | head -1)
  [ -n "$f" ] && echo "$f" && return
  for f in "${RESUME_ROOT:-.device/resume}/$1/model_light.pt" "${LANDED_ROOT:-assets/checkpoints}/$1/model_light.pt"; do
    [ -f "$f" ] && echo "$f" && return
  done
  return 0
}

seed_from_parent() {
  local v=$1 parent=$2 what=$3 seed src
  seed=${RESUME_ROOT:-.device/resume}/$v
  if [ -z "$(resume_source "$v")" ]; then
    src=$(ls -t "${RUNS_ROOT:-/tmp/runs}/$parent"/model_*.pt 2>/dev/null | head -1)
    # else one carried in (scripts/device/restore_light.sh PARENT; not a seed this function wrote, which
    # is the grandparent's: the parent is not trained), else the committed one
    if [ -z "$src" ] && [ ! -f "${RESUME_ROOT:-.device/resume}/$parent/seeded_from" ]; then
      src=${RESUME_ROOT:-.device/resume}/$parent/model_light.pt
    fi
    [ -f "$src" ] || src=${LANDED_ROOT:-assets/checkpoints}/$parent/model_light.pt
    if [ ! -f "$src" ]; then
      echo "$what: $v fine-tunes $parent, which has no checkpoint here, carried or committed: train $parent" \
        "first (or restore its light checkpoint from git history and carry it:" \
        "bash scripts/device/restore_light.sh $parent)"; exit 2
    fi
    mkdir -p "$seed" && cp "$src" "$seed/model_light.pt" && echo "$src" >"$seed/seeded_from" &&
      echo "$v: starts from $src"
  fi
}
