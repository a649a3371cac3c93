//! The one boundary every exported function goes through: panic catching, error → status +
//! last-error text, and checked conversion of raw C arguments (pointers, slices, strings,
//! out-parameters, options structs).
//!
//! Shape of an export (status-returning):
//!
//! ```ignore
//! #[no_mangle]
//! pub unsafe extern "C" fn physiinter_thing_count(
//!     thing: *const physiinter_thing,
//!     out_count: *mut u32,
//! ) -> physiinter_status {
//!     guard("physiinter_thing_count", || {
//!         let thing = unsafe { physiinter_thing::arc_ref(thing, "thing") }?;
//!         let out = unsafe { Out::new(out_count, "out_count") }?;
//!         let n = thing.count();           // all fallible work first ...
//!         out.write(n as u32);             // ... out-parameters written last, on success only
//!         Ok(())
//!     })
//! }
//! ```
//!
//! Functions that cannot fail and return a plain value (a version number, `void` for `*_free`)
//! use [`guard_value`] with the value to return if a panic is caught.

use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use super::status::{physiinter_status, set_last_error, *};

/// An error on its way to the C caller: a status code and a message for the last-error text.
#[derive(Debug)]
pub struct FfiError {
    /// The status returned to C.
    pub status: physiinter_status,
    /// The message stored as the thread's last error text.
    pub message: String,
}

/// Result type of the closures run by [`guard`].
pub type FfiResult<T> = Result<T, FfiError>;

impl FfiError {
    /// An error with an explicit status and message.
    pub fn new(status: physiinter_status, message: impl Into<String>) -> FfiError {
        FfiError { status, message: message.into() }
    }

    /// `PHYSIINTER_NULL_ARGUMENT` for the argument called `name`.
    pub fn null(name: &str) -> FfiError {
        FfiError::new(PHYSIINTER_NULL_ARGUMENT, format!("argument `{name}` is NULL"))
    }

    /// `PHYSIINTER_INVALID_ARGUMENT` with a message.
    pub fn invalid(message: impl Into<String>) -> FfiError {
        FfiError::new(PHYSIINTER_INVALID_ARGUMENT, message)
    }

    /// `PHYSIINTER_BUFFER_TOO_SMALL` for buffer `name` that holds `got` elements but needs `needed`.
    pub fn buffer_too_small(name: &str, needed: usize, got: usize) -> FfiError {
        FfiError::new(
            PHYSIINTER_BUFFER_TOO_SMALL,
            format!("buffer `{name}` holds {got} elements but {needed} are needed; nothing was written"),
        )
    }

    /// `PHYSIINTER_INVALID_HANDLE` for handle argument `name` of C type `type_name`.
    pub fn invalid_handle(name: &str, type_name: &str) -> FfiError {
        FfiError::new(
            PHYSIINTER_INVALID_HANDLE,
            format!("argument `{name}` is not a live `{type_name}` handle"),
        )
    }
}

impl From<crate::Error> for FfiError {
    fn from(e: crate::Error) -> FfiError {
        FfiError { status: physiinter_status::from_error(&e), message: e.to_string() }
    }
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_string()
    }
}

/// The boundary helper for status-returning exports: runs `f`, catches any panic, and turns
/// the outcome into a status. On error the message (prefixed with `name`, the exported
/// function's name) becomes this thread's last error text; on success the text is untouched.
/// Never unwinds into the caller and never aborts.
pub fn guard<F>(name: &'static str, f: F) -> physiinter_status
where
    F: FnOnce() -> FfiResult<()>,
{
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => PHYSIINTER_OK,
        Ok(Err(e)) => {
            set_last_error(format!("{name}: {}", e.message));
            e.status
        }
        Err(payload) => {
            let text = panic_text(payload.as_ref());
            // Dropping the payload could itself panic; keep it from unwinding further.
            let _ = catch_unwind(AssertUnwindSafe(move || drop(payload)));
            set_last_error(format!("{name}: internal panic: {text}"));
            PHYSIINTER_PANIC
        }
    }
}

/// Like [`guard`] but the closure's status is returned without touching the last error text
/// (for the functions that read that text or describe statuses).
pub(crate) fn guard_quiet<F>(f: F) -> physiinter_status
where
    F: FnOnce() -> FfiResult<()>,
{
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => PHYSIINTER_OK,
        Ok(Err(e)) => e.status,
        Err(payload) => {
            let _ = catch_unwind(AssertUnwindSafe(move || drop(payload)));
            PHYSIINTER_PANIC
        }
    }
}

