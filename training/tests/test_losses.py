"""Each loss on cases with known values."""
import math

import torch

from training import losses as L
from training.train import yaw_rotate
from training.text import mirror_caption, swap_roles


def ones_mask(x):
    return torch.ones(x.shape[0], x.shape[2])


def w1(x):
    return torch.ones(x.shape[0])


def with_p(x, p):
    y = x.clone()
    y[..., :66] = p.flatten(-2)
    return y


def test_simple_loss_known_value(gt):
    m = ones_mask(gt)
    assert L.simple_loss(gt, gt, m).item() == 0.0
    assert abs(L.simple_loss(gt + 0.5, gt, m).item() - 0.25) < 1e-6
    # masked frames do not count
    m2 = m.clone()
    m2[:, 5:] = 0
    bad = gt.clone()
    bad[:, :, 5:] += 10
    assert L.simple_loss(bad, gt, m2).item() == 0.0


def test_mc_loss_is_zero_on_ground_truth_and_sees_inconsistency(gt, kin):
    m, w = ones_mask(gt), w1(gt)
    assert L.mc_velocity_loss(gt, m, w).item() < 1e-10
    assert L.mc_fk_loss(gt, m, w, kin).item() < 1e-8  # p == FK(r) on library data
    # velocities off by 1 cm on every axis -> 1e-4
    bad = gt.clone()
    bad[..., 66:132] += 0.01
    assert abs(L.mc_velocity_loss(bad, m, w).item() - 1e-4) < 1e-6
    # positions (not the root) moved by 2 cm in x -> FK disagrees by (21/22) * 4e-4 / 3
    p, _, _ = L.split(gt)
    p2 = p.clone()
    p2[..., 1:, 0] += 0.02
    v = L.mc_fk_loss(with_p(gt, p2), m, w, kin).item()
    assert abs(v - (21 / 22) * 4e-4 / 3) < 1e-6, v
    # the t <= 700 weight switches it off
    assert L.mc_velocity_loss(bad, m, torch.zeros(gt.shape[0])).item() == 0.0


def test_velocity_loss_ignores_offsets_and_sees_drift(gt):
    m, w = ones_mask(gt), w1(gt)
    p, _, _ = L.split(gt)
    assert L.velocity_loss(with_p(gt, p + 0.3), gt, m, w).item() < 1e-10
    f = torch.arange(gt.shape[2], dtype=torch.float32)[None, None, :, None, None]
    drift = p.clone()
    drift[..., 2:3] = drift[..., 2:3] + 0.01 * f  # 1 cm per frame along z
    assert abs(L.velocity_loss(with_p(gt, drift), gt, m, w).item() - 1e-4 / 3) < 1e-6


def test_bone_length_loss_known_scaling(gt, kin):
    m, w = ones_mask(gt), w1(gt)
    p, _, _ = L.split(gt)
    assert L.bone_length_loss(gt, gt, m, w, kin).item() < 1e-12
    root = p[..., :1, :]
    scaled = root + 1.1 * (p - root)
    lens = L.bone_lengths(p, kin.parents)
    expect = ((0.1 * lens) ** 2).mean().item()
    assert abs(L.bone_length_loss(with_p(gt, scaled), gt, m, w, kin).item() - expect) < 1e-6


def test_foot_contact_loss(kin):
    # two persons standing still with feet on the ground: full contact
    B, F = 1, 20
    x = torch.zeros(B, 2, F, 264)
    p = torch.zeros(B, 2, F, 22, 3)
    p[..., 1] = 0.5
    for j in kin.foot:
        p[..., j, 1] = 0.03
    x = with_p(x, p)
    m, w = ones_mask(x), w1(x)
    assert L.foot_contact_mask(x, kin).all()
    assert L.foot_contact_loss(x, x, m, w, kin).item() == 0.0
    # predicted feet slide 2 cm per frame in x: loss = 4e-4 per foot joint
    f = torch.arange(F, dtype=torch.float32)
    q = p.clone()
    for j in kin.foot:
        q[..., j, 0] = 0.02 * f
    assert abs(L.foot_contact_loss(with_p(x, q), x, m, w, kin).item() - 4e-4) < 1e-7
    # no contact in the truth (feet high) -> no loss
    hi = p.clone()
    for j in kin.foot:
        hi[..., j, 1] = 0.5
    assert L.foot_contact_loss(with_p(x, q), with_p(x, hi), m, w, kin).item() == 0.0


