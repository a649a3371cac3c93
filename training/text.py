"""Caption handling: left/right and person A/B word swaps (for mirrored and role-swapped
samples) and caption embeddings from the same ONNX text encoder the bundle ships."""
from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CACHE = ROOT / "training" / "runs" / "text_cache"

_LR = {"left": "right", "right": "left", "leftward": "rightward", "rightward": "leftward",
       "clockwise": "counterclockwise", "counterclockwise": "clockwise"}
_AB = [("the first person", "the second person"), ("first person", "second person"),
       ("person a", "person b")]


def _swap_words(text: str, table: dict) -> str:
    pat = re.compile(r"\b(" + "|".join(map(re.escape, sorted(table, key=len, reverse=True))) + r")\b", re.I)

    def rep(m):
        w = m.group(0)
        r = table[w.lower()]
        return r.capitalize() if w[0].isupper() else r

    return pat.sub(rep, text)


def mirror_caption(text: str) -> str:
    """Caption of the left/right mirrored motion: left <-> right."""
    return _swap_words(text, _LR)


def swap_roles(text: str) -> str:
    """Caption of the role-swapped motion: first person <-> second person."""
    table = {}
    for a, b in _AB:
        table[a] = b
        table[b] = a
    return _swap_words(text, table)


def sample_captions(captions: str, mirrored: bool, swapped: bool) -> list[str]:
    """The captions of one dataset sample (newline-separated in the npz) after its flags."""
    out = [c for c in captions.split("\n") if c.strip()]
    if mirrored:
        out = [mirror_caption(c) for c in out]
    if swapped:
        out = [swap_roles(c) for c in out]
    return out


def text_encoder_dir() -> Path:
    """A cached export of the bundle's text encoder (int8 ONNX + tokenizer)."""
    d = CACHE / "encoder"
    if not (d / "text_encoder.onnx").exists():
        from .export import export_text_encoder

        d.mkdir(parents=True, exist_ok=True)
        rep = export_text_encoder(d, int8=True)
        (d / "report.json").write_text(json.dumps(rep))
    return d


class TextEmbedder:
    """Embeds captions with ONNX Runtime (the shipped encoder), with an on-disk cache."""

    def __init__(self, encoder_dir: Path | None = None):
        import onnxruntime as ort
        from tokenizers import Tokenizer

        d = Path(encoder_dir) if encoder_dir else text_encoder_dir()
        so = ort.SessionOptions()
        so.intra_op_num_threads = 1
        self.sess = ort.InferenceSession(str(d / "text_encoder.onnx"), so, providers=["CPUExecutionProvider"])
        self.tok = Tokenizer.from_file(str(d / "tokenizer.json"))
        self.tok.no_padding()
        self.tag = hashlib.sha1((d / "text_encoder.onnx").read_bytes()[:1 << 20]).hexdigest()[:10]

    def embed(self, texts: list[str]) -> np.ndarray:
        uniq = sorted(set(texts))
        cache_f = CACHE / f"emb_{self.tag}_{hashlib.sha1(chr(0).join(uniq).encode()).hexdigest()[:16]}.npz"
        if cache_f.exists():
            z = np.load(cache_f)
            table = dict(zip(list(z["texts"]), z["emb"]))
        else:
            table = {}
            for t in uniq:
                e = self.tok.encode(t)
                ids = np.array([e.ids], dtype=np.int64)
                mask = np.ones_like(ids)
                table[t] = self.sess.run(["embedding"], {"input_ids": ids, "attention_mask": mask})[0][0]
            CACHE.mkdir(parents=True, exist_ok=True)
            np.savez(cache_f, texts=np.array(uniq), emb=np.stack([table[t] for t in uniq]))
        return np.stack([table[t] for t in texts]).astype(np.float32)