/// The boundary helper for exports that return a plain value instead of a status (version
/// queries, `*_free`): runs `f`, and returns `on_panic` if it panics (recording the panic as
/// the last error text).
pub fn guard_value<T, F>(name: &'static str, on_panic: T, f: F) -> T
where
    F: FnOnce() -> T,
{
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => v,
        Err(payload) => {
            let text = panic_text(payload.as_ref());
            let _ = catch_unwind(AssertUnwindSafe(move || drop(payload)));
            set_last_error(format!("{name}: internal panic: {text}"));
            on_panic
        }
    }
}

/// A checked, non-NULL out-parameter. Create it at the start of an export (so a NULL is
/// reported before any work is done) and [`write`](Out::write) it last, after everything that
/// can fail: out-parameters are written only on success.
pub struct Out<T> {
    ptr: *mut T,
}

impl<T> Out<T> {
    /// Check `ptr` (argument `name`) for NULL and misalignment.
    ///
    /// # Safety
    /// `ptr`, if non-NULL, must be valid for a write of one `T`.
    pub unsafe fn new(ptr: *mut T, name: &str) -> FfiResult<Out<T>> {
        if ptr.is_null() {
            return Err(FfiError::null(name));
        }
        if !ptr.is_aligned() {
            return Err(FfiError::invalid(format!("argument `{name}` is misaligned")));
        }
        Ok(Out { ptr })
    }

    /// Like [`Out::new`] but NULL means "the caller does not want this value".
    ///
    /// # Safety
    /// As for [`Out::new`].
    pub unsafe fn optional(ptr: *mut T, name: &str) -> FfiResult<Option<Out<T>>> {
        if ptr.is_null() {
            Ok(None)
        } else {
            unsafe { Out::new(ptr, name) }.map(Some)
        }
    }

    /// Write the value (consumes the out-parameter: each is written once).
    pub fn write(self, value: T) {
        // SAFETY: non-NULL and aligned (checked in `new`), valid for writes (caller contract);
        // `write` does not read or drop the old, possibly uninitialised, value.
        unsafe { self.ptr.write(value) }
    }
}

fn check_slice<T>(ptr: *const T, len: usize, name: &str) -> FfiResult<()> {
    if ptr.is_null() {
        return Err(FfiError::null(name));
    }
    if !ptr.is_aligned() {
        return Err(FfiError::invalid(format!("buffer `{name}` is misaligned")));
    }
    if len.checked_mul(std::mem::size_of::<T>()).is_none_or(|b| b > isize::MAX as usize) {
        return Err(FfiError::invalid(format!("length {len} of `{name}` is too large")));
    }
    Ok(())
}

/// A read-only slice from a C pointer and element count. `ptr` may be NULL only if `len == 0`.
///
/// # Safety
/// If `len > 0`, `ptr` must point to `len` initialised `T` that stay valid and unmodified for `'a`.
pub unsafe fn slice_in<'a, T>(ptr: *const T, len: usize, name: &str) -> FfiResult<&'a [T]> {
    if len == 0 {
        return Ok(&[]);
    }
    check_slice(ptr, len, name)?;
    // SAFETY: checked non-NULL, aligned, size fits isize; validity is the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// A caller-owned output buffer from a C pointer and element count. `ptr` may be NULL only if
/// `len == 0`. Check the needed length with [`BufOut::check_len`] before writing anything.
pub struct BufOut<'a, T> {
    buf: &'a mut [T],
    name: &'a str,
}

impl<'a, T: Copy> BufOut<'a, T> {
    /// Check and wrap (`ptr`, `len`) of argument `name`.
    ///
    /// # Safety
    /// If `len > 0`, `ptr` must be valid for writes of `len` `T` for `'a` and not aliased.
    /// (The contents may be uninitialised only for types where any bit pattern is valid.)
    pub unsafe fn new(ptr: *mut T, len: usize, name: &'a str) -> FfiResult<BufOut<'a, T>> {
        if len == 0 {
            return Ok(BufOut { buf: &mut [], name });
        }
        check_slice(ptr as *const T, len, name)?;
        // SAFETY: checked non-NULL, aligned, size fits isize; validity is the caller's contract.
        Ok(BufOut { buf: unsafe { std::slice::from_raw_parts_mut(ptr, len) }, name })
    }

    /// `PHYSIINTER_BUFFER_TOO_SMALL` unless the buffer holds at least `needed` elements.
    pub fn check_len(&self, needed: usize) -> FfiResult<()> {
        if self.buf.len() < needed {
            Err(FfiError::buffer_too_small(self.name, needed, self.buf.len()))
        } else {
            Ok(())
        }
    }

    /// The buffer (write into it only after [`check_len`](BufOut::check_len) and every other
    /// fallible step succeeded).
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        self.buf
    }

    /// Whether this is a size query (`ptr == NULL && len == 0`, or any zero-length buffer).
    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }
}

