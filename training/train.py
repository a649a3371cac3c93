"""Trains the PhysiInter denoiser on a dataset built by `physiinter dataset build`.

    python3 -m training.train --data D.npz --out training/runs/NAME [--config training/config.json]
        [--set train.steps=100 --set losses.mc_fk.on=false ...]
    torchrun --nproc_per_node=2 -m training.train ...      # DDP (gloo on CPU, nccl on GPUs)

Augmentation: mirrored and role-swapped copies (written by the Rust build, captions swapped
here), random yaw about the vertical axis, random crops. AdamW, cosine LR with warmup, 10 %
text dropout (zero vector = unconditional) for classifier-free guidance.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist

from . import losses as L
from .model import Denoiser, ModelConfig, cosine_alphas_cumprod, count_parameters
from .skeleton import load_markers, load_skeleton
from .text import TextEmbedder, sample_captions

ROOT = Path(__file__).resolve().parent.parent


def load_config(path: str, sets: list[str]) -> dict:
    cfg = json.loads(Path(path).read_text())
    for s in sets:
        key, val = s.split("=", 1)
        d = cfg
        parts = key.split(".")
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        try:
            d[parts[-1]] = json.loads(val)
        except json.JSONDecodeError:
            d[parts[-1]] = val
    return cfg


class MotionData:
    """The npz from the Rust build: motions, masks, flags; captions embedded once."""

    def __init__(self, path: str, holdout: list[str], embedder: TextEmbedder | None):
        z = np.load(path)
        names = [str(n) for n in z["names"]]

        def held(n):
            return any(h in n for h in holdout)

        keep = [i for i, n in enumerate(names) if not held(n)]
        self.heldout = [n for n in names if held(n)]
        self.names = [names[i] for i in keep]
        self.motion = torch.from_numpy(np.ascontiguousarray(z["motion"][keep]))  # [N, 2, F, 264]
        self.lengths = z["lengths"][keep].astype(np.int64)
        self.mean = torch.from_numpy(z["mean"].astype(np.float32))
        self.std = torch.from_numpy(z["std"].astype(np.float32))
        self.composed = z["composed"][keep].astype(bool)
        self.mapped = z["mapped"][keep].astype(bool)
        caps = [str(c) for c in z["captions"]]
        mir = z["mirrored"].astype(bool)
        swp = z["swapped"].astype(bool)
        self.captions = [sample_captions(caps[i], mir[i], swp[i]) for i in keep]
        if embedder is not None:
            flat = [c for cs in self.captions for c in cs]
            emb = embedder.embed(flat)
            self.emb, k = [], 0
            for cs in self.captions:
                self.emb.append(torch.from_numpy(emb[k:k + len(cs)]))
                k += len(cs)
        if len(self.names) == 0:
            raise SystemExit(f"train: no samples left in {path} after the holdout {holdout}")


def yaw_rotate(x: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
    """Rotates motions [B, P, F, 264] about the vertical axis through the origin by theta [B]:
    positions, velocities and the root's global orientation (local rotations are unchanged)."""
    c, s = torch.cos(theta), torch.sin(theta)
    zero, one = torch.zeros_like(c), torch.ones_like(c)
    R = torch.stack([torch.stack([c, zero, s], -1), torch.stack([zero, one, zero], -1),
                     torch.stack([-s, zero, c], -1)], -2)  # [B, 3, 3]
    p, v, r = L.split(x)
    Rb = R[:, None, None, None]
    p = (Rb @ p.unsqueeze(-1)).squeeze(-1)
    v = (Rb @ v.unsqueeze(-1)).squeeze(-1)
    r = r.clone()
    Rr = R[:, None, None]
    r[..., 0, 0:3] = (Rr @ r[..., 0, 0:3].unsqueeze(-1)).squeeze(-1)
    r[..., 0, 3:6] = (Rr @ r[..., 0, 3:6].unsqueeze(-1)).squeeze(-1)
    return torch.cat([p.flatten(-2), v.flatten(-2), r.flatten(-2)], dim=-1)


