//! The C ABI and nothing else: status codes, the boundary helper every export goes through,
//! handle helpers, version handshake, and one `<area>.rs` per exported area. No domain logic
//! lives here: each export checks its arguments, calls the core library, and converts.
//!
//! # Conventions for every export (see also the header preamble, `cbindgen.toml`)
//! - Names start with `physiinter_`; fallible functions return [`physiinter_status`]
//!   (`uint32_t`, 0 = [`PHYSIINTER_OK`]) and go through [`guard`]; plain-value functions go
//!   through [`guard_value`]. Panics never cross the boundary.
//! - Results come back through out-parameters, checked at the start with [`Out::new`] and
//!   written last: **out-parameters are written only on success**.
//! - Copy-out into caller buffers uses `(T* buf, size_t len, size_t* out_written)`, `len` in
//!   elements; `buf == NULL && len == 0` is a size query ([`copy_out_with`], [`copy_str_out`]).
//!   A short buffer gives `PHYSIINTER_BUFFER_TOO_SMALL` and nothing is written.
//! - Handles are opaque; declare them with [`handle::Castable`] as `Box` (owned, mutable, one
//!   call at a time) or `Arc` (shared, read-only, thread-safe). Every constructor has a
//!   `*_free` that accepts NULL.
//! - Options structs are `#[repr(C)]` plain data, `uint32_t struct_size` first, no `bool`
//!   (`u8`), explicit padding, a `*_default_sized(out, size)` initializer written with
//!   [`boundary::defaults_out`] (plus the older `*_default(out)`, kept for built programs);
//!   read them with [`options_in`].
//! - Strings in: [`str_in`] (UTF-8) / [`path_in`]; enums come in as `u32` and are validated.
//! - On failure the message goes to this thread's last error text
//!   (`physiinter_last_error_message`); long-running handles may keep their own as well.
//!
//! Areas add `pub mod <area>;` below and keep their exports in `src/ffi/<area>.rs`; after
//! changing an export regenerate the header:
//! `cbindgen --config cbindgen.toml --output include/physiinter.h`.
#![allow(non_camel_case_types)]
#![allow(clippy::missing_safety_doc)]

pub mod boundary;
pub mod clip;
pub mod generator;
pub mod handle;
pub mod metrics;
pub mod status;
pub mod tracker;
pub mod version;

use std::ffi::c_char;

pub use boundary::{
    copy_out_with, copy_str_out, guard, guard_value, options_in, path_in, paths_in, slice_in,
    str_in, BufOut, FfiError, FfiResult, Out,
};
pub use handle::{ArcCastPtr, BoxCastPtr, Castable, OwnershipArc, OwnershipBox};
pub use status::*;

/// Copy the fixed description of status code `status` into `buf` (`len` bytes, NUL-terminated
/// on success); `*out_written` receives its length without the NUL. `buf == NULL && len == 0`
/// only stores the length. Returns `PHYSIINTER_INVALID_ARGUMENT` for a value that is not a
/// status code, `PHYSIINTER_BUFFER_TOO_SMALL` if `len` is too short (nothing written).
/// Does not change the last error text. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_status_message(
    status: u32,
    buf: *mut c_char,
    len: usize,
    out_written: *mut usize,
) -> physiinter_status {
    boundary::guard_quiet(|| {
        let s = physiinter_status::from_u32(status)
            .ok_or_else(|| FfiError::invalid(format!("{status} is not a status code")))?;
        unsafe { copy_str_out(s.message(), buf, len, out_written) }
    })
}

