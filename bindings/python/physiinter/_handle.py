"""The one base of the classes that own a library handle (Clip, Generator, Job, BodyModel,
Tracker): the raw pointer, the library function that frees it, `close()` (idempotent), the
`with` block and collection by the garbage collector."""

from __future__ import annotations

from . import _native as N


class _Handle:
    """Owns one raw handle pointer (`_ptr`, None once closed) and frees it with the library
    function named by the subclass's `_free_fn` (e.g. "clip_free"). `_what` names the handle
    in the "the ... is closed" error of `ptr`. The loaded library is kept on the instance
    (`_n`) so that `close()` still works from `__del__` at interpreter shutdown, when module
    globals may already be gone."""

    _free_fn: str = ""
    _what: str = "handle"
    _ptr = None  # also the value seen by close()/__del__ when __init__ failed early

    def __init__(self, ptr=None):
        self._n = N.native()
        self._ptr = ptr

    @property
    def ptr(self):
        """The raw handle pointer (e.g. `const physiinter_clip *`), valid while this object is
        open; ValueError once it is closed."""
        if self._ptr is None:
            raise ValueError(f"the {self._what} is closed")
        return self._ptr

    def close(self) -> None:
        """Release the handle (idempotent; see the class for what closing means for it)."""
        if self._ptr is not None:
            getattr(self._n, self._free_fn)(self._ptr)
            self._ptr = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
