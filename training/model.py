"""The PhysiInter denoiser: InterGen's structure (one shared block stack applied to each
person: self-attention, cross-attention to the other person, feed-forward, each modulated by
timestep + text through adaptive layer norm; zero-initialized output; predicts x0), sized for
the CPU by grouping several frames into one token (`frames_per_token`).

Input/output contract (docs/bundle-format.md): x [B, P, F, 264] normalized noisy motion,
t int64 [B], text float32 [B, 384]; returns predicted clean x0 [B, P, F, 264].
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F

FEATURE_DIM = 264
TEXT_DIM = 384


@dataclass
class ModelConfig:
    """Size of the denoiser (all fields recorded in the bundle manifest)."""

    layers: int = 4
    width: int = 256
    heads: int = 4
    ff_mult: int = 2
    frames_per_token: int = 4
    max_frames: int = 300
    dropout: float = 0.1
    feature_dim: int = FEATURE_DIM
    text_dim: int = TEXT_DIM

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "ModelConfig":
        fields = ModelConfig.__dataclass_fields__
        return ModelConfig(**{k: v for k, v in d.items() if k in fields})


def timestep_embedding(t: torch.Tensor, dim: int, max_period: float = 10000.0) -> torch.Tensor:
    """Sinusoidal embedding of integer timesteps t [B] -> [B, dim]."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, dtype=torch.float32, device=t.device) / half)
    args = t.to(torch.float32)[:, None] * freqs[None, :]
    return torch.cat([torch.cos(args), torch.sin(args)], dim=-1)


def sinusoidal_table(n: int, dim: int) -> torch.Tensor:
    """Fixed positional-encoding table [n, dim]."""
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    div = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * (-math.log(10000.0) / dim))
    pe = torch.zeros(n, dim)
    pe[:, 0::2] = torch.sin(pos * div)
    pe[:, 1::2] = torch.cos(pos * div)
    return pe


