"""Training losses (InterGen's + the paper's MC and MI losses), on motions in metres
`[B, P, F, 264]` = `[p 22x3 | v 22x3 | r 22x6]` (DESIGN.md §3).

Skeleton and markers come from the library (`physiinter skeleton/markers --json`), so FK and
marker definitions are never written twice. Every loss takes a frame mask `[B, F]` (1 = valid)
and, where InterGen restricts it to t <= 700, a per-sample weight `[B]`.
"""
from __future__ import annotations

import torch

J = 22


def split(x: torch.Tensor):
    """x [..., 264] -> p [..., 22, 3], v [..., 22, 3], r [..., 22, 6]."""
    p = x[..., :66].reshape(*x.shape[:-1], J, 3)
    v = x[..., 66:132].reshape(*x.shape[:-1], J, 3)
    r = x[..., 132:264].reshape(*x.shape[:-1], J, 6)
    return p, v, r


def rot6d_to_matrix(r: torch.Tensor) -> torch.Tensor:
    """6D (first two columns, column by column) -> rotation matrix [..., 3, 3] (Gram-Schmidt)."""
    a, b = r[..., 0:3], r[..., 3:6]
    x = torch.nn.functional.normalize(a, dim=-1, eps=1e-8)
    y = torch.nn.functional.normalize(b - (x * b).sum(-1, keepdim=True) * x, dim=-1, eps=1e-8)
    z = torch.cross(x, y, dim=-1)
    return torch.stack([x, y, z], dim=-1)


class Kinematics:
    """Differentiable FK and markers from the library's skeleton/marker JSON."""

    def __init__(self, skeleton: dict, markers: dict | None = None):
        self.parents = [int(p) for p in skeleton["parents"]]
        self.offsets = torch.tensor(skeleton["offsets"], dtype=torch.float32)  # [24, 3]
        self.foot = list(skeleton["foot_joints"])
        self.mirror = list(skeleton["mirror"])
        if markers is not None:
            self.m_joint = [int(m["joint"]) for m in markers["markers"]]
            self.m_offset = torch.tensor([m["offset"] for m in markers["markers"]], dtype=torch.float32)

    def global_rotations(self, r: torch.Tensor) -> torch.Tensor:
        """Local 6D [..., 22, 6] -> global rotation matrices [..., 24, 3, 3] (hands: identity local)."""
        local = rot6d_to_matrix(r)
        g = []
        for j, par in enumerate(self.parents):
            if par < 0:
                g.append(local[..., j, :, :])
            elif j < J:
                g.append(g[par] @ local[..., j, :, :])
            else:
                g.append(g[par])
        return torch.stack(g, dim=-3)

    def fk(self, r: torch.Tensor, root: torch.Tensor, n: int = J, G: torch.Tensor | None = None) -> torch.Tensor:
        """Positions [..., n, 3] from local 6D rotations and root positions [..., 3]."""
        G = self.global_rotations(r) if G is None else G
        off = self.offsets.to(r)
        pos = []
        for j, par in enumerate(self.parents[:n]):
            if par < 0:
                pos.append(root)
            else:
                pos.append(pos[par] + (G[..., par, :, :] @ off[j].unsqueeze(-1)).squeeze(-1))
        return torch.stack(pos, dim=-2)

    def markers(self, p: torch.Tensor, r: torch.Tensor, G: torch.Tensor | None = None) -> torch.Tensor:
        """67 marker positions [..., 67, 3] from joint positions p [..., 22, 3] and rotations r."""
        G = self.global_rotations(r) if G is None else G
        off = self.offsets.to(p)
        hands = [p[..., self.parents[j], :] + (G[..., self.parents[j], :, :] @ off[j].unsqueeze(-1)).squeeze(-1)
                 for j in range(J, len(self.parents))]
        p24 = torch.cat([p] + [h.unsqueeze(-2) for h in hands], dim=-2)
        idx = torch.tensor(self.m_joint, device=p.device)
        pj = p24.index_select(-2, idx)
        Gj = G.index_select(-3, idx)
        return pj + (Gj @ self.m_offset.to(p).unsqueeze(-1)).squeeze(-1)


