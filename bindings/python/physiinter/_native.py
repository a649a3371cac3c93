"""The native library: finding and loading libphysiinter, the C structs, and the prototype
(argtypes/restype) of every exported function, checked against the library at load."""

from __future__ import annotations

import ctypes
import os
import sys
import threading
from ctypes import (
    CFUNCTYPE,
    POINTER,
    Structure,
    c_char,
    c_char_p,
    c_double,
    c_float,
    c_size_t,
    c_uint8,
    c_uint32,
    c_uint64,
    c_void_p,
)
from pathlib import Path
from typing import Optional

from .errors import LibraryNotFoundError, StructSizeError

#: The ABI version these bindings were written for (the header's PHYSIINTER_ABI_VERSION).
ABI_VERSION = 1
#: Joints per frame in every per-joint array (22 body joints + 2 hands).
NUM_JOINTS = 24
#: Body joints of the motion representation.
NUM_BODY_JOINTS = 22

status_t = c_uint32

# ---------------------------------------------------------------- opaque handle types
# Distinct ctypes types per handle, so passing a generator where a clip is expected raises
# ctypes.ArgumentError instead of reaching the library.


class physiinter_clip(Structure):
    """Opaque clip handle."""


class physiinter_generator(Structure):
    """Opaque generator handle."""


class physiinter_job(Structure):
    """Opaque job handle."""


class physiinter_report(Structure):
    """Opaque report handle."""


class physiinter_body_model(Structure):
    """Opaque body-model handle (tracker)."""


class physiinter_tracker(Structure):
    """Opaque tracker handle."""


# ---------------------------------------------------------------- plain-data structs


class physiinter_bvh_options(Structure):
    _fields_ = [
        ("struct_size", c_uint32),
        ("fps_override", c_float),
        ("target_fps", c_float),
        ("calibrate_floor", c_uint8),
        ("reserved", c_uint8 * 3),
    ]


class physiinter_generator_config(Structure):
    _fields_ = [
        ("struct_size", c_uint32),
        ("threads", c_uint32),
        ("model_dir", c_char_p),
        ("ort_library", c_char_p),
    ]


class physiinter_request(Structure):
    _fields_ = [
        ("struct_size", c_uint32),
        ("persons", c_uint32),
        ("text", c_char_p),
        ("seconds", c_float),
        ("frames", c_uint32),
        ("seed", c_uint64),
        ("steps", c_uint32),
        ("guidance", c_float),
        ("physics", c_uint8),
        ("reconstruction", c_uint8),  # C: from_rotations
        ("keep_model_height", c_uint8),
        ("keep_model_jitter", c_uint8),
        ("reserved", c_uint8 * 4),
    ]


class physiinter_progress(Structure):
    _fields_ = [
        ("struct_size", c_uint32),
        ("stage", c_uint32),
        ("step", c_uint32),
        ("total_steps", c_uint32),
        ("fraction", c_float),
    ]


class physiinter_metrics(Structure):
    _fields_ = [
        ("struct_size", c_uint32),
        ("persons", c_uint32),
        ("frames", c_uint32),
        ("fps", c_float),
        ("penetration_mm", c_float),
        ("float_mm", c_float),
        ("foot_contact_mm", c_float),
        ("skate_cm_s", c_float),
        ("pfc", c_float),
        ("interpenetration_cm3", c_float),
        ("mpjpe_pos_rot_mm", c_float),
        ("jerk_m_s3", c_float),
        ("has_interpenetration", c_uint8),
        ("reserved", c_uint8 * 3),
    ]


