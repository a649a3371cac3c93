#!/usr/bin/env bash
# The README's first command: the most complete main job the project has today — retarget a
# real two-person CMU take (20_02 + 21_02, two people walking arm in arm) onto the standard
# skeleton, write it as BVH, and print the clip's info as JSON.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
scripts/setup.sh >/dev/null
source scripts/env.sh
data="$root/../shared/data/cmu"
out="$root/out/demo"
mkdir -p "$out"

echo "== retarget CMU 20_02 + 21_02 (two persons) to the standard skeleton"
"$PHYSIINTER_BIN" convert "$data/20_02.bvh" "$data/21_02.bvh" -o "$out/arm_in_arm"
echo "== info of the retargeted clip"
"$PHYSIINTER_BIN" info "$out/arm_in_arm_0.bvh" "$out/arm_in_arm_1.bvh"
echo "== wrote $out/arm_in_arm_0.bvh and _1.bvh (import them in Blender: File > Import > BVH)"
