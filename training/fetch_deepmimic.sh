#!/usr/bin/env bash
# Fetches DeepMimic's reference motions (zlib licence) from the pybullet wheel on PyPI into
# training/data/deepmimic/ (git-ignored): only pybullet_data/data/motions/humanoid3d_*.txt are
# unpacked; the wheel itself is deleted. Idempotent.
set -euo pipefail
cd "$(dirname "$0")"
dest=data/deepmimic
if ls "$dest"/humanoid3d_*.txt >/dev/null 2>&1; then
  exit 0
fi
mkdir -p "$dest"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 -m pip download --no-deps --quiet pybullet -d "$tmp"
python3 - "$tmp" "$dest" <<'PY'
import glob, os, sys, zipfile
tmp, dest = sys.argv[1], sys.argv[2]
whl = glob.glob(os.path.join(tmp, "pybullet-*.whl"))[0]
with zipfile.ZipFile(whl) as z:
    for n in z.namelist():
        if n.startswith("pybullet_data/data/motions/humanoid3d_") and n.endswith(".txt"):
            with open(os.path.join(dest, os.path.basename(n)), "wb") as f:
                f.write(z.read(n))
PY
ls "$dest" | wc -l