class physiinter_tracker_config(Structure):
    _fields_ = [
        ("struct_size", c_uint32),
        ("physics_hz", c_float),
        ("solver_iterations", c_uint32),
        ("armature", c_float),
        ("gravity", c_float),
        ("body_mass", c_float),
        ("friction", c_float),
        ("foot_friction", c_float),
        ("gain_scale", c_float),
        ("root_kp", c_float),
        ("root_kd", c_float),
        ("root_max_horizontal", c_float),
        ("root_max_up", c_float),
        ("root_max_down", c_float),
        ("root_rot_kp", c_float),
        ("root_rot_kd", c_float),
        ("root_max_torque", c_float),
        ("fail_mean_error", c_float),
        ("fail_head_drop", c_float),
        ("recovery_blend_ticks", c_uint32),
        ("placement_clearance", c_float),
        ("joint_kp", c_float * 24),
        ("joint_kd", c_float * 24),
        ("velocity_feedforward", c_uint8),
        ("reserved", c_uint8 * 3),
        ("part_assist", c_float),
        ("part_vertical", c_float),
        ("foot_assist_gain", c_float),
        ("contact_margin", c_float),
        ("ground_lift", c_float),
        ("ground_contact_hz", c_float),
        ("body_contact_hz", c_float),
        ("clip_smoothing_frames", c_float),
        ("foot_lock_speed", c_float),
        ("foot_lock_height", c_float),
        ("foot_lock_blend_frames", c_float),
        ("solver_pgs_iterations", c_uint32),
        ("output_from_positions", c_uint8),
        ("reserved2", c_uint8 * 3),
        ("root_max_up_airborne", c_float),
    ]


class physiinter_agent_status(Structure):
    _fields_ = [
        ("struct_size", c_uint32),
        ("mean_error_m", c_float),
        ("failed", c_uint8),
        ("recovering", c_uint8),
        ("reserved", c_uint8 * 2),
        ("assist_force_fraction", c_float),
        ("assist_up_fraction", c_float),
        ("assist_torque_nm", c_float),
        ("failures", c_uint32),
        ("reserved2", c_uint32),
        ("steps", c_uint64),
        ("mean_assist_force_fraction", c_double),
        ("mean_assist_up_fraction", c_double),
        ("mean_assist_torque_nm", c_double),
    ]


#: The progress callback type of physiinter_generate.
progress_fn = CFUNCTYPE(c_uint8, POINTER(physiinter_progress), c_void_p)

# Values of physiinter_progress.stage and physiinter_request.reconstruction.
STAGE_QUEUED, STAGE_TEXT, STAGE_DENOISE, STAGE_POST, STAGE_PHYSICS, STAGE_DONE = range(6)
STAGE_NAMES = {0: "queued", 1: "text", 2: "denoise", 3: "post", 4: "physics", 5: "done"}
RECONSTRUCT_POSITIONS, RECONSTRUCT_ROTATIONS = 0, 1

# ---------------------------------------------------------------- prototypes
# name -> (restype, [argtypes]). Every function of include/physiinter.h must be here (a test
# parses the header and checks). Functions the loaded library lacks stay unbound; calling them
# raises NotImplementedError (an older library).