def _masked_mean(err: torch.Tensor, mask: torch.Tensor, w: torch.Tensor | None = None) -> torch.Tensor:
    """err [B, P, F, ...] reduced to a scalar over valid frames (mask [B, F]) and weights [B]."""
    e = err.reshape(err.shape[0], err.shape[1], err.shape[2], -1).mean(-1)  # [B, P, F]
    m = mask[:, None, :].to(e) * torch.ones_like(e)
    if w is not None:
        m = m * w[:, None, None].to(e)
    return (e * m).sum() / m.sum().clamp(min=1.0)


def pair_mask(mask: torch.Tensor) -> torch.Tensor:
    """Mask of frame pairs (t, t+1) both valid: [B, F-1]."""
    return mask[:, 1:] * mask[:, :-1]


def simple_loss(pred_n, gt_n, mask):
    """MSE in normalized space (all timesteps)."""
    return _masked_mean((pred_n - gt_n) ** 2, mask)


def velocity_loss(pred, gt, mask, w):
    """InterGen's velocity loss: frame-to-frame joint displacement of p, pred vs gt."""
    pp, _, _ = split(pred)
    pg, _, _ = split(gt)
    dp = pp[:, :, 1:] - pp[:, :, :-1]
    dg = pg[:, :, 1:] - pg[:, :, :-1]
    return _masked_mean((dp - dg) ** 2, pair_mask(mask), w)


def bone_lengths(p: torch.Tensor, parents) -> torch.Tensor:
    return torch.stack([(p[..., j, :] - p[..., parents[j], :]).norm(dim=-1) for j in range(1, J)], dim=-1)


def bone_length_loss(pred, gt, mask, w, kin: Kinematics):
    pp, _, _ = split(pred)
    pg, _, _ = split(gt)
    return _masked_mean((bone_lengths(pp, kin.parents) - bone_lengths(pg, kin.parents)) ** 2, mask, w)


def foot_contact_mask(gt: torch.Tensor, kin: Kinematics, speed: float = 0.01, height: float = 0.12) -> torch.Tensor:
    """[B, P, F-1, 4]: ground-truth foot joints (ankles, toes) that are low and nearly still."""
    pg, _, _ = split(gt)
    f = pg[..., kin.foot, :]
    spd = (f[:, :, 1:] - f[:, :, :-1]).norm(dim=-1)
    return ((spd < speed) & (f[:, :, :-1, :, 1] < height)).to(gt)


def foot_contact_loss(pred, gt, mask, w, kin: Kinematics):
    """InterGen's foot contact loss: predicted foot displacement where the truth has contact."""
    pp, _, _ = split(pred)
    c = foot_contact_mask(gt, kin)
    f = pp[..., kin.foot, :]
    d = ((f[:, :, 1:] - f[:, :, :-1]) ** 2).sum(-1) * c  # [B, P, F-1, 4]
    return _masked_mean(d, pair_mask(mask), w)


def facing(p: torch.Tensor) -> torch.Tensor:
    """Horizontal unit facing [..., 2] (x, z) from hips (1, 2) and shoulders (16, 17)."""
    across = (p[..., 1, :] - p[..., 2, :]) + (p[..., 16, :] - p[..., 17, :])
    # forward = across x up (up = +Y): (ax, ay, az) x (0, 1, 0) = (-az, 0, ax)
    f = torch.stack([-across[..., 2], across[..., 0]], dim=-1)
    return torch.nn.functional.normalize(f, dim=-1, eps=1e-8)


def relative_orientation_loss(pred, gt, mask, w):
    """InterGen's relative orientation loss: the facing of B relative to A, pred vs gt."""
    def rel(x):
        p, _, _ = split(x)
        fa, fb = facing(p[:, 0]), facing(p[:, 1])
        cos = (fa * fb).sum(-1)
        sin = fa[..., 0] * fb[..., 1] - fa[..., 1] * fb[..., 0]
        return torch.stack([cos, sin], dim=-1)  # [B, F, 2]

    e = ((rel(pred) - rel(gt)) ** 2).unsqueeze(1)  # [B, 1, F, 2]
    return _masked_mean(e, mask, w)