/// Copy `data` out under the library's copy-out convention `(buf, len, out_written)`:
/// - `buf == NULL && len == 0` is a size query: writes `data.len()` to `*out_written`, returns OK;
/// - otherwise `len` must be at least `data.len()` (else `PHYSIINTER_BUFFER_TOO_SMALL`, nothing
///   written); the data is copied and `*out_written = data.len()`.
///
/// `fill` writes the `needed` elements into the slice it is given (it may not fail).
///
/// # Safety
/// As for [`BufOut::new`] and [`Out::new`].
pub unsafe fn copy_out_with<T: Copy>(
    needed: usize,
    buf: *mut T,
    len: usize,
    out_written: *mut usize,
    name: &str,
    fill: impl FnOnce(&mut [T]),
) -> FfiResult<()> {
    let written = unsafe { Out::new(out_written, "out_written") }?;
    if buf.is_null() && len == 0 {
        written.write(needed);
        return Ok(());
    }
    let mut out = unsafe { BufOut::new(buf, len, name) }?;
    out.check_len(needed)?;
    fill(&mut out.as_mut_slice()[..needed]);
    written.write(needed);
    Ok(())
}

/// Copy a string out as NUL-terminated text under the copy-out convention (see
/// [`copy_out_with`]): the needed length is `s.len() + 1` bytes including the NUL, and
/// `*out_written` receives the string length **without** the NUL.
///
/// # Safety
/// As for [`copy_out_with`].
pub unsafe fn copy_str_out(
    s: &str,
    buf: *mut c_char,
    len: usize,
    out_written: *mut usize,
) -> FfiResult<()> {
    let written = unsafe { Out::new(out_written, "out_written") }?;
    if buf.is_null() && len == 0 {
        written.write(s.len());
        return Ok(());
    }
    let mut out = unsafe { BufOut::new(buf as *mut u8, len, "buf") }?;
    out.check_len(s.len() + 1)?;
    let dst = out.as_mut_slice();
    dst[..s.len()].copy_from_slice(s.as_bytes());
    dst[s.len()] = 0;
    written.write(s.len());
    Ok(())
}

/// Longest string argument accepted (bytes): guards against unterminated strings being read
/// far beyond their buffer being mistaken for valid input.
pub const MAX_STRING_BYTES: usize = 1 << 20;

/// A borrowed NUL-terminated C string as `&str` (must be UTF-8).
///
/// # Safety
/// `ptr`, if non-NULL, must point to a NUL-terminated string valid for `'a`.
pub unsafe fn str_in<'a>(ptr: *const c_char, name: &str) -> FfiResult<&'a str> {
    if ptr.is_null() {
        return Err(FfiError::null(name));
    }
    // SAFETY: non-NULL and NUL-terminated (caller contract).
    let bytes = unsafe { CStr::from_ptr(ptr) }.to_bytes();
    if bytes.len() > MAX_STRING_BYTES {
        return Err(FfiError::new(
            PHYSIINTER_INVALID_UTF8,
            format!("string `{name}` is longer than {MAX_STRING_BYTES} bytes"),
        ));
    }
    std::str::from_utf8(bytes).map_err(|e| {
        FfiError::new(PHYSIINTER_INVALID_UTF8, format!("string `{name}` is not valid UTF-8: {e}"))
    })
}

/// A borrowed NUL-terminated file path. On Unix any bytes are accepted; elsewhere it must be
/// UTF-8. Empty paths are rejected.
///
/// # Safety
/// As for [`str_in`].
pub unsafe fn path_in<'a>(ptr: *const c_char, name: &str) -> FfiResult<&'a Path> {
    #[cfg(unix)]
    let path = {
        use std::os::unix::ffi::OsStrExt;
        if ptr.is_null() {
            return Err(FfiError::null(name));
        }
        // SAFETY: non-NULL and NUL-terminated (caller contract).
        let bytes = unsafe { CStr::from_ptr(ptr) }.to_bytes();
        Path::new(std::ffi::OsStr::from_bytes(bytes))
    };
    #[cfg(not(unix))]
    let path = Path::new(unsafe { str_in(ptr, name) }?);
    if path.as_os_str().is_empty() {
        return Err(FfiError::invalid(format!("path `{name}` is empty")));
    }
    Ok(path)
}

