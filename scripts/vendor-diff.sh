#!/usr/bin/env bash
# Prints PhysiInter's patches to the vendored crates (third_party/README.md): the diff of
# third_party/ against the commit that added parry3d 0.31.1 unmodified (rapier3d 0.36.1 was
# added unmodified in the commit before it). Extra arguments go to `git diff` (e.g. --stat).
set -euo pipefail
cd "$(dirname "$0")/.."
base="$(git log --format=%H -1 --grep='^third_party/parry3d: parry3d 0.31.1 as published')"
if [[ -z "$base" ]]; then
    echo "vendor-diff: the commit that added the published parry3d is not in this history" >&2
    exit 1
fi
git diff "$@" "$base" -- third_party ':!third_party/README.md'