/// Copy the message of the most recent failed call **on this thread** into `buf` (same
/// convention as `physiinter_status_message`). An empty string if no call on this thread has
/// failed. Successful calls leave the text unchanged; this function never changes it.
#[no_mangle]
pub unsafe extern "C" fn physiinter_last_error_message(
    buf: *mut c_char,
    len: usize,
    out_written: *mut usize,
) -> physiinter_status {
    boundary::guard_quiet(|| {
        status::with_last_error(|msg| unsafe { copy_str_out(msg, buf, len, out_written) })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(status: u32) -> (physiinter_status, String) {
        let mut buf = [0 as c_char; 256];
        let mut n = 999usize;
        let st = unsafe { physiinter_status_message(status, buf.as_mut_ptr(), buf.len(), &mut n) };
        let s = unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap().to_string();
        if st == PHYSIINTER_OK {
            assert_eq!(n, s.len());
        } else {
            assert_eq!(n, 999, "out_written must not change on failure");
        }
        (st, s)
    }

    #[test]
    fn status_messages_copy_out_and_validate() {
        assert_eq!(msg(0), (PHYSIINTER_OK, "success".to_string()));
        assert_eq!(msg(102).1, PHYSIINTER_BUFFER_TOO_SMALL.message());
        assert_eq!(msg(55).0, PHYSIINTER_INVALID_ARGUMENT);
        // size query, then a too-short buffer
        let mut n = 0usize;
        let st = unsafe { physiinter_status_message(101, std::ptr::null_mut(), 0, &mut n) };
        assert_eq!((st, n), (PHYSIINTER_OK, PHYSIINTER_PANIC.message().len()));
        let mut small = [7 as c_char; 4];
        let mut n2 = 5usize;
        let st = unsafe { physiinter_status_message(101, small.as_mut_ptr(), 4, &mut n2) };
        assert_eq!((st, n2, small), (PHYSIINTER_BUFFER_TOO_SMALL, 5, [7; 4]));
        let st = unsafe { physiinter_status_message(0, small.as_mut_ptr(), 4, std::ptr::null_mut()) };
        assert_eq!(st, PHYSIINTER_NULL_ARGUMENT);
    }

    #[test]
    fn guard_catches_panics_and_records_last_error() {
        let st = guard("test_fn", || panic!("boom {}", 42));
        assert_eq!(st, PHYSIINTER_PANIC);
        status::with_last_error(|m| assert_eq!(m, "test_fn: internal panic: boom 42"));
        let st = guard("test_fn2", || Err(crate::Error::invalid("bad thing").into()));
        assert_eq!(st, PHYSIINTER_INVALID_ARGUMENT);
        assert_eq!(guard("ok", || Ok(())), PHYSIINTER_OK);
        let mut buf = [0 as c_char; 128];
        let mut n = 0;
        let st = unsafe { physiinter_last_error_message(buf.as_mut_ptr(), 128, &mut n) };
        assert_eq!(st, PHYSIINTER_OK);
        let s = unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap();
        assert_eq!(s, "test_fn2: invalid argument: bad thing");
        assert_eq!(guard_value("v", 5u32, || panic!("x")), 5);
    }

    #[repr(C)]
    #[derive(Clone, Copy, Debug, PartialEq)]
    struct Opts {
        struct_size: u32,
        a: f32,
        b: f32,
    }
    impl Default for Opts {
        fn default() -> Self {
            Opts { struct_size: std::mem::size_of::<Opts>() as u32, a: 1.0, b: 2.0 }
        }
    }

    #[test]
    fn options_grow_and_shrink() {
        unsafe {
            assert_eq!(options_in::<Opts>(std::ptr::null(), "o").unwrap(), Opts::default());
            let old = Opts { struct_size: 8, a: 5.0, b: 9.0 }; // an "older" caller knows only `a`
            let r = options_in(&old, "o").unwrap();
            assert_eq!((r.a, r.b), (5.0, 2.0));
            let bad = Opts { struct_size: 0, a: 0.0, b: 0.0 };
            assert_eq!(options_in(&bad, "o").unwrap_err().status, PHYSIINTER_INVALID_STRUCT_SIZE);
            // a "newer" caller with a bigger struct: known fields read, the rest ignored
            let newer: [u32; 5] = [20, 3.0f32.to_bits(), 4.0f32.to_bits(), 77, 88];
            let r = options_in(newer.as_ptr() as *const Opts, "o").unwrap();
            assert_eq!((r.a, r.b), (3.0, 4.0));
        }
    }

    #[test]
    fn copy_out_rules() {
        let data = [1.0f32, 2.0, 3.0];
        let mut buf = [0.0f32; 2];
        let mut n = 42usize;
        let e = unsafe {
            copy_out_with(3, buf.as_mut_ptr(), 2, &mut n, "buf", |d| d.copy_from_slice(&data))
        };
        assert_eq!(e.unwrap_err().status, PHYSIINTER_BUFFER_TOO_SMALL);
        assert_eq!((buf, n), ([0.0; 2], 42));
        let e = unsafe { copy_out_with(3, std::ptr::null_mut::<f32>(), 5, &mut n, "buf", |_| ()) };
        assert_eq!(e.unwrap_err().status, PHYSIINTER_NULL_ARGUMENT);
        let mut big = [0.0f32; 4];
        unsafe {
            copy_out_with(3, big.as_mut_ptr(), 4, &mut n, "buf", |d| d.copy_from_slice(&data))
        }
        .unwrap();
        assert_eq!((big, n), ([1.0, 2.0, 3.0, 0.0], 3));
    }
}
