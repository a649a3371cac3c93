"""The Pythonic API over the C ABI: clips (BVH I/O, numpy copy-out), the generator (blocking
generation with a progress callback, and jobs with poll/cancel), and reports."""

from __future__ import annotations

import ctypes
import json
import os
from ctypes import POINTER, byref, c_char, c_char_p, c_float, c_size_t, c_uint8, c_uint32
from pathlib import Path
from typing import Callable, Optional, Sequence, Union

import numpy as np

from . import _native as N
from ._handle import _Handle
from .errors import PhysiInterError, StructSizeError, error_for

PathLike = Union[str, os.PathLike]


def _copy_string(fn, *args) -> str:
    """Call a copy-out string function (size query, then copy)."""
    n = c_size_t(0)
    st = fn(*args, None, 0, byref(n))
    if st != 0:
        raise error_for(st, f"{fn.__name__} failed")
    buf = (c_char * (n.value + 1))()
    st = fn(*args, buf, n.value + 1, byref(n))
    if st != 0:
        raise error_for(st, f"{fn.__name__} failed")
    return buf.value.decode("utf-8", "replace")


def status_message(status: int) -> str:
    """The library's fixed description of a status code."""
    return _copy_string(N.native().status_message, status)


def last_error_message() -> str:
    """The detailed message of the most recent failed call on this thread."""
    return _copy_string(N.native().last_error_message)


def check(status: int, what: str = "") -> None:
    """Raise the exception for a non-zero status, with this thread's last error text."""
    if status == 0:
        return
    msg = ""
    try:
        msg = last_error_message()
    except PhysiInterError:
        pass
    if not msg:
        try:
            msg = status_message(status)
        except PhysiInterError:
            msg = f"status {status}"
    raise error_for(status, msg if not what or what in msg else f"{what}: {msg}")


def version() -> str:
    """The loaded library's version string."""
    return N.native().version


def abi_version() -> int:
    """The loaded library's ABI version."""
    return int(N.native().abi_version())


def _path_bytes(p: PathLike, what: str) -> bytes:
    if not isinstance(p, (str, bytes, os.PathLike)):
        raise TypeError(f"{what} must be a path (str or os.PathLike), not {type(p).__name__}")
    return os.fsencode(p)


def _text_bytes(s, what: str) -> bytes:
    if not isinstance(s, str):
        raise TypeError(f"{what} must be a str, not {type(s).__name__}")
    if "\0" in s:
        raise ValueError(f"{what} contains a NUL character")
    return s.encode("utf-8")


def fill_output_struct(fn, handle, cls):
    """Call `fn(handle, &out)` for a caller-sized output struct `cls` (struct_size first) and
    check that the library filled exactly sizeof(cls) bytes: fewer means the library's struct
    is smaller than the bindings' one (StructSizeError, loudly, instead of reading stale
    fields)."""
    m = cls()
    m.struct_size = ctypes.sizeof(cls)
    check(fn(handle, ctypes.cast(ctypes.pointer(m), fn.argtypes[1])), cls.__name__)
    if m.struct_size != ctypes.sizeof(cls):
        raise StructSizeError(
            f"struct {cls.__name__}: the library filled {m.struct_size} bytes, these bindings "
            f"have {ctypes.sizeof(cls)} -- bindings and library do not match")
    return m


# ---------------------------------------------------------------- clip


