#!/usr/bin/env bash
# The README's first command: the main job on the shipped default model. Text in, a
# physics-corrected two-person clip out: one BVH file per person and a filmstrip PNG, plus a
# report of the physical metrics before and after physical mapping.
#
#   scripts/demo.sh ["PROMPT"] [extra `physiinter generate` flags, e.g. --seconds 6 --seed 3]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
scripts/setup.sh >/dev/null
source scripts/env.sh
prompt="${1:-two people shake hands}"
shift || true
out="$root/out/demo"
mkdir -p "$out"

echo "== generate \"$prompt\" with models/default (physical mapping on)"
"$PHYSIINTER_BIN" generate "$prompt" --seconds 4 --seed 1 "$@" -o "$out/interaction"
echo "== wrote $out/interaction_0.bvh, $out/interaction_1.bvh (File > Import > BVH in Blender)"
echo "   and the filmstrip $out/interaction.png"
