# Sourced by the GPU-machine scripts (after the last chunk's recv.sh: scripts/device/stage.sh): the environment they share, and the
# Warp kernel cache carried between sessions. Every machine starts bare, and compiling mujoco_warp's and
# helom's CUDA kernels costs a minute or two of each session's device time; a cache that came back from
# an earlier session (`save_warp_cache` below writes $OUT/warp_cache.tar.gz) and is carried in again as
# .device/warp_cache.tar.gz (git-excluded) is unpacked here first. Warp recompiles whatever changed.
export PYTHONUNBUFFERED=1 PYTHONPATH=$PWD:${PYTHONPATH:-}

# Warp's kernel cache folder: $WARP_CACHE_PATH, else Warp's default (asked only when needed).
_warp_cache_dir() {
  if [ -n "${WARP_CACHE_PATH:-}" ]; then echo "$WARP_CACHE_PATH"; return; fi
  python -c "import warp as wp; wp.config.quiet = True; wp.init(); print(wp.config.kernel_cache_dir)" 2>/dev/null | tail -1
}

_cache_in=${WARP_CACHE_IN:-.device/warp_cache.tar.gz}
[ -f "$_cache_in" ] || _cache_in=/root/.device-chunks/warp_cache.tar.gz  # kept by recv.sh from an earlier call
if [ -f "$_cache_in" ]; then
  _dir=$(_warp_cache_dir)
  if [ -n "$_dir" ] && [ ! -f "$_dir/.from-carry" ]; then
    mkdir -p "$_dir" && tar -xzf "$_cache_in" -C "$_dir" && touch "$_dir/.from-carry" &&
      echo "warp kernel cache: unpacked $_cache_in into $_dir ($(du -sh "$_dir" | cut -f1))"
  fi
fi

# Write the kernel cache to $OUT/warp_cache.tar.gz when it fits the device tool's 16 MB a file.
# Warp takes a module from its cache when the binary (.cubin / .ptx) and its .meta are there (warp's
# Module build skips compiling on exactly those two files); the generated CUDA sources (*.cu, 11 MB for
# mujoco_warp and helom) and the mathdx link-time objects (lto/, 6 MB) are only read when a module is
# compiled again, so they stay out: 2.7 MB instead of 10.6, small enough to ride with any chunk.
save_warp_cache() {
  local dir; dir=$(_warp_cache_dir)
  [ -n "$dir" ] && [ -d "$dir" ] || return 0
  local tmp=/tmp/warp_cache.tar.gz limit=${WARP_CACHE_MAX_BYTES:-15000000}
  tar -czf "$tmp" -C "$dir" --exclude=.from-carry --exclude='*.cu' --exclude=./lto . || return 0
  local size; size=$(stat -c %s "$tmp")
  if [ "$size" -le "$limit" ]; then
    mv "$tmp" "$OUT/warp_cache.tar.gz" && echo "warp kernel cache: $OUT/warp_cache.tar.gz ($size bytes)"
  else
    echo "warp kernel cache: $size bytes, over $limit: not returned"; rm -f "$tmp"
  fi
}
