"""Physical mapping from Python: the tracker configuration, the body model, the per-tick
multi-agent `Tracker` (reset / step / state get+set / status, numpy in and out) and
`map_clip` for whole clips.

Arrays are float32, agent-major, joints in the standard 24-joint order, metres, Y up,
quaternions (x, y, z, w) as local rotations (the root's is its global orientation)."""

from __future__ import annotations

import ctypes
from contextlib import contextmanager
from ctypes import POINTER, byref, c_float, c_size_t
from typing import Iterator, Mapping, Optional, Tuple, Union

import numpy as np

from . import _native as N
from ._handle import _Handle
from .core import Clip, Report, check
from .errors import StructSizeError

_FP = POINTER(c_float)
ConfigLike = Optional[Union[Mapping, "N.physiinter_tracker_config"]]
#: The 0/1 (`uint8_t`) fields of the config struct, shown as bools.
_BOOL_FIELDS = ("velocity_feedforward", "output_from_positions")
#: The layout fields of the config struct (not settings).
_LAYOUT_FIELDS = ("struct_size", "reserved", "reserved2")


def tracker_config_default() -> dict:
    """The library's default tracker configuration as a dict (field -> value; `joint_kp` /
    `joint_kd` are lists of 24). Change values and pass the dict as `config=`."""
    c = N.physiinter_tracker_config()
    check(N.native().default_struct(c), "tracker_config_default_sized")
    out = {}
    for name, _ in c._fields_:
        if name in _LAYOUT_FIELDS:
            continue
        v = getattr(c, name)
        out[name] = list(v) if name.startswith("joint_") else bool(v) if name in _BOOL_FIELDS else v
    return out


def _config(config: ConfigLike):
    """A `physiinter_tracker_config` (or None for the library's defaults) from a dict of
    overrides on top of the defaults, or a ready struct."""
    if config is None:
        return None
    if isinstance(config, N.physiinter_tracker_config):
        return config
    if not isinstance(config, Mapping):
        raise TypeError(f"config must be a dict of tracker settings, not {type(config).__name__}")
    c = N.physiinter_tracker_config()
    check(N.native().default_struct(c), "tracker_config_default_sized")
    known = {name for name, _ in c._fields_} - set(_LAYOUT_FIELDS)
    for k, v in config.items():
        if k not in known:
            raise KeyError(f"unknown tracker config field {k!r} (known: {', '.join(sorted(known))})")
        if k.startswith("joint_"):
            vals = [float(x) for x in v]
            if len(vals) != N.NUM_JOINTS:
                raise ValueError(f"config[{k!r}] needs {N.NUM_JOINTS} values, got {len(vals)}")
            getattr(c, k)[:] = vals
        elif k in ("solver_iterations", "solver_pgs_iterations", "recovery_blend_ticks"):
            if int(v) < 0:
                raise ValueError(f"config[{k!r}] must be >= 0, got {v}")
            setattr(c, k, int(v))
        elif k in _BOOL_FIELDS:
            setattr(c, k, 1 if v else 0)
        else:
            setattr(c, k, float(v))
    return c


def _cfg_ptr(c):
    return byref(c) if c is not None else None


