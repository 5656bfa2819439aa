#!/usr/bin/env bash
# Stage mjlab's stack (issue 18's peer benchmark) for the GPU machine as ONE compressed chunk that
# travels beside scripts/device/stage.sh's last chunk (.device/cN) in the same call.
#
# From the project root, here:   bash scripts/device/stage_peer.sh
# writes .device/peer/ (git-ignored through .git/info/exclude's /.device/): mjlab_site.<key>.tar.xz,
# KEY and SIZES. On the GPU machine scripts/device/peer.sh unpacks it into /tmp/site_mjlab, a site
# directory of its own: mjlab pins mujoco 3.11 / mujoco-warp 3.11, this project runs 4.0.1 / 4.0.0,
# so the two stacks run in two processes, each with one site directory on PYTHONPATH.
#
# What is NOT in the chunk, and why:
#   warp-lang   the copy already in /tmp/site (1.19.0, from .device/c0..cN) is linked in on the device;
#               mjlab 1.6.0 asks for warp-lang>=1.14 and mujoco-warp 3.11.0 for >=1.14. Alone it is
#               larger than a call may carry.
#   glfw, pyopengl   linked from /tmp/site likewise (mujoco.viewer imports glfw at import time).
#   torch, numpy, scipy, tensorboard, onnx, onnxscript, tqdm, requests, rich, networkx, xxhash,
#               imageio, pillow, cloudpickle, pyyaml, absl-py, etils: the GPU image has them.
#   wandb, imageio-ffmpeg, mediapy (+ IPython): replaced by the stubs in benchmarks/peer/stubs/
#               (62 MB, 165 MB and IPython's tree; mjlab imports them at import time but the benchmark
#               never logs to W&B nor records video).
#
# PEER_PY=3.11 PEER_SITE=DIR bash scripts/device/stage_peer.sh --site-only
#   builds the same set unpacked into DIR for this machine's Python instead (the CPU test of the
#   mjlab side: scripts/bench_peer.py --mjlab-site DIR); PEER_LOCAL=1 adds what the device links in
#   from /tmp/site (warp-lang 1.19.0, glfw, pyopengl), so that DIR stands alone like /tmp/site_mjlab.
set -euo pipefail
root=$(pwd)
out=${PEER_OUT:-$root/.device/peer}
py=${PEER_PY:-3.12}
pkgs=(
  mjlab==1.6.0 mujoco==3.11.0 mujoco-warp==3.11.0 rsl-rl-lib==5.4.2
  tensordict==0.15.7 pyvers==0.2.3 tyro==1.0.17 docstring-parser==0.18.0 typeguard==4.7.0
  prettytable==3.19.0 wcwidth==0.9.6 gitpython==3.2.1 gitdb==4.0.12 smmap==5.0.3
  viser==1.1.1 mjviser==0.0.14 trimesh==5.2.5 msgspec==0.23.0 websockets==16.1.1 zstandard==0.26.0
)
[[ "${PEER_LOCAL:-0}" == 1 ]] && pkgs+=(warp-lang==1.19.0 glfw==2.11.1 pyopengl==3.1.10)
site_only=0
[[ "${1:-}" == "--site-only" ]] && site_only=1
key=$( (printf "%s\n" "$py" "${pkgs[@]}"; cat "$0" "$root"/benchmarks/peer/stubs/*/__init__.py) | sha1sum | cut -c1-12)
grep -qx '/.device/' .git/info/exclude 2>/dev/null || echo '/.device/' >> .git/info/exclude
# What one call carries: the working tree (tracked + untracked-not-ignored files) + the carried folders.
sizes() {
  local tree last c peer total
  tree=$( (git ls-files -z; git ls-files -z --others --exclude-standard) | sort -zu | xargs -0 stat -c %s 2>/dev/null \
    | awk '{s+=$1} END {print s+0}')
  last=$(cd "$root" && ls -d .device/c[0-9]* 2>/dev/null | sort -V | tail -1)  # scripts/device/stage.sh's last chunk
  c=$(du -cb "$root/${last:-.device/c0}" 2>/dev/null | tail -1 | cut -f1)
  peer=$(du -cb "$out" | tail -1 | cut -f1)
  total=$((tree + c + peer))
  echo "one call with $last and the peer chunk: tree $(mib "$tree") + $last $(mib "$c") + peer $(mib "$peer") = $(mib "$total") MiB (limit 64)"
  if [[ $total -le $((62 * 1048576)) ]]; then
    echo "  carry [\"$last\", \".device/peer\"]  command: source $last/recv.sh && bash scripts/device/peer.sh"
  else
    echo "  too close to 64 MiB: carry .device/peer in a call of its own right after $last's:"
    echo "  carry [\"$last\"]  command: source $last/recv.sh"
    echo "  carry [\".device/peer\"]  command: source $last/recv.sh && bash scripts/device/peer.sh"
  fi
}
mib() { awk -v b="$1" 'BEGIN {printf "%.1f", b / 1048576}'; }
if [[ $site_only == 0 && -f "$out/KEY" && "$(cat "$out/KEY")" == "$key" ]]; then
  echo "staged peer chunk is current ($key): $(ls "$out"/*.tar.xz)"; sizes; exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 -m pip download -q --no-deps --only-binary=:all: --python-version "$py" --implementation cp \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
  --platform manylinux2014_x86_64 --platform manylinux1_x86_64 --platform manylinux_2_34_x86_64 \
  --platform manylinux_2_35_x86_64 -d "$tmp/whl" "${pkgs[@]}"
site="$tmp/site"
[[ $site_only == 1 ]] && site=${PEER_SITE:?PEER_SITE=DIR names where --site-only unpacks}
rm -rf "$site"; mkdir -p "$site"
for w in "$tmp"/whl/*.whl; do python3 -m zipfile -e "$w" "$site"; done
cp -r "$root"/benchmarks/peer/stubs/* "$site"/
# Not imported by the benchmark, removed to fit the call: tests; the G1 / YAM meshes (the task builds
# the Go1 only; their XMLs stay, since mjlab's task configs check that they exist at import); mujoco's
# experimental studio/imgui extensions (28 MB) and C headers; zstandard's second (cffi) backend, 12 MB
# (it imports its C backend first).
rm -rf "$site"/mujoco_warp/_src/*_test.py "$site"/mujoco_warp/test_data "$site"/warp/examples "$site"/warp/tests
rm -rf "$site"/mujoco/experimental "$site"/mujoco/include "$site"/zstandard/_cffi.* "$site"/zstandard/backend_cffi.py
find "$site"/mjlab/asset_zoo/robots/unitree_g1 "$site"/mjlab/asset_zoo/robots/i2rt_yam \
  \( -name '*.stl' -o -name '*.STL' -o -name '*.obj' \) -delete
find "$site" -name __pycache__ -prune -exec rm -rf {} +
echo "$key" > "$site/.peer-$key"
if [[ $site_only == 1 ]]; then echo "unpacked into $site ($(du -sh "$site" | cut -f1))"; exit 0; fi
echo "compressing (a few minutes)..."
rm -rf "$out"; mkdir -p "$out"
tar -C "$site" -cf - . | xz -T0 -9 > "$out/mjlab_site.$key.tar.xz"
echo "$key" > "$out/KEY"
(cd "$tmp/whl" && ls) > "$out/WHEELS"
du -b "$out/mjlab_site.$key.tar.xz" | cut -f1 > "$out/SIZE"
echo "staged: $(du -h "$out/mjlab_site.$key.tar.xz" | cut -f1) in $out"
sizes