def test_relative_orientation_loss(gt):
    m, w = ones_mask(gt), w1(gt)
    assert L.relative_orientation_loss(gt, gt, m, w).item() < 1e-10
    # turning person B by 180 degrees about its root flips the relative facing: (cos, sin) -> -(cos, sin)
    p, _, _ = L.split(gt)
    pb = p[:, 1]
    root = pb[..., :1, :]
    d = pb - root
    rot = torch.stack([-d[..., 0], d[..., 1], -d[..., 2]], -1) + root
    p2 = p.clone()
    p2[:, 1] = rot
    v = L.relative_orientation_loss(with_p(gt, p2), gt, m, w).item()
    assert abs(v - 2.0) < 1e-4, v  # |2u|^2 / 2 with |u| = 1


def test_mi_contact_term_zero_without_true_contact_and_alignment_only_when_close(gt, kin):
    m, w = ones_mask(gt), w1(gt)
    p, _, _ = L.split(gt)
    far = p.clone()
    far[:, 1, ..., 0] += 10.0  # person B 10 m away: no true contact, nothing within 1 m
    g = with_p(gt, far)
    pred = g.clone()
    pred[..., :66] += 0.05  # any prediction error
    lc, la = L.mi_losses(pred, g, m, w, kin)
    assert lc.item() == 0.0 and la.item() == 0.0
    # identical prediction: both terms 0
    lc, la = L.mi_losses(gt, gt, m, w, kin)
    assert lc.item() == 0.0 and la.item() == 0.0
    # B shifted 5 cm along z: every predicted distance that is < 1 m changes; alignment term > 0
    sh = p.clone()
    sh[:, 1, ..., 2] += 0.05
    lc, la = L.mi_losses(with_p(gt, sh), gt, m, w, kin)
    assert 0.0 < la.item() <= 0.05 ** 2 + 1e-6


def test_markers_mirror_symmetric_in_rest_pose(kin):
    import json

    from training.skeleton import load_markers, load_skeleton

    sk = load_skeleton()
    rest = torch.tensor(sk["standing_rest_positions"], dtype=torch.float32)[:22]
    r = torch.tensor([1.0, 0, 0, 0, 1, 0]).repeat(22, 1)
    mk = kin.markers(rest, r)
    mir = load_markers()["mirror"]
    assert mk.shape == (67, 3)
    flipped = mk[mir] * torch.tensor([-1.0, 1, 1])
    assert (flipped - mk).abs().max().item() < 1e-5
    # FK of the identity rotations gives the rest pose back
    assert (kin.fk(r, rest[0]) - rest).abs().max().item() < 1e-6


def test_yaw_rotation_keeps_consistency(gt, kin):
    m, w = ones_mask(gt), w1(gt)
    y = yaw_rotate(gt, torch.full((gt.shape[0],), math.radians(70.0)))
    assert L.mc_fk_loss(y, m, w, kin).item() < 1e-8
    assert L.mc_velocity_loss(y, m, w).item() < 1e-10
    assert L.bone_length_loss(y, gt, m, w, kin).item() < 1e-10


def test_caption_swaps():
    assert swap_roles("the first person pushes the second person") == "the second person pushes the first person"
    assert mirror_caption("raises the left hand, then the right") == "raises the right hand, then the left"
    assert swap_roles(swap_roles("The first person waves")) == "The first person waves"
