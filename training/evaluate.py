"""Evaluates a bundle through the library's runtime: `physiinter generate --json` on a set of
prompts and seeds, with and without physical mapping; writes a JSON with the mean metrics,
timings and a Markdown table (used by the model card).

    python3 -m training.evaluate models/physiinter-default --out eval.json [--seeds 2] [--seconds 4]
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from .ablation import PROMPTS_GENERIC, run
from .skeleton import ROOT, _binary

KEYS = ["raw_pos_rot_mpjpe_mm", "mpjpe_pos_rot_mm", "penetration_mm", "float_mm", "skate_cm_s",
        "interpenetration_cm3", "jerk"]
PROMPTS = PROMPTS_GENERIC + ["two people do jumping jacks in sync", "two people give each other a high five and walk on",
                             "two people side by side: the first person runs forward, the second person walks forward"]


def evaluate(bundle: str, prompts, seeds: int, seconds: float, physics: bool, extra=()) -> dict:
    """Mean metrics over prompts x seeds, for both sides of each report: `before` (the model's
    own clip) and `after` (the returned clip: grounded and smoothed, then mapped when
    `physics`). Returns {"before": {...}, "after": {...}}."""
    rows = {"before": [], "after": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i, p in enumerate(prompts):
            for s in range(seeds):
                cmd = [_binary(), "generate", p, "--seconds", str(seconds), "--seed", str(s), "--json",
                       "--model", bundle, "-o", f"{tmp}/g{i}_{s}"]
                if not physics:
                    cmd.append("--no-physics")
                cmd += list(extra)
                j = json.loads(run(cmd, cwd=ROOT))
                for side, out in rows.items():
                    m = dict(j[side])
                    m["raw_pos_rot_mpjpe_mm"] = j.get("raw_pos_rot_mpjpe_mm", float("nan"))
                    m["seconds_wall"] = j.get("seconds_wall", float("nan"))
                    m["prompt"] = p
                    out.append(m)
    res = {}
    for side, rs in rows.items():
        out = {k: float(np.mean([r[k] for r in rs if k in r])) for k in KEYS + ["seconds_wall"]} | {"n": len(rs)}
        out["float_mm_per_prompt"] = {p: float(np.mean([r["float_mm"] for r in rs if r["prompt"] == p])) for p in prompts}
        res[side] = out
    return res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("bundle")
    ap.add_argument("--out", required=True)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--no-physics-only", action="store_true")
    ap.add_argument("--smooth", type=float, default=None,
                    help="passed to `physiinter generate --smooth` (σ in frames; 0 = keep the model's jitter)")
    a = ap.parse_args(argv)
    extra = [] if a.smooth is None else ["--smooth", str(a.smooth)]
    kin = evaluate(a.bundle, PROMPTS, a.seeds, a.seconds, False, extra)
    res = {"raw": kin["before"], "post": kin["after"]}
    if not a.no_physics_only:
        res["physics"] = evaluate(a.bundle, PROMPTS, a.seeds, a.seconds, True, extra)["after"]
    hdr = "| output | pos-vs-rot MPJPE of the raw model output (mm) | MPJPE pos-vs-rot of the clip (mm) | Penetration (mm) | Float (mm) | Skate (cm/s) | Interpenetration (cm³) | jerk (m/s³) | wall s / clip |"
    lines = [f"`python3 -m training.evaluate {a.bundle} --seeds {a.seeds} --seconds {a.seconds:g}{'' if a.smooth is None else f' --smooth {a.smooth:g}'}`: {len(PROMPTS)} prompts × "
             f"{a.seeds} seeds, {a.seconds:g} s clips, through `physiinter generate --json` (this 2-core machine).", "",
             hdr, "|---|---|---|---|---|---|---|---|---|"]
    labels = {"raw": "the model's own clip (the report's `before`)",
              "post": "grounded and smoothed, no physics (`--no-physics`)",
              "physics": "grounded, smoothed and mapped (product default)"}
    for k, v in res.items():
        label = labels[k]
        lines.append(f"| {label} | " + " | ".join(f"{v[x]:.1f}" for x in KEYS) + f" | {v['seconds_wall']:.2f} |")
    for k, v in res.items():
        label = {"raw": "of the model's own clips", "post": "grounded and smoothed, no physics",
                 "physics": "after mapping"}[k]
        per = "; ".join(f"{p}: {f:.1f}" for p, f in v["float_mm_per_prompt"].items())
        lines += ["", f"Float {label} per prompt (mm, mean over seeds): {per}."]
    res["text"] = "\n".join(lines)
    res["prompts"] = PROMPTS
    Path(a.out).write_text(json.dumps(res, indent=1))
    print(res["text"])


if __name__ == "__main__":
    main()
