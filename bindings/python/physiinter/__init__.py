"""PhysiInter for Python: ctypes bindings of libphysiinter (text-driven two-person motion
generation and physical mapping). Arrays are numpy, persons x frames x joints x 3 (positions,
metres, Y up) or x 4 (quaternions x, y, z, w).

The native library is found, in order: `physiinter.load(path)`, $PHYSIINTER_LIB, next to this
package, then a source checkout's target/release and target/debug.
"""

from ._native import ABI_VERSION, NUM_BODY_JOINTS, NUM_JOINTS, load, native
from .core import (
    Clip,
    Generator,
    Job,
    Progress,
    Report,
    abi_version,
    check,
    last_error_message,
    status_message,
    version,
)
from .tracker import BodyModel, Tracker, map_clip, tracker_config_default
from .errors import *  # noqa: F401,F403  (PhysiInterError and one class per status)
from .errors import ERROR_CLASSES, STATUS_NAMES, PhysiInterError, StructSizeError
from .skeleton import JOINT_NAMES, PARENTS, rest_offsets

__all__ = [
    "ABI_VERSION", "NUM_JOINTS", "NUM_BODY_JOINTS", "load", "native", "Clip", "Generator", "Job",
    "Progress", "Report", "abi_version", "version", "check", "last_error_message",
    "status_message", "PhysiInterError", "StructSizeError", "ERROR_CLASSES", "STATUS_NAMES",
    "JOINT_NAMES", "PARENTS", "rest_offsets", "BodyModel", "Tracker", "map_clip",
    "tracker_config_default",
]