class Clip(_Handle):
    """A motion clip (persons x frames on the 24-joint standard skeleton), owned by the
    library and read-only. Free it with `close()` (idempotent) or a `with` block (or let it
    be collected). `ptr` is the raw `const physiinter_clip *`."""

    _free_fn = "clip_free"
    _what = "clip"

    def __init__(self, _ptr):
        if not isinstance(_ptr, POINTER(N.physiinter_clip)) or not _ptr:
            raise TypeError("Clip is created by Clip.load_bvh, Generator.generate or map_clip")
        super().__init__(_ptr)

    @classmethod
    def load_bvh(
        cls,
        paths: Union[PathLike, Sequence[PathLike]],
        *,
        fps_override: Optional[float] = None,
        target_fps: Optional[float] = 30.0,
        calibrate_floor: bool = True,
    ) -> "Clip":
        """Load one BVH file per person (sharing one world frame) retargeted to the standard
        skeleton. `target_fps=None` keeps the source rate."""
        n = N.native()
        if isinstance(paths, (str, bytes, os.PathLike)):
            paths = [paths]
        enc = [_path_bytes(p, "paths[]") for p in paths]
        arr = (c_char_p * max(1, len(enc)))(*enc)
        opts = N.physiinter_bvh_options()
        check(n.default_struct(opts), "bvh_options_default_sized")
        opts.fps_override = float(fps_override or 0.0)
        opts.target_fps = float(target_fps or 0.0)
        opts.calibrate_floor = 1 if calibrate_floor else 0
        out = POINTER(N.physiinter_clip)()
        check(n.clip_load_bvh(arr, len(enc), byref(opts), byref(out)), "load_bvh")
        return cls(out)

    def _u32(self, fn) -> int:
        v = c_uint32(0)
        check(fn(self.ptr, byref(v)))
        return int(v.value)

    @property
    def persons(self) -> int:
        """Number of persons."""
        return self._u32(self._n.clip_persons)

    @property
    def frames(self) -> int:
        """Frames per person."""
        return self._u32(self._n.clip_frames)

    @property
    def fps(self) -> float:
        """Frame rate (frames per second)."""
        v = c_float(0)
        check(self._n.clip_fps(self.ptr, byref(v)))
        return float(v.value)

    @property
    def shape(self) -> tuple:
        """(persons, frames)."""
        return (self.persons, self.frames)

    def _floats(self, fn, comps: int) -> np.ndarray:
        p, f = self.persons, self.frames
        need = c_size_t(0)
        check(fn(self.ptr, None, 0, byref(need)))
        if need.value != p * f * N.NUM_JOINTS * comps:
            raise PhysiInterError(
                f"library reports {need.value} floats, expected {p}x{f}x{N.NUM_JOINTS}x{comps}"
            )
        a = np.empty((p, f, N.NUM_JOINTS, comps), dtype=np.float32)
        got = c_size_t(0)
        check(fn(self.ptr, a.ctypes.data_as(POINTER(c_float)), a.size, byref(got)))
        return a

    def positions(self) -> np.ndarray:
        """Global joint positions, metres, Y up: float32 array persons x frames x 24 x 3."""
        return self._floats(self._n.clip_positions, 3)

    def rotations(self) -> np.ndarray:
        """Local joint rotations as unit quaternions (x, y, z, w): persons x frames x 24 x 4."""
        return self._floats(self._n.clip_rotations, 4)

    def save_bvh(self, out_prefix: PathLike) -> list:
        """Write `{out_prefix}_0.bvh`, `_1.bvh`, ... (standard skeleton); returns the paths."""
        n = c_size_t(0)
        check(self._n.clip_save_bvh(self.ptr, _path_bytes(out_prefix, "out_prefix"), byref(n)), "save_bvh")
        return [Path(f"{os.fsdecode(out_prefix)}_{i}.bvh") for i in range(n.value)]

    def metrics(self) -> dict:
        """The clip's physical metrics (DESIGN §5): penetration_mm, float_mm, foot_contact_mm,
        skate_cm_s, pfc, interpenetration_cm3 (None for one person), mpjpe_pos_rot_mm,
        jerk_m_s3, persons, frames, fps."""
        m = fill_output_struct(self._n.clip_metrics, self.ptr, N.physiinter_metrics)
        out = {name: getattr(m, name) for name, _ in m._fields_
               if name not in ("struct_size", "reserved", "has_interpenetration")}
        for k in ("persons", "frames"):
            out[k] = int(out[k])
        if not m.has_interpenetration:
            out["interpenetration_cm3"] = None
        return out

    def tracking_error_mm(self, other: "Clip") -> float:
        """Mean distance between corresponding body joints of this clip and `other`, mm."""
        if not isinstance(other, Clip):
            raise TypeError(f"other must be a Clip, not {type(other).__name__}")
        v = c_float(0)
        check(self._n.clip_tracking_error(self.ptr, other.ptr, byref(v)), "tracking_error")
        return float(v.value)

    def __repr__(self):
        if self._ptr is None:
            return "<physiinter.Clip closed>"
        return f"<physiinter.Clip persons={self.persons} frames={self.frames} fps={self.fps:g}>"


