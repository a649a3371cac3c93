"""Reads the library's skeleton and marker definitions (`physiinter skeleton --json`,
`physiinter markers --json`), so Python never re-defines motion math constants."""
from __future__ import annotations

import json
import os
import subprocess
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _binary() -> str:
    env = os.environ.get("PHYSIINTER_BIN")
    if env:
        return env
    found = [p for p in (ROOT / "target/release/physiinter", ROOT / "target/debug/physiinter") if p.exists()]
    if found:  # the most recently built one (a stale release build must not shadow a fresh debug one)
        return str(max(found, key=lambda p: p.stat().st_mtime))
    raise FileNotFoundError("physiinter binary not found (cargo build, or set PHYSIINTER_BIN)")


def _run_json(sub: str, cache_env: str) -> dict:
    cached = os.environ.get(cache_env)
    if cached:
        return json.loads(Path(cached).read_text())
    out = subprocess.run([_binary(), sub, "--json"], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


@lru_cache(maxsize=None)
def load_skeleton() -> dict:
    """The standard skeleton: names, parents, offsets, standing rest positions, ..."""
    return _run_json("skeleton", "PHYSIINTER_SKELETON_JSON")


@lru_cache(maxsize=None)
def load_markers() -> dict:
    """The 67 surface markers: joint index + local offset per marker."""
    return _run_json("markers", "PHYSIINTER_MARKERS_JSON")