def make_batch(data: MotionData, rng: np.random.Generator, tc: dict, k: int, dev="cpu"):
    n = len(data.names)
    anchor = rng.integers(n)
    hi = min(int(data.lengths[anchor]), tc["max_crop"])
    lo = min(tc["min_crop"], hi)
    crop = int(rng.integers(lo // k, hi // k + 1)) * k
    crop = max(crop, k)
    elig = np.nonzero(data.lengths >= crop)[0]
    idx = np.concatenate([[anchor], rng.choice(elig, size=tc["batch_size"] - 1)])
    xs, texts = [], []
    for i in idx:
        s = int(rng.integers(0, int(data.lengths[i]) - crop + 1))
        xs.append(data.motion[i, :, s:s + crop])
        e = data.emb[i][rng.integers(len(data.emb[i]))]
        if rng.random() < tc["text_dropout"]:
            e = torch.zeros_like(e)
        texts.append(e)
    x = torch.stack(xs)
    if tc.get("yaw_deg", 0) > 0:
        th = torch.from_numpy(rng.uniform(-1, 1, size=len(idx)).astype(np.float32)) * math.radians(tc["yaw_deg"])
        x = yaw_rotate(x, th)
    mask = torch.ones(x.shape[0], crop)
    return x.to(dev), torch.stack(texts).to(dev), mask.to(dev)


def plot_curves(log: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in log[0] if k not in ("step", "seconds", "lr")]
    fig, axs = plt.subplots(1, 2, figsize=(12, 4))
    steps = [r["step"] for r in log]
    for k in keys:
        vals = [r.get(k, float("nan")) for r in log]
        (axs[0] if k == "total" else axs[1]).plot(steps, vals, label=k)
    axs[0].set_title("total loss (weighted)")
    axs[1].set_title("weighted terms")
    for a in axs:
        a.set_yscale("log")
        a.set_xlabel("step")
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--config", default=str(ROOT / "training/config.json"))
    ap.add_argument("--set", action="append", default=[], help="override: key.path=json_value")
    a = ap.parse_args(argv)
    cfg = load_config(a.config, a.set)
    tc = cfg["train"]

    ddp = "WORLD_SIZE" in os.environ and int(os.environ["WORLD_SIZE"]) > 1
    if ddp:
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        dist.init_process_group(backend)
        rank, world = dist.get_rank(), dist.get_world_size()
    else:
        rank, world = 0, 1
    dev = torch.device(f"cuda:{int(os.environ.get('LOCAL_RANK', 0))}" if torch.cuda.is_available() else "cpu")
    torch.set_num_threads(int(tc.get("threads", 1)))
    torch.manual_seed(tc["seed"])  # same init on every rank (DDP also broadcasts)
    rng = np.random.default_rng(tc["seed"] + 1000 * rank)

    out = Path(a.out)
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.json").write_text(json.dumps(cfg, indent=1))
    kin = L.Kinematics(load_skeleton(), load_markers())
    # Rank 0 exports the text encoder and fills the embedding cache (training/runs/text_cache)
    # first; the other ranks wait, then read the cache, so no two processes write it at once.
    if ddp and rank != 0:
        dist.barrier()
    data = MotionData(a.data, tc.get("holdout", []), TextEmbedder())
    if ddp and rank == 0:
        dist.barrier()
    mean, std = data.mean.to(dev), data.std.to(dev)
    mc = ModelConfig.from_dict(cfg["model"])
    model = Denoiser(mc).to(dev)
    net = torch.nn.parallel.DistributedDataParallel(model) if ddp else model
    opt = torch.optim.AdamW(model.parameters(), lr=tc["lr"], weight_decay=tc["weight_decay"])
    total = int(tc["steps"])
    warm = max(1, int(tc["warmup_steps"]))
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: min(1.0, (s + 1) / warm) * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(s, total) / total))))
    ac = cosine_alphas_cumprod(cfg["diffusion"]["train_steps"]).float().to(dev)
    T = ac.shape[0]
    log, t0 = [], time.time()
    deadline = t0 + 60 * float(tc["max_minutes"])
    step = 0
    acc: dict = {}
    if rank == 0:
        print(json.dumps({"samples": len(data.names), "heldout": len(data.heldout), "parameters": count_parameters(model),
                          "world_size": world, "device": str(dev)}), flush=True)
    while step < total:
        x0, text, mask = make_batch(data, rng, tc, mc.frames_per_token, dev)
        x0n = (x0 - mean) / std
        t = torch.from_numpy(rng.integers(0, T, size=x0.shape[0])).to(dev)
        noise = torch.randn_like(x0n)
        abar = ac[t][:, None, None, None]
        xt = abar.sqrt() * x0n + (1 - abar).sqrt() * noise
        net.train()
        pred_n = net(xt, t, text)
        pred = pred_n * std + mean
        terms = L.compute_losses(pred, x0, pred_n, x0n, mask, t, cfg, kin)
        opt.zero_grad(set_to_none=True)
        terms["total"].backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), tc["grad_clip"])
        opt.step()
        sched.step()
        step += 1
        for k, v in terms.items():
            acc[k] = acc.get(k, 0.0) + float(v.detach())
        acc["_n"] = acc.get("_n", 0) + 1
        if step % tc["log_every"] == 0 or step == total:
            n = acc.pop("_n")
            row = {"step": step, "seconds": round(time.time() - t0, 1), "lr": sched.get_last_lr()[0],
                   **{k: v / n for k, v in acc.items()}}
            acc = {}
            if ddp:  # average the logged values across ranks
                vals = torch.tensor([row[k] for k in terms], dtype=torch.float64)
                dist.all_reduce(vals)
                for k, v in zip(terms, (vals / world).tolist()):
                    row[k] = v
            log.append(row)
            if rank == 0:
                print(json.dumps({k: (round(v, 5) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
        stop = torch.tensor([1.0 if time.time() > deadline else 0.0])
        if ddp:
            dist.all_reduce(stop)
        if stop.item() > 0:
            if rank == 0:
                print(json.dumps({"stopped": "max_minutes reached", "step": step}), flush=True)
            break
    secs = time.time() - t0
    if rank == 0:
        info = {"steps": step, "seconds": round(secs, 1), "seconds_per_step": round(secs / max(step, 1), 4),
                "world_size": world, "batch_size_per_rank": tc["batch_size"], "samples": len(data.names),
                "heldout": data.heldout, "config": cfg, "data": str(a.data),
                "composed_fraction": float(data.composed.mean()), "mapped_fraction": float(data.mapped.mean()),
                "final": log[-1] if log else {}}
        torch.save({"state_dict": model.state_dict(), "model_config": mc.to_dict(), "mean": data.mean.numpy(),
                    "std": data.std.numpy(), "training_info": info,
                    "provenance": f"trained by training/train.py on {Path(a.data).name}: CMU mocap (mocap.cs.cmu.edu) "
                                  f"+ DeepMimic reference motions (pybullet, zlib) + composed pairs"},
                   out / "model.pt")
        (out / "log.json").write_text(json.dumps(log, indent=0))
        (out / "info.json").write_text(json.dumps(info, indent=1))
        if log:
            plot_curves(log, out / "loss_curves.png")
        print(json.dumps({"done": True, "steps": step, "seconds": round(secs, 1), "out": str(out)}), flush=True)
    if ddp:
        dist.destroy_process_group()


if __name__ == "__main__":
    main()