class AdaLN(nn.Module):
    """Layer norm whose scale and shift come from the condition vector (timestep + text)."""

    def __init__(self, width: int):
        super().__init__()
        self.norm = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        self.mod = nn.Linear(width, 2 * width)
        nn.init.zeros_(self.mod.weight)
        nn.init.zeros_(self.mod.bias)

    def forward(self, h: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        # h [N, T, D], c [N, D] (already SiLU-activated)
        scale, shift = self.mod(c).unsqueeze(1).chunk(2, dim=-1)
        return self.norm(h) * (1.0 + scale) + shift


class Attention(nn.Module):
    """Multi-head attention written with plain matmuls (exports to any ONNX opset)."""

    def __init__(self, width: int, heads: int, dropout: float):
        super().__init__()
        assert width % heads == 0
        self.heads = heads
        self.q = nn.Linear(width, width)
        self.kv = nn.Linear(width, 2 * width)
        self.out = nn.Linear(width, width)
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor, ctx: torch.Tensor) -> torch.Tensor:
        n, t, d = x.shape
        h = self.heads
        q = self.q(x).reshape(n, t, h, d // h).transpose(1, 2)
        k, v = self.kv(ctx).chunk(2, dim=-1)
        s = ctx.shape[1]
        k = k.reshape(n, s, h, d // h).transpose(1, 2)
        v = v.reshape(n, s, h, d // h).transpose(1, 2)
        att = torch.matmul(q, k.transpose(-1, -2)) * (1.0 / math.sqrt(d // h))
        att = self.drop(torch.softmax(att, dim=-1))
        y = torch.matmul(att, v).transpose(1, 2).reshape(n, t, d)
        return self.out(y)


class Block(nn.Module):
    """One InterGen block, shared by both persons: self-attn, cross-attn to the other, FFN."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        d = cfg.width
        self.n1 = AdaLN(d)
        self.sa = Attention(d, cfg.heads, cfg.dropout)
        self.n2 = AdaLN(d)
        self.n2o = nn.LayerNorm(d, eps=1e-6)
        self.ca = Attention(d, cfg.heads, cfg.dropout)
        self.n3 = AdaLN(d)
        self.ff = nn.Sequential(
            nn.Linear(d, cfg.ff_mult * d), nn.GELU(), nn.Dropout(cfg.dropout), nn.Linear(cfg.ff_mult * d, d)
        )
        self.drop = nn.Dropout(cfg.dropout)

    def forward(self, h: torch.Tensor, other: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        a = self.n1(h, c)
        h = h + self.drop(self.sa(a, a))
        h = h + self.drop(self.ca(self.n2(h, c), self.n2o(other)))
        h = h + self.drop(self.ff(self.n3(h, c)))
        return h


class Denoiser(nn.Module):
    """x [B, P, F, 264], t [B], text [B, 384] -> x0 [B, P, F, 264]."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        d, k = cfg.width, cfg.frames_per_token
        self.inp = nn.Linear(cfg.feature_dim * k, d)
        self.register_buffer("pos", sinusoidal_table(cfg.max_frames // k + 1, d), persistent=False)
        self.person_emb = nn.Parameter(torch.zeros(2, d))
        self.t_mlp = nn.Sequential(nn.Linear(d, d), nn.SiLU(), nn.Linear(d, d))
        self.text_proj = nn.Linear(cfg.text_dim, d)
        self.blocks = nn.ModuleList([Block(cfg) for _ in range(cfg.layers)])
        self.final = AdaLN(d)
        self.out = nn.Linear(d, cfg.feature_dim * k)
        nn.init.zeros_(self.out.weight)  # InterGen: zero-initialized output layer
        nn.init.zeros_(self.out.bias)

    def forward(self, x: torch.Tensor, t: torch.Tensor, text: torch.Tensor) -> torch.Tensor:
        b, p, f, L = x.shape
        k = self.cfg.frames_per_token
        n_tok = f // k
        d = self.cfg.width
        # condition: timestep + text, shared by both persons
        c = self.t_mlp(timestep_embedding(t, d)) + self.text_proj(text)
        c = F.silu(c)
        # patchify: k consecutive frames -> one token
        h = self.inp(x.reshape(b, p, n_tok, k * L))
        h = h + self.pos[:n_tok].unsqueeze(0).unsqueeze(0)
        # person embedding breaks the symmetry only weakly (the stack is shared, as InterGen)
        h = h + self.person_emb[:p].unsqueeze(0).unsqueeze(2)
        cp = c.unsqueeze(1).expand(b, p, d).reshape(b * p, d)
        for blk in self.blocks:
            other = torch.flip(h, dims=[1])  # the other person (P = 2)
            h = blk(h.reshape(b * p, n_tok, d), other.reshape(b * p, n_tok, d), cp).reshape(b, p, n_tok, d)
        h = self.final(h.reshape(b * p, n_tok, d), cp)
        y = self.out(h).reshape(b, p, f, L)
        return y

    def randomize_output(self, std: float = 0.02, seed: int = 0) -> None:
        """Replace the zero-initialized output and modulations by small random weights (for
        random-weight test bundles, whose output must depend on the input)."""
        g = torch.Generator().manual_seed(seed)
        with torch.no_grad():
            for m in self.modules():
                if isinstance(m, AdaLN):
                    m.mod.weight.copy_(torch.randn(m.mod.weight.shape, generator=g) * std)
            self.out.weight.copy_(torch.randn(self.out.weight.shape, generator=g) * std)
            self.person_emb.copy_(torch.randn(self.person_emb.shape, generator=g) * std)


def cosine_alphas_cumprod(steps: int = 1000, s: float = 0.008) -> torch.Tensor:
    """Nichol & Dhariwal cosine schedule (InterGen's), betas clipped at 0.999; float64 [steps]."""
    def abar(u):
        return math.cos((u / steps + s) / (1 + s) * math.pi / 2) ** 2

    betas = [min(1 - abar(i + 1) / abar(i), 0.999) for i in range(steps)]
    return torch.cumprod(1.0 - torch.tensor(betas, dtype=torch.float64), dim=0)


def count_parameters(m: nn.Module) -> int:
    return sum(p.numel() for p in m.parameters())
