#!/usr/bin/env bash
# On the GPU machine: the side-by-side benchmark against mjlab (issue 18); results into $OUT
# (peer.json, peer_mjlab.log, peer_helom.log, and warp_cache.tar.gz when it fits).
#   source .device/cN/recv.sh && bash scripts/device/peer.sh        # NUM_ENVS=4096, PEER_ARGS="..." optional
# Needs /tmp/site (scripts/device/stage.sh's chunks, unpacked by the last recv.sh) and mjlab's site:
# the chunk .device/peer (scripts/device/stage_peer.sh) carried in this call, or unpacked into
# /tmp/site_mjlab by an earlier call on the same warm machine.
set -uo pipefail
source scripts/device/env.sh  # PYTHONUNBUFFERED, the carried Warp kernel cache, save_warp_cache
site=${HELOM_SITE:-/tmp/site}
peer=${MJLAB_SITE:-/tmp/site_mjlab}
chunk=${PEER_DIR:-.device/peer}
if [ ! -d "$site/warp" ]; then
  echo "peer.sh: $site has no warp: source the last chunk's recv.sh first (scripts/device/stage.sh)"; exit 2
fi
if [ -f "$chunk/KEY" ]; then
  key=$(cat "$chunk/KEY")
  if [ ! -f "$peer/.peer-$key" ]; then
    rm -rf "$peer" && mkdir -p "$peer" || exit 2
    xz -dc "$chunk/mjlab_site.$key.tar.xz" | tar -C "$peer" -xf - || { echo "peer.sh: unpacking $chunk failed"; exit 2; }
    echo "peer.sh: mjlab site unpacked into $peer ($(du -sh "$peer" | cut -f1))"
  fi
elif ! ls "$peer"/.peer-* >/dev/null 2>&1; then
  echo "peer.sh: no $chunk carried and no $peer on this machine: carry .device/peer"; exit 2
fi
# warp-lang, glfw and pyopengl of mjlab's site are those of $site (a second warp does not fit a call):
# linked into it, so the mjlab process still has one site directory on its path.
for pat in warp 'warp_lang-*.dist-info' glfw 'glfw-*.dist-info' OpenGL 'pyopengl-*.dist-info' 'PyOpenGL-*.dist-info'; do
  for src in "$site"/$pat; do
    [ -e "$src" ] && ln -sfn "$src" "$peer/$(basename "$src")"
  done
done
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>/dev/null
# shellcheck disable=SC2086  # PEER_ARGS is a word list on purpose
python scripts/bench_peer.py --device "${DEVICE:-cuda}" --num-envs "${NUM_ENVS:-4096}" --helom-site "$site" \
  --mjlab-site "$peer" --out "$OUT/peer.json" --logs "$OUT" ${PEER_ARGS:-}
rc=$?
save_warp_cache
ls -la "$OUT"
exit $rc