# ---------------------------------------------------------------- generator


class Progress:
    """A progress snapshot: `stage` (a name), `step`/`total_steps` (denoising), `fraction` 0..1."""

    __slots__ = ("stage", "stage_code", "step", "total_steps", "fraction")

    def __init__(self, p: N.physiinter_progress):
        self.stage_code = int(p.stage)
        self.stage = N.STAGE_NAMES.get(self.stage_code, str(self.stage_code))
        self.step = int(p.step)
        self.total_steps = int(p.total_steps)
        self.fraction = float(p.fraction)

    def __repr__(self):
        return f"Progress({self.stage}, step {self.step}/{self.total_steps}, {self.fraction:.2f})"


class Report:
    """What a generation reports (timings, steps, warnings, metrics), as a dict in `.data`."""

    def __init__(self, _ptr):
        n = N.native()
        try:
            self.json = _copy_string(n.report_json, _ptr)
        finally:
            n.report_free(_ptr)
        self.data = json.loads(self.json)

    def __getitem__(self, k):
        return self.data[k]

    def __repr__(self):
        return f"<physiinter.Report {self.json[:120]}>"


_REQUEST_KEYS = ("seconds", "frames", "seed", "steps", "guidance", "physics", "persons",
                 "reconstruction", "keep_model_height", "keep_model_jitter")


def _request(text, **kw):
    unknown = [k for k in kw if k not in _REQUEST_KEYS]
    if unknown:
        raise TypeError(f"unexpected arguments: {', '.join(unknown)}")
    n = N.native()
    req = N.physiinter_request()
    check(n.default_struct(req), "request_default_sized")
    tb = _text_bytes(text, "text")
    req.text = tb
    for name in ("seconds", "guidance"):
        v = kw.get(name)
        if v is not None:
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise TypeError(f"{name} must be a number, not {type(v).__name__}")
            setattr(req, name, float(v))
    for name in ("frames", "seed", "steps", "persons"):
        v = kw.get(name)
        if v is not None:
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool):
                raise TypeError(f"{name} must be an int, not {type(v).__name__}")
            if v < 0:
                raise ValueError(f"{name} must be >= 0")
            setattr(req, name, int(v))
    for name in ("physics", "keep_model_height", "keep_model_jitter"):
        v = kw.get(name)
        if v is not None:
            setattr(req, name, 1 if v else 0)
    reconstruction = kw.get("reconstruction")
    if reconstruction is not None:
        codes = {"positions": N.RECONSTRUCT_POSITIONS, "rotations": N.RECONSTRUCT_ROTATIONS}
        if reconstruction not in codes:
            raise ValueError("reconstruction must be 'positions' or 'rotations'")
        req.reconstruction = codes[reconstruction]
    return req, tb  # keep tb alive with req


