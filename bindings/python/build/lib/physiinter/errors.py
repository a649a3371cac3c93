"""Python exceptions for PhysiInter status codes: each carries the status and the library's
message (the detailed last-error text where there is one)."""

from __future__ import annotations


class PhysiInterError(Exception):
    """A call into libphysiinter failed. `status` is the numeric code, `status_name` its
    PHYSIINTER_* name, `message` the library's text."""

    status = None
    status_name = "PHYSIINTER_ERROR"

    def __init__(self, message: str, status: int = None):
        super().__init__(message)
        self.message = message
        if status is not None:
            self.status = status

    def __str__(self):
        return f"{self.message} [{self.status_name} = {self.status}]"


class LibraryNotFoundError(PhysiInterError, OSError):
    """The native library could not be found or is not a compatible PhysiInter library."""


class StructSizeError(PhysiInterError):
    """A ctypes struct does not have the size the native library has: the bindings and the
    library do not match. Raised at load, loudly, before any call uses the struct."""


# code -> (name, class name, extra base)
_CODES = {
    1: ("PHYSIINTER_INVALID_ARGUMENT", "InvalidArgumentError", ValueError),
    2: ("PHYSIINTER_NON_FINITE", "NonFiniteError", ValueError),
    3: ("PHYSIINTER_PARSE_ERROR", "ParseError", ValueError),
    4: ("PHYSIINTER_IO_ERROR", "IoError", OSError),
    5: ("PHYSIINTER_LIMIT_EXCEEDED", "LimitExceededError", None),
    6: ("PHYSIINTER_MODEL_ERROR", "ModelError", None),
    7: ("PHYSIINTER_RUNTIME_ERROR", "InferenceRuntimeError", None),
    8: ("PHYSIINTER_SIMULATION_ERROR", "SimulationError", None),
    9: ("PHYSIINTER_CANCELLED", "CancelledError", None),
    100: ("PHYSIINTER_NULL_ARGUMENT", "NullArgumentError", ValueError),
    101: ("PHYSIINTER_PANIC", "PanicError", None),
    102: ("PHYSIINTER_BUFFER_TOO_SMALL", "BufferTooSmallError", None),
    103: ("PHYSIINTER_INVALID_HANDLE", "InvalidHandleError", ValueError),
    104: ("PHYSIINTER_INVALID_STRUCT_SIZE", "InvalidStructSizeError", None),
    105: ("PHYSIINTER_INVALID_UTF8", "InvalidUtf8Error", ValueError),
    106: ("PHYSIINTER_HANDLE_BUSY", "HandleBusyError", None),
    107: ("PHYSIINTER_INTERNAL_ERROR", "InternalError", None),
}

#: status code -> exception class
ERROR_CLASSES = {}
for _code, (_name, _cls, _base) in _CODES.items():
    bases = (PhysiInterError,) + ((_base,) if _base else ())
    klass = type(_cls, bases, {"status": _code, "status_name": _name,
                                           "__doc__": f"Status {_name} ({_code})."})
    ERROR_CLASSES[_code] = klass
    globals()[_cls] = klass

#: status code -> name
STATUS_NAMES = {0: "PHYSIINTER_OK", **{c: n for c, (n, _, _) in _CODES.items()}}


def error_for(status: int, message: str) -> PhysiInterError:
    """The exception for `status` carrying `message`."""
    cls = ERROR_CLASSES.get(status)
    if cls is None:
        e = PhysiInterError(message, status)
        e.status_name = f"unknown status {status}"
        return e
    return cls(message, status)
