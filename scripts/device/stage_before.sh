#!/usr/bin/env bash
# Stage the tree of the commit before issue 13's change (668912e: planner driving the controller env
# through its private parts, no planner CUDA graph) as .device/before.tar.gz (git-excluded, ~2 MB), so
# that scripts/device/bench.sh measures the training rows before and after in the same GPU call.
#   bash scripts/device/stage_before.sh [COMMIT]
# then carry ".device/before.tar.gz" beside the last chunk: source .device/cN/recv.sh && bash scripts/device/bench.sh
set -euo pipefail
rev=${1:-668912e}
mkdir -p .device
grep -qx '/.device/' .git/info/exclude 2>/dev/null || echo '/.device/' >> .git/info/exclude
# the code, the robot and the controller as that tree had it (its sidecar format: the tree checks it)
git archive "$rev" -- helom kernels scripts assets pyproject.toml ':!assets/checkpoints/planner*' \
  ':!assets/checkpoints/controller/*.onnx' ':!assets/checkpoints/controller/*.png' | gzip -9 > .device/before.tar.gz
echo "$rev" > .device/before.rev
echo ".device/before.tar.gz: $(git rev-parse --short "$rev") ($(du -h .device/before.tar.gz | cut -f1))"
