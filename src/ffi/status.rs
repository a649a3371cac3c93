//! Status codes of the C ABI, their messages, the mapping from [`crate::Error`], and the
//! per-thread "last error" text.

use std::cell::RefCell;

use crate::Error;

/// Result code of every fallible C function: `0` is success, anything else an error.
///
/// Crosses the ABI as `uint32_t`. Codes `1..=99` correspond one to one to the kinds of the
/// library's error type; codes from `100` are raised by the C boundary itself. Codes are never
/// renumbered; new ones are only appended. Pass any value to `physiinter_status_message` for
/// its description.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[allow(non_camel_case_types)]
pub enum physiinter_status {
    /// Success.
    PHYSIINTER_OK = 0,
    /// An argument is malformed, out of range, or inconsistent with another argument.
    PHYSIINTER_INVALID_ARGUMENT = 1,
    /// A number that must be finite is NaN or infinite.
    PHYSIINTER_NON_FINITE = 2,
    /// A file or text could not be parsed (e.g. a malformed BVH file).
    PHYSIINTER_PARSE_ERROR = 3,
    /// Reading or writing a file failed.
    PHYSIINTER_IO_ERROR = 4,
    /// An input would need more memory or time than the library allows.
    PHYSIINTER_LIMIT_EXCEEDED = 5,
    /// A model bundle or runtime library is missing, malformed or of the wrong version.
    PHYSIINTER_MODEL_ERROR = 6,
    /// The inference runtime failed.
    PHYSIINTER_RUNTIME_ERROR = 7,
    /// The simulation could not proceed.
    PHYSIINTER_SIMULATION_ERROR = 8,
    /// The operation was cancelled by the caller.
    PHYSIINTER_CANCELLED = 9,
    /// A required pointer argument was NULL.
    PHYSIINTER_NULL_ARGUMENT = 100,
    /// The library panicked (a bug); the call had no effect on out-parameters. Handles passed
    /// to that call may be left in an unspecified (but memory-safe) state: free them.
    PHYSIINTER_PANIC = 101,
    /// A caller buffer is shorter than the data to copy; nothing was written.
    PHYSIINTER_BUFFER_TOO_SMALL = 102,
    /// A handle argument does not point to a live object of the expected type.
    PHYSIINTER_INVALID_HANDLE = 103,
    /// The `struct_size` field of an options struct is not a size this library accepts.
    PHYSIINTER_INVALID_STRUCT_SIZE = 104,
    /// A string argument is not valid UTF-8 (or is too long).
    PHYSIINTER_INVALID_UTF8 = 105,
    /// A single-threaded (owned) handle is already in use by another call.
    PHYSIINTER_HANDLE_BUSY = 106,
    /// An internal error the library has no more specific code for.
    PHYSIINTER_INTERNAL_ERROR = 107,
}

pub use physiinter_status::*;

impl physiinter_status {
    /// Every status code, in numeric order.
    pub const ALL: [physiinter_status; 18] = [
        PHYSIINTER_OK,
        PHYSIINTER_INVALID_ARGUMENT,
        PHYSIINTER_NON_FINITE,
        PHYSIINTER_PARSE_ERROR,
        PHYSIINTER_IO_ERROR,
        PHYSIINTER_LIMIT_EXCEEDED,
        PHYSIINTER_MODEL_ERROR,
        PHYSIINTER_RUNTIME_ERROR,
        PHYSIINTER_SIMULATION_ERROR,
        PHYSIINTER_CANCELLED,
        PHYSIINTER_NULL_ARGUMENT,
        PHYSIINTER_PANIC,
        PHYSIINTER_BUFFER_TOO_SMALL,
        PHYSIINTER_INVALID_HANDLE,
        PHYSIINTER_INVALID_STRUCT_SIZE,
        PHYSIINTER_INVALID_UTF8,
        PHYSIINTER_HANDLE_BUSY,
        PHYSIINTER_INTERNAL_ERROR,
    ];

    /// The status with numeric value `code`, if there is one (validates a `uint32_t` from C).
    pub fn from_u32(code: u32) -> Option<physiinter_status> {
        Self::ALL.iter().copied().find(|s| *s as u32 == code)
    }

