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
    if ends_inside_field::<T>(size) {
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

/// Whether `size` bytes, fewer than `size_of::<T>()`, would end inside a field of `T`.
///
/// A smaller (older) version of a struct always ends on a multiple of its alignment (C pads it
/// so); a size that does not would cut a field in two — for a pointer field, half the caller's
/// pointer and half the default's, i.e. a wild pointer. (The check is only as fine as the
/// alignment: fields are never added that raise a struct's alignment, so an older version has
/// the alignment of the current one.)
fn ends_inside_field<T>(size: usize) -> bool {
    size < std::mem::size_of::<T>() && size % std::mem::align_of::<T>() != 0
}

/// Write the library's defaults (`T::default()`) into a caller's size-versioned struct that
/// holds `size` bytes — the writer counterpart of [`options_in`], behind every
/// `physiinter_<x>_default_sized(out, size)`:
///
/// - `out == NULL` → `PHYSIINTER_NULL_ARGUMENT`; `out` misaligned for `T` →
///   `PHYSIINTER_INVALID_ARGUMENT`;
/// - `size < 4`, or a size smaller than `T` that ends inside a field (not a multiple of `T`'s
///   alignment, the rule [`options_in`] applies when it reads the struct) →
///   `PHYSIINTER_INVALID_STRUCT_SIZE`;
/// - otherwise the first `n = min(size, size_of::<T>())` bytes of the defaults are written,
///   with the size field set to `n` by `set_size`: an older caller's smaller struct gets the
///   fields it knows and no byte past them; a newer caller's larger one gets this library's
///   struct, `struct_size == size_of::<T>()`, and its extra bytes are left untouched.
///
/// On error nothing is written. `type_name` (the C struct name) goes into the messages.
///
/// # Safety
/// If non-NULL, `out` must be valid for writes of `size` bytes; `T` must be `#[repr(C)]` plain
/// data without implicit padding whose first field is the `u32` size.
pub unsafe fn defaults_out<T: Copy + Default>(
    out: *mut T,
    size: usize,
    type_name: &str,
    set_size: impl FnOnce(&mut T, u32),
) -> FfiResult<()> {
    if out.is_null() {
        return Err(FfiError::null("out"));
    }
    if !out.is_aligned() {
        return Err(FfiError::invalid(format!(
            "argument `out` is misaligned for {type_name} (alignment {})",
            std::mem::align_of::<T>()
        )));
    }
    if size < 4 {
        return Err(FfiError::new(
            PHYSIINTER_INVALID_STRUCT_SIZE,
            format!("`size` is {size}, less than the 4-byte `struct_size` field; pass sizeof({type_name}); nothing was written"),
        ));
    }
    if ends_inside_field::<T>(size) {
        return Err(FfiError::new(
            PHYSIINTER_INVALID_STRUCT_SIZE,
            format!(
                "`size` is {size}, which is no version's size of {type_name}: smaller than this library's {} bytes and not a multiple of the struct's alignment {}, it ends inside a field or padding; pass sizeof({type_name}); nothing was written",
                std::mem::size_of::<T>(),
                std::mem::align_of::<T>()
            ),
        ));
    }
    // SAFETY: non-NULL and aligned (checked); valid for `size` bytes (caller contract), of
    // which `sized_out_write` writes min(size, size_of::<T>()).
    unsafe { sized_out_write(out, T::default(), size, set_size) };
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A size-versioned struct shaped like the C ones: 8-byte alignment (a pointer-sized
    /// field), no implicit padding.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, PartialEq)]
    struct Probe {
        struct_size: u32,
        a: u32,
        p: u64,
        b: f32,
        c: u8,
        reserved: [u8; 3],
    }

    impl Default for Probe {
        fn default() -> Self {
            Probe { struct_size: 24, a: 7, p: 0x0102_0304_0506_0708, b: 2.5, c: 1, reserved: [0; 3] }
        }
    }

    const GUARD: u8 = 0xAB;

    /// An 8-aligned buffer of 64 guard bytes, `defaults_out` into it with `size`, the result.
    fn run(size: usize) -> (FfiResult<()>, [u8; 64]) {
        #[repr(C, align(8))]
        struct Buf([u8; 64]);
        let mut buf = Buf([GUARD; 64]);
        let r = unsafe { defaults_out(buf.0.as_mut_ptr() as *mut Probe, size, "probe", |v, n| v.struct_size = n) };
        (r, buf.0)
    }

    fn default_bytes() -> [u8; 24] {
        let d = Probe::default();
        let mut b = [0u8; 24];
        unsafe { std::ptr::copy_nonoverlapping(&d as *const Probe as *const u8, b.as_mut_ptr(), 24) };
        b
    }

    #[test]
    fn an_older_smaller_struct_gets_exactly_its_bytes_and_its_size() {
        let d = default_bytes();
        for n in [8usize, 16, 24] {
            let (r, buf) = run(n);
            r.unwrap();
            assert_eq!(u32::from_ne_bytes(buf[..4].try_into().unwrap()) as usize, n);
            assert_eq!(buf[4..n], d[4..n], "size {n}: the default fields");
            assert!(buf[n..].iter().all(|&b| b == GUARD), "size {n}: a byte past the struct was written");
        }
    }

    #[test]
    fn a_newer_larger_struct_gets_the_library_struct_and_the_library_size() {
        let (r, buf) = run(40);
        r.unwrap();
        assert_eq!(u32::from_ne_bytes(buf[..4].try_into().unwrap()), 24);
        assert_eq!(buf[4..24], default_bytes()[4..]);
        assert!(buf[24..].iter().all(|&b| b == GUARD));
    }

    #[test]
    fn bad_sizes_are_refused_and_write_nothing() {
        // 0..3: shorter than the size field; 12, 20: inside `p` / not a multiple of 8; 4 too.
        for n in [0usize, 1, 3, 4, 12, 20, 23] {
            let (r, buf) = run(n);
            let e = r.unwrap_err();
            assert_eq!(e.status, PHYSIINTER_INVALID_STRUCT_SIZE, "size {n}");
            assert!(e.message.contains(&format!("`size` is {n}")) && e.message.contains("probe"), "{}", e.message);
            assert!(buf.iter().all(|&b| b == GUARD), "size {n}: written although refused");
        }
    }

    #[test]
    fn null_and_misaligned_out_are_refused() {
        let e = unsafe { defaults_out::<Probe>(std::ptr::null_mut(), 24, "probe", |v, n| v.struct_size = n) }
            .unwrap_err();
        assert_eq!(e.status, PHYSIINTER_NULL_ARGUMENT);
        #[repr(C, align(8))]
        struct Buf([u8; 64]);
        let mut buf = Buf([GUARD; 64]);
        let p = unsafe { buf.0.as_mut_ptr().add(4) } as *mut Probe;
        let e = unsafe { defaults_out(p, 24, "probe", |v, n| v.struct_size = n) }.unwrap_err();
        assert_eq!(e.status, PHYSIINTER_INVALID_ARGUMENT);
        assert!(e.message.contains("misaligned"), "{}", e.message);
        assert!(buf.0.iter().all(|&b| b == GUARD));
    }

    #[test]
    fn what_it_writes_is_read_back_by_options_in_with_defaults_for_the_rest() {
        // An older caller's 16-byte struct: the reader must take its fields and the defaults
        // for the others, not the bytes (here: guard garbage) that follow it in memory.
        #[repr(C, align(8))]
        struct Buf([u8; 64]);
        let mut buf = Buf([GUARD; 64]);
        let p = buf.0.as_mut_ptr() as *mut Probe;
        unsafe { defaults_out(p, 16, "probe", |v, n| v.struct_size = n) }.unwrap();
        buf.0[4..8].copy_from_slice(&9u32.to_ne_bytes()); // the caller changes a field it knows
        let read = unsafe { options_in(p as *const Probe, "probe") }.unwrap();
        assert_eq!(read, Probe { struct_size: 16, a: 9, ..Probe::default() });
        // ... and a size options_in refuses is one defaults_out refuses too (same rule).
        for n in [0usize, 3, 12, 20] {
            buf.0[..4].copy_from_slice(&(n as u32).to_ne_bytes());
            assert!(unsafe { options_in(p as *const Probe, "probe") }.is_err());
            assert!(run(n).0.is_err());
        }
    }
}