_P = POINTER
_szp = _P(c_size_t)
PROTOTYPES = {
    "physiinter_status_message": (status_t, [c_uint32, _P(c_char), c_size_t, _szp]),
    "physiinter_last_error_message": (status_t, [_P(c_char), c_size_t, _szp]),
    "physiinter_version": (c_char_p, []),
    "physiinter_abi_version": (c_uint32, []),
    # clip
    "physiinter_bvh_options_default": (status_t, [_P(physiinter_bvh_options)]),
    "physiinter_bvh_options_default_sized": (status_t, [_P(physiinter_bvh_options), c_size_t]),
    "physiinter_clip_load_bvh": (
        status_t,
        [_P(c_char_p), c_size_t, _P(physiinter_bvh_options), _P(_P(physiinter_clip))],
    ),
    "physiinter_clip_save_bvh": (status_t, [_P(physiinter_clip), c_char_p, _szp]),
    "physiinter_clip_persons": (status_t, [_P(physiinter_clip), _P(c_uint32)]),
    "physiinter_clip_frames": (status_t, [_P(physiinter_clip), _P(c_uint32)]),
    "physiinter_clip_fps": (status_t, [_P(physiinter_clip), _P(c_float)]),
    "physiinter_clip_positions": (status_t, [_P(physiinter_clip), _P(c_float), c_size_t, _szp]),
    "physiinter_clip_rotations": (status_t, [_P(physiinter_clip), _P(c_float), c_size_t, _szp]),
    "physiinter_clip_free": (None, [_P(physiinter_clip)]),
    # generator
    "physiinter_generator_config_default": (status_t, [_P(physiinter_generator_config)]),
    "physiinter_generator_config_default_sized": (
        status_t,
        [_P(physiinter_generator_config), c_size_t],
    ),
    "physiinter_generator_new": (
        status_t,
        [_P(physiinter_generator_config), _P(_P(physiinter_generator))],
    ),
    "physiinter_request_default": (status_t, [_P(physiinter_request)]),
    "physiinter_request_default_sized": (status_t, [_P(physiinter_request), c_size_t]),
    "physiinter_generate": (
        status_t,
        [
            _P(physiinter_generator),
            _P(physiinter_request),
            progress_fn,
            c_void_p,
            _P(_P(physiinter_clip)),
            _P(_P(physiinter_report)),
        ],
    ),
    "physiinter_generate_submit": (
        status_t,
        [_P(physiinter_generator), _P(physiinter_request), _P(_P(physiinter_job))],
    ),
    "physiinter_job_poll": (status_t, [_P(physiinter_job), _P(physiinter_progress), _P(c_uint8)]),
    "physiinter_job_cancel": (status_t, [_P(physiinter_job)]),
    "physiinter_job_take": (
        status_t,
        [_P(physiinter_job), _P(_P(physiinter_clip)), _P(_P(physiinter_report))],
    ),
    "physiinter_job_wait": (
        status_t,
        [_P(physiinter_job), _P(_P(physiinter_clip)), _P(_P(physiinter_report))],
    ),
    "physiinter_job_free": (None, [_P(physiinter_job)]),
    "physiinter_report_json": (status_t, [_P(physiinter_report), _P(c_char), c_size_t, _szp]),
    "physiinter_report_free": (None, [_P(physiinter_report)]),
    "physiinter_generator_last_error": (
        status_t,
        [_P(physiinter_generator), _P(c_char), c_size_t, _szp],
    ),
    "physiinter_generator_free": (None, [_P(physiinter_generator)]),
    # metrics
    "physiinter_clip_metrics": (status_t, [_P(physiinter_clip), _P(physiinter_metrics)]),
    "physiinter_metrics_size": (c_size_t, []),
    "physiinter_clip_tracking_error": (
        status_t,
        [_P(physiinter_clip), _P(physiinter_clip), _P(c_float)],
    ),
    # tracker
    "physiinter_tracker_config_default": (status_t, [_P(physiinter_tracker_config)]),
    "physiinter_tracker_config_default_sized": (
        status_t,
        [_P(physiinter_tracker_config), c_size_t],
    ),
    "physiinter_tracker_config_size": (c_size_t, []),
    "physiinter_agent_status_size": (c_size_t, []),
    "physiinter_body_model_new": (
        status_t,
        [_P(physiinter_tracker_config), _P(_P(physiinter_body_model))],
    ),
    "physiinter_body_model_free": (None, [_P(physiinter_body_model)]),
    "physiinter_tracker_new": (
        status_t,
        [_P(physiinter_body_model), _P(physiinter_tracker_config), c_uint32, _P(_P(physiinter_tracker))],
    ),
    "physiinter_tracker_agents": (status_t, [_P(physiinter_tracker), _P(c_uint32)]),
    "physiinter_tracker_reset": (
        status_t,
        [_P(physiinter_tracker), c_uint32, _P(c_float), c_size_t, _P(c_float), c_size_t,
         _P(c_float), c_size_t],
    ),
    "physiinter_tracker_step_rotations": (
        status_t,
        [_P(physiinter_tracker), _P(c_float), c_size_t, _P(c_float), c_size_t, c_float,
         _P(c_float), c_size_t, _P(c_float), c_size_t, _P(c_float), c_size_t],
    ),
    "physiinter_tracker_step_positions": (
        status_t,
        [_P(physiinter_tracker), _P(c_float), c_size_t, c_float,
         _P(c_float), c_size_t, _P(c_float), c_size_t, _P(c_float), c_size_t],
    ),
    "physiinter_tracker_state_size": (status_t, [_P(physiinter_tracker), _szp]),
    "physiinter_tracker_get_state": (status_t, [_P(physiinter_tracker), _P(c_float), c_size_t, _szp]),
    "physiinter_tracker_set_state": (status_t, [_P(physiinter_tracker), _P(c_float), c_size_t]),
    "physiinter_tracker_status": (
        status_t,
        [_P(physiinter_tracker), c_uint32, _P(physiinter_agent_status)],
    ),
    "physiinter_tracker_free": (None, [_P(physiinter_tracker)]),
    "physiinter_map_clip": (
        status_t,
        [_P(physiinter_body_model), _P(physiinter_tracker_config), _P(physiinter_clip),
         _P(_P(physiinter_clip)), _P(_P(physiinter_report))],
    ),
}