    /// The fixed, human-readable description of this status (no trailing NUL).
    pub fn message(self) -> &'static str {
        match self {
            PHYSIINTER_OK => "success",
            PHYSIINTER_INVALID_ARGUMENT => "invalid argument",
            PHYSIINTER_NON_FINITE => "non-finite value (NaN or infinity)",
            PHYSIINTER_PARSE_ERROR => "parse error: the input is malformed",
            PHYSIINTER_IO_ERROR => "I/O error: a file could not be read or written",
            PHYSIINTER_LIMIT_EXCEEDED => "resource limit exceeded",
            PHYSIINTER_MODEL_ERROR => "model error: bundle or runtime library missing, malformed or of the wrong version",
            PHYSIINTER_RUNTIME_ERROR => "inference runtime error",
            PHYSIINTER_SIMULATION_ERROR => "simulation error",
            PHYSIINTER_CANCELLED => "cancelled by the caller",
            PHYSIINTER_NULL_ARGUMENT => "a required pointer argument was NULL",
            PHYSIINTER_PANIC => "internal panic (a bug in physiinter); the call had no effect",
            PHYSIINTER_BUFFER_TOO_SMALL => "caller buffer too small; nothing was written",
            PHYSIINTER_INVALID_HANDLE => "invalid handle: not a live object of the expected type",
            PHYSIINTER_INVALID_STRUCT_SIZE => "options struct has an unsupported struct_size",
            PHYSIINTER_INVALID_UTF8 => "string argument is not valid UTF-8",
            PHYSIINTER_HANDLE_BUSY => "handle is in use by another call (owned handles are single-threaded)",
            PHYSIINTER_INTERNAL_ERROR => "internal error",
        }
    }

    /// The status code for a library error.
    pub fn from_error(e: &Error) -> physiinter_status {
        // One arm per `Error` kind. A new `Error` variant lands in the catch-all until a status
        // code is appended for it above.
        #[allow(unreachable_patterns)]
        match e {
            Error::InvalidArgument(_) => PHYSIINTER_INVALID_ARGUMENT,
            Error::NonFinite(_) => PHYSIINTER_NON_FINITE,
            Error::Parse { .. } => PHYSIINTER_PARSE_ERROR,
            Error::Io { .. } => PHYSIINTER_IO_ERROR,
            Error::Limit(_) => PHYSIINTER_LIMIT_EXCEEDED,
            Error::Model(_) => PHYSIINTER_MODEL_ERROR,
            Error::Runtime(_) => PHYSIINTER_RUNTIME_ERROR,
            Error::Simulation(_) => PHYSIINTER_SIMULATION_ERROR,
            Error::Cancelled => PHYSIINTER_CANCELLED,
            _ => PHYSIINTER_INTERNAL_ERROR,
        }
    }
}

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Record `msg` as this thread's last error text (what `physiinter_last_error_message` returns).
pub(crate) fn set_last_error(msg: String) {
    LAST_ERROR.with(|e| *e.borrow_mut() = msg);
}

/// Run `f` on this thread's last error text.
pub(crate) fn with_last_error<R>(f: impl FnOnce(&str) -> R) -> R {
    LAST_ERROR.with(|e| f(&e.borrow()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip_and_have_distinct_messages() {
        let mut seen = std::collections::HashSet::new();
        for s in physiinter_status::ALL {
            assert_eq!(physiinter_status::from_u32(s as u32), Some(s));
            assert!(!s.message().is_empty());
            assert!(seen.insert(s.message()), "duplicate message for {s:?}");
        }
        assert_eq!(physiinter_status::from_u32(10), None);
        assert_eq!(physiinter_status::from_u32(u32::MAX), None);
        assert_eq!(PHYSIINTER_OK as u32, 0);
    }

    #[test]
    fn every_error_kind_has_its_own_code() {
        let errs = [
            Error::invalid("x"),
            Error::NonFinite("x".into()),
            Error::Parse { source_name: "f".into(), line: 1, message: "m".into() },
            Error::io("p", std::io::Error::other("x")),
            Error::Limit("x".into()),
            Error::Model("x".into()),
            Error::Runtime("x".into()),
            Error::Simulation("x".into()),
            Error::Cancelled,
        ];
        let codes: std::collections::HashSet<u32> =
            errs.iter().map(|e| physiinter_status::from_error(e) as u32).collect();
        assert_eq!(codes.len(), errs.len());
        assert!(codes.iter().all(|c| (1..100).contains(c)));
    }
}