/// An array of `n` file paths (`const char* const* paths, size_t n`); every entry must be
/// non-NULL. `n == 0` is an error (`what` says what the paths are for).
///
/// # Safety
/// `ptr` must point to `n` valid NUL-terminated strings (see [`path_in`]).
pub unsafe fn paths_in<'a>(
    ptr: *const *const c_char,
    n: usize,
    name: &str,
) -> FfiResult<Vec<&'a Path>> {
    if ptr.is_null() {
        return Err(FfiError::null(name));
    }
    if n == 0 {
        return Err(FfiError::invalid(format!("`{name}` must hold at least one path")));
    }
    let ptrs = unsafe { slice_in(ptr, n, name) }?;
    ptrs.iter()
        .enumerate()
        .map(|(i, &p)| unsafe { path_in(p, &format!("{name}[{i}]")) })
        .collect()
}

/// Read a versioned options struct (first field `uint32_t struct_size`) into a copy of `T`.
///
/// - `ptr == NULL` → `T::default()` (the library defaults);
/// - `struct_size < 4` or `> 65536` → `PHYSIINTER_INVALID_STRUCT_SIZE`;
/// - an older, smaller struct → its fields are read and the rest keep their defaults;
/// - a newer, larger struct → the fields this library knows are read, the rest ignored.
///
/// # Safety
/// If non-NULL, `ptr` must be valid for reads of `struct_size` bytes; `T` must be `#[repr(C)]`
/// plain data whose first field is the `u32` size and for which any bit pattern is valid.
pub unsafe fn options_in<T: Copy + Default>(ptr: *const T, name: &str) -> FfiResult<T> {
    if ptr.is_null() {
        return Ok(T::default());
    }
    if !ptr.is_aligned() {
        return Err(FfiError::invalid(format!("argument `{name}` is misaligned")));
    }
    // SAFETY: non-NULL, aligned; the first 4 bytes are the size field (caller contract).
    let size = unsafe { (ptr as *const u32).read() } as usize;
    if !(4..=65536).contains(&size) {
        return Err(FfiError::new(
            PHYSIINTER_INVALID_STRUCT_SIZE,
            format!("`{name}->struct_size` is {size}; set it to sizeof the struct (use the *_default function)"),
        ));
    }
    // A smaller (older) struct always ends on a multiple of its alignment; a size that does not
    // would cut a field in two — for a pointer field, half the caller's pointer and half the
    // default's, i.e. a wild pointer.
    if size < std::mem::size_of::<T>() && size % std::mem::align_of::<T>() != 0 {
        return Err(FfiError::new(
            PHYSIINTER_INVALID_STRUCT_SIZE,
            format!("`{name}->struct_size` is {size}, which ends inside a field; set it to sizeof the struct"),
        ));
    }
    let mut value = T::default();
    let n = size.min(std::mem::size_of::<T>());
    // SAFETY: `ptr` is valid for `size >= n` bytes (caller contract); `value` for
    // size_of::<T>() >= n bytes; any bit pattern is valid for `T` (caller contract).
    unsafe {
        std::ptr::copy_nonoverlapping(ptr as *const u8, &mut value as *mut T as *mut u8, n);
    }
    Ok(value)
}

/// Check a caller's size-versioned output struct before any work: `out` non-NULL and aligned,
/// its first field (`u32 struct_size`) in 8..=65536. Returns that size. `type_name` names the
/// struct in the message.
///
/// # Safety
/// If non-NULL and aligned, `out` must be valid for reads of 4 bytes.
pub unsafe fn sized_out_size<T>(out: *mut T, type_name: &str) -> FfiResult<usize> {
    if out.is_null() {
        return Err(FfiError::null("out"));
    }
    if !out.is_aligned() {
        return Err(FfiError::invalid("argument `out` is misaligned"));
    }
    // SAFETY: non-NULL and aligned (checked); the first field is the caller's size.
    let size = unsafe { (out as *const u32).read() } as usize;
    if !(8..=65536).contains(&size) {
        return Err(FfiError::new(
            PHYSIINTER_INVALID_STRUCT_SIZE,
            format!("`out->struct_size` is {size}; set it to sizeof({type_name})"),
        ));
    }
    Ok(size)
}

/// Write `value` into the caller's size-versioned struct of `size` bytes (checked by
/// [`sized_out_size`]): its first `min(size, sizeof(T))` bytes, with the size field set to that
/// count by `set_size`. Call it last, after everything that can fail.
///
/// # Safety
/// `out` must be valid for writes of `size` bytes; `T` must be `#[repr(C)]` plain data.
pub unsafe fn sized_out_write<T: Copy>(out: *mut T, mut value: T, size: usize, set_size: impl FnOnce(&mut T, u32)) {
    let n = size.min(std::mem::size_of::<T>());
    set_size(&mut value, n as u32);
    // SAFETY: the caller's struct is valid for `size >= n` bytes; `value` is plain data of
    // size_of::<T>() >= n bytes.
    unsafe {
        std::ptr::copy_nonoverlapping(&value as *const T as *const u8, out as *mut u8, n);
    }
}
