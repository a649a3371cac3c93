#!/usr/bin/env python3
"""Generate a two-person clip from a prompt and plot both people's root trajectories (top view,
x-z ground plane, and root height over time) to a PNG with matplotlib.

    python3 samples/python/plot_roots.py [--model DIR] [--out roots.png] [--seconds S]
                                         [--seed N] [--no-physics] "two people shake hands"

Needs the physiinter package (`pip install bindings/python`, or run from the repository) and
the ONNX Runtime library ($PHYSIINTER_ORT_LIB or .ort/libonnxruntime.so from scripts/setup.sh).
"""
import argparse
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
try:
    import physiinter
except ImportError:  # run from a source checkout without installing
    sys.path.insert(0, str(REPO / "bindings" / "python"))
    import physiinter

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("prompt")
    ap.add_argument("--model", default=os.environ.get("PHYSIINTER_MODEL"))
    ap.add_argument("--ort", default=os.environ.get("PHYSIINTER_ORT_LIB") or str(REPO / ".ort" / "libonnxruntime.so"))
    ap.add_argument("--out", default="roots.png")
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-physics", action="store_true")
    a = ap.parse_args(argv)

    gen = physiinter.Generator(a.model, ort_library=a.ort)

    def progress(p):
        if p.stage == "denoise" and p.total_steps and p.step in (p.total_steps // 2, p.total_steps):
            print(f"  denoising {p.step}/{p.total_steps}", file=sys.stderr)

    clip, report = gen.generate(a.prompt, seconds=a.seconds, seed=a.seed,
                                physics=not a.no_physics, progress=progress, report=True)
    pos = clip.positions()  # persons x frames x 24 x 3, metres, Y up
    roots = pos[:, :, 0, :]
    t = np.arange(clip.frames) / clip.fps

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.8))
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red"]
    for p in range(clip.persons):
        c = colors[p % len(colors)]
        ax1.plot(roots[p, :, 0], roots[p, :, 2], color=c, label=f"person {chr(65 + p)}")
        ax1.scatter(roots[p, 0, 0], roots[p, 0, 2], color=c, marker="o", s=30)
        ax1.scatter(roots[p, -1, 0], roots[p, -1, 2], color=c, marker="x", s=40)
        ax2.plot(t, roots[p, :, 1], color=c, label=f"person {chr(65 + p)}")
    ax1.set(xlabel="x (m)", ylabel="z (m)", title="root trajectories, top view (o start, x end)")
    ax1.set_aspect("equal", adjustable="datalim")
    ax1.grid(alpha=0.3)
    ax1.legend()
    ax2.set(xlabel="time (s)", ylabel="root height y (m)", title="root height")
    ax2.grid(alpha=0.3)
    fig.suptitle(f"\"{a.prompt}\"  ({report['model']}, seed {a.seed}, "
                 f"physics {'off' if a.no_physics else 'on'})")
    fig.tight_layout()
    fig.savefig(a.out, dpi=100)
    travel = np.linalg.norm(np.diff(roots[:, :, [0, 2]], axis=1), axis=-1).sum(axis=1)
    print(f"{clip.persons} persons x {clip.frames} frames; root travel (m): "
          + ", ".join(f"{v:.2f}" for v in travel))
    print(f"wrote {a.out}")
    clip.close()
    gen.close()


if __name__ == "__main__":
    main()
