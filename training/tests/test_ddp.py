"""train.py runs unchanged under torchrun with DistributedDataParallel (2 CPU processes, gloo)."""
import json
import os
import subprocess
import sys

import torch

from training.skeleton import ROOT


def test_torchrun_two_cpu_processes_gloo(tmp_path, gt):
    data = tmp_path / "d.npz"
    subprocess.run([os.environ.get("PHYSIINTER_BIN") or str(ROOT / "target/debug/physiinter"), "dataset", "build",
                    str(ROOT / "tests/fixtures/interhuman"), "-o", str(data), "--raw"], check=True, capture_output=True)
    out = tmp_path / "run"
    env = dict(os.environ, OMP_NUM_THREADS="1", CUDA_VISIBLE_DEVICES="")
    r = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2",
                        "-m", "training.train", "--data", str(data), "--out", str(out),
                        "--config", str(ROOT / "training/config_smoke.json"), "--set", "train.steps=3"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    first = json.loads(next(line for line in r.stdout.splitlines() if line.startswith('{"samples"')))
    assert first["world_size"] == 2
    info = json.loads((out / "info.json").read_text())
    assert info["steps"] == 3 and info["world_size"] == 2
    ck = torch.load(out / "model.pt", map_location="cpu", weights_only=False)
    assert all(torch.isfinite(v).all() for v in ck["state_dict"].values())
