#!/usr/bin/env python3
"""Build the installable Blender add-on zip: the add-on, the physiinter Python package with the
native library next to it, the ONNX Runtime library (lib/) and the default model bundle
(models/default/).

    python3 bindings/blender/package.py [--out DIR] [--lib PATH] [--ort PATH] [--model DIR]

Defaults: target/release/libphysiinter.so, .ort/libonnxruntime.so (scripts/setup.sh), and
models/default (a trained bundle; pass --model for another, e.g. models/tiny-random).
Install the zip in Blender: Edit > Preferences > Add-ons > Install (3.4 - 4.1), or drag it in
(4.2+, legacy add-on). Prints the zip's path.
"""

import argparse
import os
import sys
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
ADDON = "physiinter_blender"


def _version():
    for line in (HERE / ADDON / "blender_manifest.toml").read_text().splitlines():
        if line.startswith("version"):
            return line.split("=", 1)[1].strip().strip('"')
    return "0"


def build(out_dir, lib, ort, model):
    """Write the zip and return its path."""
    for what, p in [("native library", lib), ("ONNX Runtime library", ort)]:
        if not p.is_file():
            raise SystemExit(f"package: {what} not found at {p}")
    if not (model / "manifest.json").is_file():
        raise SystemExit(f"package: no model bundle at {model} (pass --model DIR)")
    out_dir.mkdir(parents=True, exist_ok=True)
    zpath = out_dir / f"{ADDON}-{_version()}.zip"
    tmp = zpath.with_suffix(".zip.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        def add(src, arc):
            z.write(src, f"{ADDON}/{arc}")

        for f in sorted((HERE / ADDON).rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts:
                add(f, f.relative_to(HERE / ADDON).as_posix())
        pkg = REPO / "bindings" / "python" / "physiinter"
        for f in sorted(pkg.glob("*.py")):
            add(f, f"physiinter/{f.name}")
        add(lib.resolve(), f"physiinter/{lib.name}")  # "next to the package"
        add(ort.resolve(), f"lib/{ort.name}")
        for f in sorted(model.iterdir()):
            if f.is_file():
                add(f.resolve(), f"models/default/{f.name}")
    os.replace(tmp, zpath)
    return zpath


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    ap.add_argument("--out", type=Path, default=REPO / "out" / "blender")
    ap.add_argument("--lib", type=Path, default=target / "release" / "libphysiinter.so")
    ap.add_argument("--ort", type=Path, default=Path(os.environ.get("PHYSIINTER_ORT_LIB", REPO / ".ort" / "libonnxruntime.so")))
    ap.add_argument("--model", type=Path, default=REPO / "models" / "default")
    a = ap.parse_args(argv)
    ort = a.ort
    if ort.is_symlink() or ort.name == "libonnxruntime.so":
        real = ort.resolve()
        # keep the file name the runtime expects; the add-on looks for libonnxruntime.so*
        ort = real if real.is_file() else ort
    print(build(a.out, a.lib, ort, a.model))


if __name__ == "__main__":
    sys.exit(main())