#: Output structs the caller sizes (no *_default): checked at load through
#: `physiinter_<struct>_size()` when the library exports it, and on every call through the
#: `struct_size` the library writes back (the bytes it filled).
OUTPUT_STRUCTS = [physiinter_metrics, physiinter_agent_status]

#: Options structs checked at load: (ctypes struct, name of its *_default function).
#: The library's size is read from a `physiinter_<struct>_size()` export if it has one, else
#: from the `struct_size` its `*_default_sized()` (or, in a library without it, its
#: `*_default()`) writes into an oversized buffer (the library's own sizeof).
#: The structs are filled with `Native.default_struct`, which calls
#: `physiinter_<x>_default_sized(&s, ctypes.sizeof(s))`.
STRUCTS = [
    (physiinter_bvh_options, "physiinter_bvh_options_default"),
    (physiinter_generator_config, "physiinter_generator_config_default"),
    (physiinter_request, "physiinter_request_default"),
    (physiinter_tracker_config, "physiinter_tracker_config_default"),
]


#: ctypes options struct -> the name of its *_default function.
_DEFAULT_FN = dict(STRUCTS)


def library_struct_size(lib: ctypes.CDLL, cls: type, default_fn: str) -> int:
    """The size the loaded library has for struct `cls` (see STRUCTS)."""
    short = cls.__name__[len("physiinter_"):]
    if _has(lib, f"physiinter_{short}_size"):
        size_fn = getattr(lib, f"physiinter_{short}_size")
        size_fn.restype = c_size_t
        size_fn.argtypes = []
        return int(size_fn())
    if default_fn is None:
        raise StructSizeError(f"the library exports no physiinter_{short}_size()")
    # Write the defaults into an oversized buffer: the library stores sizeof(T) first (the
    # _sized function is told the buffer's size and writes the library's struct, no more).
    buf = (c_uint8 * 4096)()
    if _has(lib, default_fn + "_sized"):
        fn = getattr(lib, default_fn + "_sized")
        fn.restype = status_t
        fn.argtypes = [c_void_p, c_size_t]
        st = fn(ctypes.cast(buf, c_void_p), len(buf))
        used = default_fn + "_sized"
    else:  # a library from before the _sized functions
        fn = getattr(lib, default_fn)
        fn.restype = status_t
        fn.argtypes = [c_void_p]
        st = fn(ctypes.cast(buf, c_void_p))
        used = default_fn
    if st != 0:
        raise StructSizeError(f"{used} failed with status {st}")
    return int(c_uint32.from_buffer(buf).value)


def check_struct_size(lib: ctypes.CDLL, cls: type, default_fn: str) -> None:
    """Raise StructSizeError if the library's size of `cls` differs from the ctypes one."""
    theirs = library_struct_size(lib, cls, default_fn)
    ours = ctypes.sizeof(cls)
    if theirs != ours:
        raise StructSizeError(
            f"struct {cls.__name__}: the native library has {theirs} bytes, these bindings "
            f"{ours} bytes -- the bindings do not match the library (rebuild or reinstall one "
            f"of them); refusing to load"
        )


def _has(lib: ctypes.CDLL, name: str) -> bool:
    try:
        getattr(lib, name)
        return True
    except AttributeError:
        return False


# ---------------------------------------------------------------- finding the library

_LIB_NAMES = {"linux": "libphysiinter.so", "darwin": "libphysiinter.dylib", "win32": "physiinter.dll"}
LIB_NAME = _LIB_NAMES.get(sys.platform, "libphysiinter.so")


def _repo_candidates() -> list:
    """target/release and target/debug of a source checkout above this package or the cwd."""
    out = []
    starts = [Path(__file__).resolve().parent, Path.cwd().resolve()]
    seen = set()
    for start in starts:
        for d in [start, *start.parents]:
            if d in seen:
                continue
            seen.add(d)
            if (d / "Cargo.toml").is_file() and (d / "include" / "physiinter.h").is_file():
                target = Path(os.environ.get("CARGO_TARGET_DIR", d / "target"))
                out += [target / "release" / LIB_NAME, target / "debug" / LIB_NAME]
                break
    return out


