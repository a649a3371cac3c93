"""Measures one ONNX Runtime denoising step (batch 2 for guidance × 2 persons × F frames,
2 intra-op threads) for several denoiser designs, to pick the shipped size by measurement.

    python3 -m training.bench_design [--frames 300] [--threads 2] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np
import onnxruntime as ort
import torch

from .export import export_denoiser
from .model import Denoiser, ModelConfig, count_parameters

DESIGNS = [
    # (layers, width, heads, frames_per_token)
    (4, 256, 4, 1),
    (4, 256, 4, 2),
    (4, 256, 4, 4),
    (6, 256, 4, 4),
    (8, 256, 4, 4),
    (4, 384, 6, 4),
    (6, 384, 6, 4),
    (4, 512, 8, 4),
]


def time_step(path: str, frames: int, threads: int, reps: int = 7) -> float:
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.add_session_config_entry("session.intra_op.allow_spinning", "0")
    s = ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])
    feeds = {
        "x": np.random.randn(2, 2, frames, 264).astype(np.float32),
        "t": np.array([500, 500], dtype=np.int64),
        "text": np.random.randn(2, 384).astype(np.float32),
    }
    s.run(None, feeds)
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        s.run(None, feeds)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json")
    ap.add_argument("--intergen", action="store_true", help="also 8 layers x 1024, 1 frame/token")
    a = ap.parse_args()
    designs = list(DESIGNS)
    if a.intergen:
        designs.append((8, 1024, 8, 1))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for layers, width, heads, k in designs:
            cfg = ModelConfig(layers=layers, width=width, heads=heads, frames_per_token=k, ff_mult=2 if width < 1024 else 2)
            m = Denoiser(cfg).eval()
            m.randomize_output()
            p = os.path.join(tmp, "d.onnx")
            export_denoiser(m, p, verify=False)
            sec = time_step(p, a.frames, a.threads)
            row = dict(layers=layers, width=width, heads=heads, frames_per_token=k,
                       params=count_parameters(m), step_ms=round(sec * 1000, 1),
                       ms_10_steps=round(sec * 10000), ms_20_steps=round(sec * 20000))
            print(json.dumps(row), flush=True)
            rows.append(row)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"frames": a.frames, "threads": a.threads, "load_avg": os.getloadavg(), "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
