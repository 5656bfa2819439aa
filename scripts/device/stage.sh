#!/usr/bin/env bash
# Stage the Python packages the GPU machine lacks (warp-lang, mujoco, mujoco-warp, ...) as compressed
# chunks of CHUNK_MB MiB, one chunk per call. The workplace's own stage script (the device tool's notes)
# splits at 40 MiB in three chunks; every call also carries the whole working tree within 64 MiB, and
# this tree holds the committed light checkpoints of runs in progress (7-8 MB each), so the default
# chunk is what the tree leaves of 60 MiB (8 to 40): about 108 MiB in 7 calls of 17 MiB for a 43 MiB
# tree. The Warp kernel cache (.device/warp_cache.tar.gz, ~3 MiB of compiled kernels) rides with the last chunk
# when it fits, else in a call of its own (recv.sh keeps it on the machine for the calls after).
#
#   bash scripts/device/stage.sh        # writes .device/c0 ... .device/cN (git-excluded), prints the calls
# then back to back (a machine stays warm ~30 s between calls):
#   run carry [".device/c0"]  command: source .device/c0/recv.sh
#   ...
#   run carry [".device/cN", ".device/warp_cache.tar.gz"]  command: source .device/cN/recv.sh && bash scripts/device/...
# Later calls on the same warm machine: `source scripts/device/recv.sh` finds the install (/tmp/site).
set -euo pipefail
root=$(pwd)
out="$root/.device"
tree=$(git ls-files -co --exclude-standard -z | du -cb --files0-from=- 2>/dev/null | tail -1 | cut -f1)
tree_mb=$(( (tree + 1048575) / 1048576 ))
mb=${CHUNK_MB:-$(( 60 - tree_mb < 8 ? 8 : (60 - tree_mb > 40 ? 40 : 60 - tree_mb) ))}
pkgs=(warp-lang==1.19.0 mujoco==4.0.1 mujoco-core==4.0.1 mujoco-studio==4.0.1 mujoco-warp==4.0.0
      absl-py==2.5.1 etils==1.15.0 glfw==2.11.1 pyopengl==3.1.10 "$@")
key=$(printf '%s\n' "${pkgs[@]}" "chunk=${mb}M" | sha1sum | cut -c1-12)
grep -qx '/.device/' .git/info/exclude 2>/dev/null || echo '/.device/' >> .git/info/exclude
if [[ -f "$out/KEY" && "$(cat "$out/KEY")" == "$key" ]]; then
  echo "staged chunks are current ($key):"; du -sh "$out"/c*; exit 0
fi
keep=$(mktemp -d)  # keep what else is staged there (the kernel cache, mjlab's peer chunk)
for f in "$out"/warp_cache.tar.gz "$out"/peer; do [ -e "$f" ] && mv "$f" "$keep"/; done
rm -rf "$out"/c* "$out"/KEY "$out"/NCHUNKS; mkdir -p "$out"
mv "$keep"/* "$out"/ 2>/dev/null || true; rmdir "$keep"
tmp=$(mktemp -d)
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
  --platform manylinux2014_x86_64 --platform manylinux1_x86_64 --platform manylinux_2_34_x86_64 \
  --platform manylinux_2_35_x86_64 -d "$tmp/whl" "${pkgs[@]}"
mkdir -p "$tmp/site"
for w in "$tmp"/whl/*.whl; do python3 -m zipfile -e "$w" "$tmp/site"; done
rm -rf "$tmp/site/warp/examples" "$tmp/site/warp/tests"
echo "compressing (a few minutes)..."
tar -C "$tmp/site" -cf - . | xz -T0 -9 > "$tmp/site.tar.xz"
split -b "${mb}M" -d "$tmp/site.tar.xz" "$tmp/part.$key."
i=0
for p in "$tmp"/part.*; do
  mkdir -p "$out/c$i"; mv "$p" "$out/c$i/"
  cp "$(dirname "$0")/recv.sh" "$out/c$i/recv.sh"; i=$((i+1))
done
echo "$i" > "$out/NCHUNKS"; for d in "$out"/c*/; do echo "$i" > "$d/NCHUNKS"; echo "$key" > "$d/KEY"; done
echo "$key" > "$out/KEY"; rm -rf "$tmp"
echo "staged $i chunks of $mb MiB; the working tree is $tree_mb MiB of each call's 64:"; du -sh "$out"/c*
for ((k=0;k<i;k++)); do echo "  carry [\".device/c$k\"]  command: source .device/c$k/recv.sh"; done
if [ -f "$out/warp_cache.tar.gz" ]; then
  last=$((i - 1)); room=$(( 62 * 1048576 - tree - $(du -cb "$out/c$last" | tail -1 | cut -f1) ))
  if [ "$(stat -c %s "$out/warp_cache.tar.gz")" -le "$room" ]; then
    echo "  (the kernel cache rides with the last: carry [\".device/c$last\", \".device/warp_cache.tar.gz\"])"
  else
    echo "  carry [\".device/warp_cache.tar.gz\"]  command: source scripts/device/recv.sh   (the kernel cache, kept for later calls)"
  fi
fi