def candidates(path: Optional[str] = None) -> list:
    """Where the library is looked for, in order: `path`, $PHYSIINTER_LIB, next to this
    package, then a source checkout's target/release and target/debug."""
    c = []
    if path:
        return [Path(path)]
    env = os.environ.get("PHYSIINTER_LIB")
    if env:
        return [Path(env)]
    c.append(Path(__file__).resolve().parent / LIB_NAME)
    c += _repo_candidates()
    return c


class Native:
    """The loaded library with every prototype bound (one per process, see `native()`)."""

    def __init__(self, path: Optional[str] = None):
        tried = candidates(path)
        found = next((p for p in tried if p.is_file()), None)
        if found is None:
            raise LibraryNotFoundError(
                "libphysiinter not found; tried: " + ", ".join(str(p) for p in tried)
                + " (pass a path, set PHYSIINTER_LIB, or `cargo build --release`)"
            )
        self.path = str(found.resolve())
        self.lib = ctypes.CDLL(self.path)
        self.missing = []
        for name, (res, args) in PROTOTYPES.items():
            if not _has(self.lib, name):
                self.missing.append(name)
                continue
            f = getattr(self.lib, name)
            f.restype = res
            f.argtypes = args
            setattr(self, name[len("physiinter_"):], f)
        if "physiinter_abi_version" in self.missing:
            raise LibraryNotFoundError(f"{self.path} is not a PhysiInter library")
        abi = self.lib.physiinter_abi_version()
        if abi != ABI_VERSION:
            raise LibraryNotFoundError(
                f"{self.path} has ABI version {abi}, these bindings need {ABI_VERSION}"
            )
        for cls, default_fn in STRUCTS:
            if default_fn not in self.missing:
                check_struct_size(self.lib, cls, default_fn)
        for cls in OUTPUT_STRUCTS:
            size_fn = f"physiinter_{cls.__name__[len('physiinter_'):]}_size"
            if _has(self.lib, size_fn):
                check_struct_size(self.lib, cls, None)
        self.version = self.lib.physiinter_version().decode()
        # physiinter_progress is written by the library: its size is checked on each callback.

    def has(self, name: str) -> bool:
        """Whether the loaded library exports `physiinter_<name>`."""
        return name in self.__dict__

    def default_struct(self, s) -> int:
        """Fill options struct `s` (an instance of a class of STRUCTS) with the library's
        defaults and return the status: `physiinter_<x>_default_sized(&s, ctypes.sizeof(s))`,
        which writes at most `sizeof(s)` bytes. A library from before the _sized functions gets
        its `physiinter_<x>_default(&s)` (safe: the sizes were checked equal at load). Raises
        StructSizeError if the library reports another size than the ctypes struct's."""
        default_fn = _DEFAULT_FN[type(s)][len("physiinter_"):]
        if self.has(default_fn + "_sized"):
            st = getattr(self, default_fn + "_sized")(ctypes.byref(s), ctypes.sizeof(s))
        else:
            st = getattr(self, default_fn)(ctypes.byref(s))
        if st == 0 and s.struct_size != ctypes.sizeof(s):
            raise StructSizeError(
                f"struct {type(s).__name__}: the native library wrote struct_size {s.struct_size}, "
                f"these bindings have {ctypes.sizeof(s)} bytes -- the bindings do not match the library"
            )
        return st

    def __getattr__(self, name):
        # Only reached for names not bound in __init__.
        full = "physiinter_" + name
        if full in PROTOTYPES:
            raise NotImplementedError(f"the loaded library ({self.__dict__.get('path')}) has no {full}")
        raise AttributeError(name)


_native: Optional[Native] = None
_lock = threading.Lock()


def load(path: Optional[str] = None) -> Native:
    """Load the library (once per process). `path` overrides the search; a second call with a
    different path after the library is loaded raises."""
    global _native
    with _lock:
        if _native is None:
            _native = Native(path)
        elif path and Path(path).resolve() != Path(_native.path):
            raise RuntimeError(f"physiinter is already loaded from {_native.path}")
        return _native


def native() -> Native:
    """The loaded library (loading it with the default search on first use)."""
    return _native if _native is not None else load()
