#!/usr/bin/env bash
# Prints PhysiInter's patches to the vendored crates (third_party/README.md): the diff of
# third_party/ against the commit that added parry3d 0.31.1 unmodified (rapier3d 0.36.1 was
# added unmodified in the commit before it). Extra arguments are `git diff` options (e.g.
# --stat), or paths after `--` to narrow the diff (e.g. -- third_party/parry3d).
set -euo pipefail
cd "$(dirname "$0")/.."
base="$(git log --format=%H -1 --grep='^third_party/parry3d: parry3d 0.31.1 as published')"
if [[ -z "$base" ]]; then
    echo "vendor-diff: the commit that added the published parry3d is not in this history" >&2
    exit 1
fi
opts=()
paths=(third_party ':!third_party/README.md')
while [[ $# -gt 0 ]]; do
    if [[ "$1" == "--" ]]; then shift; paths=("$@" ':!third_party/README.md'); break; fi
    opts+=("$1"); shift
done
git diff "${opts[@]}" "$base" -- "${paths[@]}"
