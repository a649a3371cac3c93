"""The standard skeleton's fixed convention (joint names and parents, DESIGN §3) and numpy
quaternion helpers; rest offsets are derived from a clip's own data, not duplicated here."""

from __future__ import annotations

import numpy as np

#: The 24 joints of the standard skeleton (22 SMPL body joints in HumanML3D order + 2 hands).
JOINT_NAMES = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand",
)
#: Parent of each joint (-1 for the root).
PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (x, y, z, w) quaternions (broadcasting)."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion), (x, y, z, w)."""
    return q * np.array([-1.0, -1.0, -1.0, 1.0], dtype=q.dtype)


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors `v` (..., 3) by unit quaternions `q` (..., 4)."""
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def global_rotations(local: np.ndarray) -> np.ndarray:
    """Global joint rotations (..., 24, 4) from local ones (parent-relative, root global)."""
    g = np.empty_like(local)
    for j, p in enumerate(PARENTS):
        g[..., j, :] = local[..., j, :] if p < 0 else quat_mul(g[..., p, :], local[..., j, :])
    return g


def rest_offsets(positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """The skeleton's rest offsets (24 x 3, parent to joint, metres) recovered exactly from one
    frame of library output: positions are FK of rotations, so
    offset_j = G_parent^-1 (p_j - p_parent). `positions` (24, 3), `rotations` (24, 4)."""
    pos = np.asarray(positions, dtype=np.float64)
    g = global_rotations(np.asarray(rotations, dtype=np.float64))
    off = np.zeros((len(PARENTS), 3))
    for j, p in enumerate(PARENTS):
        if p >= 0:
            off[j] = quat_rotate(quat_conj(g[p]), pos[j] - pos[p])
    return off


def forward(offsets: np.ndarray, root: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """Forward kinematics: joint positions (..., 24, 3) from root positions (..., 3) and local
    rotations (..., 24, 4)."""
    g = global_rotations(rotations)
    out = np.empty(rotations.shape[:-1] + (3,), dtype=np.float64)
    for j, p in enumerate(PARENTS):
        out[..., j, :] = root if p < 0 else out[..., p, :] + quat_rotate(g[..., p, :], offsets[j])
    return out