def _floats_in(a, what: str) -> np.ndarray:
    """A contiguous float32 copy/view of `a` (any shape; the library checks the length)."""
    try:
        return np.ascontiguousarray(a, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{what} must be an array of numbers: {e}") from None


def _fp(a: np.ndarray):
    return a.ctypes.data_as(_FP)


class BodyModel(_Handle):
    """The tracker's humanoid body model (shared, read-only, thread-safe). `close()` releases
    it (idempotent; trackers made from it keep working); `ptr` is the raw
    `const physiinter_body_model *`."""

    _free_fn = "body_model_free"
    _what = "body model"

    def __init__(self, config: ConfigLike = None):
        super().__init__()
        c = _config(config)
        out = POINTER(N.physiinter_body_model)()
        check(self._n.body_model_new(_cfg_ptr(c), byref(out)), "BodyModel")
        self._ptr = out


@contextmanager
def _model_or_temporary(model: Optional[BodyModel], c) -> Iterator[BodyModel]:
    """`model`, or (when it is None) a temporary BodyModel made with config `c`, closed on exit."""
    if model is not None and not isinstance(model, BodyModel):
        raise TypeError(f"model must be a BodyModel, not {type(model).__name__}")
    if model is not None:
        yield model
        return
    m = BodyModel(c)
    try:
        yield m
    finally:
        m.close()


class Tracker(_Handle):
    """A simulated scene with `agents` humanoids (1..16) tracking per-tick targets.

    Owned: one call at a time (a call overlapping another on the same tracker from a second
    thread raises HandleBusyError). Every failed call raises the status's exception with the
    library's message and leaves the tracker exactly as it was. `close()` releases it
    (idempotent); `ptr` is the raw `physiinter_tracker *`."""

    _free_fn = "tracker_free"
    _what = "tracker"

    def __init__(self, agents: int = 2, *, model: Optional[BodyModel] = None, config: ConfigLike = None):
        super().__init__()
        if not isinstance(agents, int) or isinstance(agents, bool):
            raise TypeError(f"agents must be an int, not {type(agents).__name__}")
        if agents < 0 or agents > 0xFFFFFFFF:
            raise ValueError(f"agents must be in 1..16, got {agents}")
        c = _config(config)
        with _model_or_temporary(model, c) as m:
            out = POINTER(N.physiinter_tracker)()
            check(self._n.tracker_new(m.ptr, _cfg_ptr(c), agents, byref(out)), "Tracker")
            self._ptr = out
        self.agents = agents

    def reset(self, agent: int, root, local, root_velocity=None) -> None:
        """Place `agent`: `root` (3,) pelvis position, `local` (24, 4) local quaternions
        (x, y, z, w), `root_velocity` (3,) or None for rest."""
        r = _floats_in(root, "root")
        q = _floats_in(local, "local")
        v = None if root_velocity is None else _floats_in(root_velocity, "root_velocity")
        check(self._n.tracker_reset(self.ptr, int(agent), _fp(r), r.size, _fp(q), q.size,
                                    None if v is None else _fp(v), 0 if v is None else v.size),
              "reset")

    def _outs(self):
        a = self.agents
        return (np.empty((a, N.NUM_JOINTS, 3), np.float32), np.empty((a, N.NUM_JOINTS, 4), np.float32),
                np.empty((a, 3), np.float32))

    def step(self, root, local, dt: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One tick toward rotation targets: `root` (agents, 3), `local` (agents, 24, 4).
        Returns (positions (agents, 24, 3), local (agents, 24, 4), root_velocity (agents, 3))."""
        r = _floats_in(root, "root")
        q = _floats_in(local, "local")
        pos, loc, vel = self._outs()
        check(self._n.tracker_step_rotations(self.ptr, _fp(r), r.size, _fp(q), q.size, float(dt),
                                             _fp(pos), pos.size, _fp(loc), loc.size, _fp(vel), vel.size),
              "step")
        return pos, loc, vel

    def step_positions(self, joints, dt: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One tick toward position targets `joints` (agents, 24, 3) (IK inside); returns as
        `step`."""
        j = _floats_in(joints, "joints")
        pos, loc, vel = self._outs()
        check(self._n.tracker_step_positions(self.ptr, _fp(j), j.size, float(dt),
                                             _fp(pos), pos.size, _fp(loc), loc.size, _fp(vel), vel.size),
              "step_positions")
        return pos, loc, vel

    def get_state(self) -> np.ndarray:
        """A snapshot of the simulation state (opaque float32 array) for `set_state`."""
        n = c_size_t(0)
        check(self._n.tracker_state_size(self.ptr, byref(n)), "get_state")
        s = np.empty(n.value, np.float32)
        got = c_size_t(0)
        check(self._n.tracker_get_state(self.ptr, _fp(s), s.size, byref(got)), "get_state")
        return s

    def set_state(self, state) -> None:
        """Restore a snapshot from `get_state` (same agent count)."""
        s = _floats_in(state, "state").ravel()
        check(self._n.tracker_set_state(self.ptr, _fp(s), s.size), "set_state")

    def status(self, agent: int) -> dict:
        """Status of `agent` after the last tick: mean_error_m, failed, recovering, assist
        fractions of the last step and their means since reset, failures, steps."""
        st = N.physiinter_agent_status()
        st.struct_size = ctypes.sizeof(st)
        check(self._n.tracker_status(self.ptr, int(agent), byref(st)), "status")
        if st.struct_size != ctypes.sizeof(st):
            raise StructSizeError(
                f"struct physiinter_agent_status: the library filled {st.struct_size} bytes, "
                f"these bindings have {ctypes.sizeof(st)}")
        out = {name: getattr(st, name) for name, _ in st._fields_
               if name not in ("struct_size", "reserved", "reserved2")}
        out["failed"] = bool(out["failed"])
        out["recovering"] = bool(out["recovering"])
        return out


def map_clip(clip: Clip, config: ConfigLike = None, *, model: Optional[BodyModel] = None) -> Tuple[Clip, dict]:
    """Physical mapping of a whole clip: returns (corrected Clip, report dict with `before`,
    `after`, `tracking_error_mm`, `success_rate`, `realtime_factor`, `failed_frames`, ...)."""
    if not isinstance(clip, Clip):
        raise TypeError(f"clip must be a Clip, not {type(clip).__name__}")
    n = N.native()
    c = _config(config)
    with _model_or_temporary(model, c) as m:
        out = POINTER(N.physiinter_clip)()
        rep = POINTER(N.physiinter_report)()
        check(n.map_clip(m.ptr, _cfg_ptr(c), clip.ptr, byref(out), byref(rep)), "map_clip")
    mapped = Clip(out)
    return mapped, Report(rep).data


__all__ = ["BodyModel", "Tracker", "map_clip", "tracker_config_default"]