class Generator(_Handle):
    """A loaded model bundle. Thread-safe: several threads may generate on one generator.
    `close()` releases it (idempotent; running jobs keep the model alive); `ptr` is the raw
    `const physiinter_generator *`."""

    _free_fn = "generator_free"
    _what = "generator"

    def __init__(self, model_dir: Optional[PathLike] = None, *, ort_library: Optional[PathLike] = None,
                 threads: int = 0):
        super().__init__()
        n = self._n
        cfg = N.physiinter_generator_config()
        check(n.default_struct(cfg), "generator_config_default_sized")
        if not isinstance(threads, int) or isinstance(threads, bool) or threads < 0:
            raise TypeError("threads must be a non-negative int")
        cfg.threads = threads
        keep = []
        if model_dir is not None:
            keep.append(_path_bytes(model_dir, "model_dir"))
            cfg.model_dir = keep[-1]
        if ort_library is not None:
            keep.append(_path_bytes(ort_library, "ort_library"))
            cfg.ort_library = keep[-1]
        out = POINTER(N.physiinter_generator)()
        check(n.generator_new(byref(cfg), byref(out)), "Generator")
        self._ptr = out

    def generate(
        self,
        text: str,
        *,
        seconds: Optional[float] = None,
        frames: Optional[int] = None,
        seed: Optional[int] = None,
        steps: Optional[int] = None,
        guidance: Optional[float] = None,
        physics: Optional[bool] = None,
        persons: Optional[int] = None,
        reconstruction: Optional[str] = None,
        keep_model_height: Optional[bool] = None,
        keep_model_jitter: Optional[bool] = None,
        progress: Optional[Callable[[Progress], Optional[bool]]] = None,
        report: bool = False,
    ):
        """Generate one clip, blocking (the GIL is released while the library works).
        `progress(p)` is called on this thread before each stage and after every denoising
        step; returning False cancels (CancelledError). An exception raised in `progress`
        cancels and is re-raised here. Returns the Clip, or (Clip, Report) if `report`.
        By default each person is put on the floor and the predicted positions are smoothed
        over time (σ = 1 frame) before physics; `keep_model_height` / `keep_model_jitter`
        turn those off (see `physiinter_request` in the C header)."""
        req, _keep = _request(text, seconds=seconds, frames=frames, seed=seed, steps=steps,
                              guidance=guidance, physics=physics, persons=persons,
                              reconstruction=reconstruction, keep_model_height=keep_model_height,
                              keep_model_jitter=keep_model_jitter)
        raised = []
        cb = N.progress_fn()  # NULL
        if progress is not None:
            if not callable(progress):
                raise TypeError("progress must be callable")

            def _cb(p, _ud):
                try:
                    if p.contents.struct_size != ctypes.sizeof(N.physiinter_progress):
                        raise StructSizeError(
                            f"struct physiinter_progress: library {p.contents.struct_size} bytes, "
                            f"bindings {ctypes.sizeof(N.physiinter_progress)}")
                    r = progress(Progress(p.contents))
                    return 0 if r is False else 1
                except BaseException as e:  # never unwind into the library
                    raised.append(e)
                    return 0

            cb = N.progress_fn(_cb)
        clip = POINTER(N.physiinter_clip)()
        rep = POINTER(N.physiinter_report)()
        st = self._n.generate(self.ptr, byref(req), cb, None, byref(clip),
                              byref(rep) if report else None)
        if raised:
            if st == 0:
                self._n.clip_free(clip)
                if report:
                    self._n.report_free(rep)
            raise raised[0]
        check(st, "generate")
        c = Clip(clip)
        return (c, Report(rep)) if report else c

    def submit(self, text: str, **kw) -> "Job":
        """Start a generation on a library worker thread; returns a Job at once. Keyword
        arguments as for `generate` (without progress/report)."""
        req, _keep = _request(text, **kw)
        out = POINTER(N.physiinter_job)()
        check(self._n.generate_submit(self.ptr, byref(req), byref(out)), "submit")
        return Job(out)

    def last_error(self) -> str:
        """The message of the most recent failed generation on this generator."""
        return _copy_string(self._n.generator_last_error, self.ptr)


class Job(_Handle):
    """A generation running on a library worker thread: poll, cancel, wait/take (any thread).
    `close()` releases the job (cancels and waits for an unfinished one); `ptr` is the raw
    `const physiinter_job *`."""

    _free_fn = "job_free"
    _what = "job"

    def __init__(self, _ptr):
        super().__init__(_ptr)

    def poll(self) -> tuple:
        """(Progress, finished) without blocking."""
        p = N.physiinter_progress()
        fin = c_uint8(0)
        check(self._n.job_poll(self.ptr, byref(p), byref(fin)))
        return Progress(p), bool(fin.value)

    @property
    def finished(self) -> bool:
        """Whether the job has finished (successfully, failed or cancelled)."""
        return self.poll()[1]

    def cancel(self) -> None:
        """Ask the job to stop before its next denoising step (idempotent)."""
        check(self._n.job_cancel(self.ptr))

    def _result(self, fn, report: bool):
        clip = POINTER(N.physiinter_clip)()
        rep = POINTER(N.physiinter_report)()
        check(fn(self.ptr, byref(clip), byref(rep) if report else None), "job")
        c = Clip(clip)
        return (c, Report(rep)) if report else c

    def take(self, report: bool = False):
        """The finished job's Clip (or (Clip, Report)); raises its error (CancelledError)."""
        return self._result(self._n.job_take, report)

    def wait(self, report: bool = False):
        """Block until finished (GIL released), then take the result."""
        return self._result(self._n.job_wait, report)