def mc_velocity_loss(pred, mask, w):
    """MC loss, part 1: the velocity block against differences of the position block."""
    p, v, _ = split(pred)
    return _masked_mean((v[:, :, :-1] - (p[:, :, 1:] - p[:, :, :-1])) ** 2, pair_mask(mask), w)


def mc_fk_loss(pred, mask, w, kin: Kinematics, G: torch.Tensor | None = None):
    """MC loss, part 2: the position block against FK of the rotation block (root from p)."""
    p, _, r = split(pred)
    return _masked_mean((p - kin.fk(r, p[..., 0, :], G=G)) ** 2, mask, w)


def marker_distance_maps(x: torch.Tensor, kin: Kinematics, G: torch.Tensor | None = None) -> torch.Tensor:
    """[B, F, 67, 67] distances between person A's and person B's markers."""
    p, _, r = split(x)
    m = kin.markers(p, r, G=G)  # [B, P, F, 67, 3]
    return torch.cdist(m[:, 0], m[:, 1])


def mi_losses(pred, gt, mask, w, kin: Kinematics, contact: float = 0.1, align: float = 1.0,
              G: torch.Tensor | None = None):
    """MI loss on 67x67 inter-person marker distance maps: (contact term where the true
    distance < 0.1 m, alignment term where the predicted distance < 1 m)."""
    dp = marker_distance_maps(pred, kin, G=G)
    with torch.no_grad():
        dg = marker_distance_maps(gt, kin)
    valid = mask[:, :, None, None].to(dp) * w[:, None, None, None].to(dp)
    err = (dp - dg) ** 2
    mc = (dg < contact).to(dp) * valid
    ma = (dp.detach() < align).to(dp) * valid
    lc = (err * mc).sum() / mc.sum().clamp(min=1.0)
    la = (err * ma).sum() / ma.sum().clamp(min=1.0)
    return lc, la


def compute_losses(pred, gt, pred_n, gt_n, mask, t, cfg: dict, kin: Kinematics) -> dict:
    """All enabled losses (cfg["losses"][name] = {"on": bool, "weight": float}); returns
    a dict of weighted terms plus "total"."""
    L = cfg["losses"]
    tmax = cfg.get("aux_t_max", 700)
    w = (t <= tmax).to(pred)
    out = {}

    def on(name):
        return L.get(name, {}).get("on", False)

    if on("simple"):
        out["simple"] = simple_loss(pred_n, gt_n, mask)
    if on("velocity"):
        out["velocity"] = velocity_loss(pred, gt, mask, w)
    if on("bone_length"):
        out["bone_length"] = bone_length_loss(pred, gt, mask, w, kin)
    if on("foot_contact"):
        out["foot_contact"] = foot_contact_loss(pred, gt, mask, w, kin)
    if on("relative_orientation"):
        out["relative_orientation"] = relative_orientation_loss(pred, gt, mask, w)
    if on("mc_velocity"):
        out["mc_velocity"] = mc_velocity_loss(pred, mask, w)
    G = None
    if on("mc_fk") or on("mi_contact") or on("mi_align"):
        G = kin.global_rotations(split(pred)[2])  # shared by FK and markers
    if on("mc_fk"):
        out["mc_fk"] = mc_fk_loss(pred, mask, w, kin, G=G)
    if on("mi_contact") or on("mi_align"):
        lc, la = mi_losses(pred, gt, mask, w, kin, G=G)
        if on("mi_contact"):
            out["mi_contact"] = lc
        if on("mi_align"):
            out["mi_align"] = la
    weighted = {k: v * float(L[k]["weight"]) for k, v in out.items()}
    weighted["total"] = sum(weighted.values())
    return weighted
