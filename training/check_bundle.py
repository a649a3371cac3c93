"""Loads an exported bundle in ONNX Runtime and checks it: manifest fields, shapes, finite
outputs, and (given the checkpoint) the denoiser's agreement with PyTorch (max abs error
< 1e-4). Exit status 1 on any failure.

    python3 -m training.check_bundle models/NAME [--checkpoint training/runs/X/model.pt]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from .export import TOL, _ort_session
from .model import Denoiser, ModelConfig


def check(bundle: Path, checkpoint: str | None) -> dict:
    man = json.loads((bundle / "manifest.json").read_text())
    assert man["format_version"] == 1, "format_version"
    for f in ("denoiser.onnx", "text_encoder.onnx", "tokenizer.json"):
        assert (bundle / f).exists(), f"{f} missing"
    assert len(man["mean"]) == 264 and len(man["std"]) == 264 and min(man["std"]) > 0
    assert len(man["diffusion"]["alphas_cumprod"]) == man["diffusion"]["train_steps"]
    k = man["frames_per_token"]
    den = _ort_session(str(bundle / "denoiser.onnx"))
    g = np.random.default_rng(0)
    x = g.standard_normal((2, 2, 8 * k, 264)).astype(np.float32)
    t = np.array([999, 10], dtype=np.int64)
    text = np.zeros((2, 384), dtype=np.float32)
    text[0] = g.standard_normal(384)
    y = den.run([man["denoiser"]["output"]], {"x": x, "t": t, "text": text})[0]
    assert y.shape == x.shape and np.isfinite(y).all()
    report = {"bundle": str(bundle), "denoiser_out_shape": list(y.shape)}
    if checkpoint:
        ck = torch.load(checkpoint, map_location="cpu", weights_only=False)
        m = Denoiser(ModelConfig.from_dict(ck["model_config"]))
        m.load_state_dict(ck["state_dict"])
        m.eval()
        with torch.no_grad():
            ref = m(torch.from_numpy(x), torch.from_numpy(t), torch.from_numpy(text)).numpy()
        err = float(np.abs(ref - y).max())
        assert err < TOL, f"ORT vs PyTorch max abs error {err}"
        assert np.allclose(np.array(man["mean"], np.float32), ck["mean"]), "mean differs from the checkpoint"
        report["max_abs_error"] = err
    from tokenizers import Tokenizer

    tok = Tokenizer.from_file(str(bundle / "tokenizer.json"))
    e = tok.encode("two people shake hands")
    ids = np.array([e.ids], dtype=np.int64)
    enc = _ort_session(str(bundle / "text_encoder.onnx"))
    emb = enc.run(["embedding"], {"input_ids": ids, "attention_mask": np.ones_like(ids)})[0]
    assert emb.shape == (1, 384) and abs(float(np.linalg.norm(emb)) - 1.0) < 1e-3
    report["text_embedding_norm"] = float(np.linalg.norm(emb))
    return report


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("bundle")
    ap.add_argument("--checkpoint")
    a = ap.parse_args(argv)
    try:
        print(json.dumps(check(Path(a.bundle), a.checkpoint)))
    except AssertionError as e:
        print(f"check_bundle: FAILED: {e}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
