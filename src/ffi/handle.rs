//! Opaque C handles: which Rust type each C handle stands for and how it is owned — `Box`
//! (owned, mutable, one call at a time) or `Arc` (shared, read-only, thread-safe) — with checked
//! pointer → reference conversions. Using a handle the wrong way (freeing an `Arc` handle as a
//! `Box`, mutating a shared handle) does not compile.
//!
//! Declaring a handle type (in the area's `src/ffi/<area>.rs`):
//!
//! ```ignore
//! /// A physical world (owned: one thread at a time).
//! pub struct physiinter_world { _private: [u8; 0] }   // opaque to C
//! impl Castable for physiinter_world {
//!     type Ownership = OwnershipBox;                    // or OwnershipArc
//!     type RustType = crate::tracker::World;
//!     const NAME: &'static str = "physiinter_world";
//!     const TAG: u64 = handle_tag(b"world");            // unique per handle type
//! }
//! ```
//!
//! then `physiinter_world::new_box(value)` → `*mut physiinter_world`, `physiinter_world::box_mut(ptr,
//! "world")?` → `BoxGuard` (derefs to `&mut World`), `physiinter_world::box_ref(ptr, ...)`,
//! `physiinter_world::free_box(ptr)`; for Arc types `new_arc`, `arc_ref`, `arc_clone`, `free_arc`.
//!
//! Every handle carries a type tag checked on each use, so a pointer of the wrong handle type,
//! or to memory that is not a handle, gives `PHYSIINTER_INVALID_HANDLE` (best effort: a freed
//! handle is undefined behaviour in C and cannot be detected reliably). Owned (`Box`) handles
//! also carry an in-use flag: a second call on the same owned handle while one is running gets
//! `PHYSIINTER_HANDLE_BUSY` instead of a data race.
//!
//! ```
//! use physiinter::ffi::handle::*;
//! pub struct shared_thing { _p: [u8; 0] }
//! impl Castable for shared_thing {
//!     type Ownership = OwnershipArc;
//!     type RustType = u32;
//!     const NAME: &'static str = "shared_thing";
//!     const TAG: u64 = handle_tag(b"doc");
//! }
//! let h = shared_thing::new_arc(7);
//! assert_eq!(unsafe { *shared_thing::arc_ref(h, "h").unwrap() }, 7);
//! unsafe { shared_thing::free_arc(h) }; // the right way compiles ...
//! ```
//!
//! ```compile_fail
//! use physiinter::ffi::handle::*;
//! pub struct shared_thing { _p: [u8; 0] }
//! impl Castable for shared_thing {
//!     type Ownership = OwnershipArc;
//!     type RustType = u32;
//!     const NAME: &'static str = "shared_thing";
//!     const TAG: u64 = handle_tag(b"doc");
//! }
//! let h = shared_thing::new_arc(7);
//! unsafe { shared_thing::free_box(h as *mut shared_thing) }; // ... freeing it as a Box does not
//! ```

use std::ops::{Deref, DerefMut};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use super::boundary::{FfiError, FfiResult};
use super::status::PHYSIINTER_HANDLE_BUSY;

/// Marker: the handle is a `Box` — owned by the C caller, mutable, used by one call at a time.
pub struct OwnershipBox;
/// Marker: the handle is an `Arc` — shared, read-only, safe to use from several threads.
pub struct OwnershipArc;

/// A C handle type: the opaque type C sees, the Rust type behind it, and its ownership.
pub trait Castable {
    /// [`OwnershipBox`] or [`OwnershipArc`].
    type Ownership;
    /// The Rust value the handle points to.
    type RustType;
    /// The C type name (for error messages).
    const NAME: &'static str;
    /// A tag unique to this handle type (use [`handle_tag`]).
    const TAG: u64;
}

/// A handle tag from a short name: `"PHYI"` in the high bytes, up to 4 name bytes below.
pub const fn handle_tag(name: &[u8]) -> u64 {
    let mut tag: u64 = 0x5048_5949 << 32; // "PHYI"
    let mut i = 0;
    while i < name.len() && i < 4 {
        tag |= (name[i] as u64) << (8 * (3 - i));
        i += 1;
    }
    tag
}

const DEAD_TAG: u64 = 0xDEAD_DEAD_DEAD_DEAD;

/// What a handle pointer really points to: the tag, the in-use flag (Box handles) and the value.
#[repr(C)]
pub struct Tagged<T> {
    tag: AtomicU64,
    busy: AtomicBool,
    value: T,
}

impl<T> Tagged<T> {
    fn new(tag: u64, value: T) -> Tagged<T> {
        Tagged { tag: AtomicU64::new(tag), busy: AtomicBool::new(false), value }
    }
}

/// Check that `ptr` is a live handle of type `C` (non-NULL, aligned, right tag).
///
/// # Safety
/// `ptr`, if non-NULL and aligned, must be readable for at least 8 bytes.
unsafe fn check<'a, C: Castable>(
    ptr: *const C,
    name: &str,
) -> FfiResult<&'a Tagged<C::RustType>> {
    if ptr.is_null() {
        return Err(FfiError::null(name));
    }
    let p = ptr as *const Tagged<C::RustType>;
    if !p.is_aligned() {
        return Err(FfiError::invalid_handle(name, C::NAME));
    }
    // SAFETY: readable (caller contract); the tag is the first field (repr(C)), read atomically.
    let tag = unsafe { (*(p as *const AtomicU64)).load(Ordering::Acquire) };
    if tag != C::TAG {
        return Err(FfiError::invalid_handle(name, C::NAME));
    }
    // SAFETY: the tag says this is a live `Tagged<C::RustType>` created by this module.
    Ok(unsafe { &*p })
}

/// Exclusive access to an owned handle's value; releases the in-use flag when dropped
/// (also when the call panics).
pub struct BoxGuard<'a, T> {
    cell: &'a Tagged<T>,
    value: *mut T,
}

impl<T> Deref for BoxGuard<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        // SAFETY: the in-use flag gives this guard exclusive access.
        unsafe { &*self.value }
    }
}

impl<T> DerefMut for BoxGuard<'_, T> {
    fn deref_mut(&mut self) -> &mut T {
        // SAFETY: the in-use flag gives this guard exclusive access.
        unsafe { &mut *self.value }
    }
}

impl<T> Drop for BoxGuard<'_, T> {
    fn drop(&mut self) {
        self.cell.busy.store(false, Ordering::Release);
    }
}

/// Conversions for `Box`-owned handles (owned by the caller, mutable, one call at a time).
pub trait BoxCastPtr: Castable<Ownership = OwnershipBox> + Sized {
    /// Move `value` into a new handle (give it to C through an out-parameter).
    fn new_box(value: Self::RustType) -> *mut Self {
        Box::into_raw(Box::new(Tagged::new(Self::TAG, value))) as *mut Self
    }

    /// Exclusive, mutable access to the value behind `ptr` (argument `name`).
    ///
    /// # Safety
    /// `ptr` must be NULL, or a handle from [`new_box`](BoxCastPtr::new_box) not yet freed,
    /// or at least 8 readable bytes (then rejected by the tag check).
    unsafe fn box_mut<'a>(ptr: *mut Self, name: &str) -> FfiResult<BoxGuard<'a, Self::RustType>> {
        let cell = unsafe { check::<Self>(ptr, name) }?;
        if cell.busy.compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed).is_err() {
            return Err(FfiError::new(
                PHYSIINTER_HANDLE_BUSY,
                format!("`{name}` ({}) is in use by another call", Self::NAME),
            ));
        }
        let value = std::ptr::addr_of!(cell.value) as *mut Self::RustType;
        Ok(BoxGuard { cell, value })
    }

    /// Read access to an owned handle (takes the same in-use flag: owned handles are used by
    /// one call at a time, reads included).
    ///
    /// # Safety
    /// As for [`box_mut`](BoxCastPtr::box_mut).
    unsafe fn box_ref<'a>(
        ptr: *const Self,
        name: &str,
    ) -> FfiResult<BoxGuard<'a, Self::RustType>> {
        unsafe { Self::box_mut(ptr as *mut Self, name) }
    }

    /// Free a handle made by [`new_box`](BoxCastPtr::new_box). NULL is a no-op; a pointer that
    /// is not a live handle of this type (or a handle in use) is left alone.
    ///
    /// # Safety
    /// As for [`box_mut`](BoxCastPtr::box_mut); after this call `ptr` is dangling.
    unsafe fn free_box(ptr: *mut Self) {
        let Ok(cell) = (unsafe { check::<Self>(ptr, "handle") }) else { return };
        if cell.busy.compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed).is_err() {
            return;
        }
        cell.tag.store(DEAD_TAG, Ordering::Release);
        // SAFETY: a live handle made by `new_box`; nobody else is using it.
        drop(unsafe { Box::from_raw(ptr as *mut Tagged<Self::RustType>) });
    }
}

impl<C: Castable<Ownership = OwnershipBox>> BoxCastPtr for C {}

/// Conversions for `Arc`-shared handles (read-only, usable from several threads at once).
pub trait ArcCastPtr: Castable<Ownership = OwnershipArc> + Sized
where
    Self::RustType: Send + Sync,
{
    /// Move `value` into a new shared handle (reference count 1).
    fn new_arc(value: Self::RustType) -> *const Self {
        Arc::into_raw(Arc::new(Tagged::new(Self::TAG, value))) as *const Self
    }

    /// Shared access to the value behind `ptr` (argument `name`).
    ///
    /// # Safety
    /// `ptr` must be NULL, a live handle from [`new_arc`](ArcCastPtr::new_arc) that outlives
    /// `'a`, or at least 8 readable bytes (then rejected by the tag check).
    unsafe fn arc_ref<'a>(ptr: *const Self, name: &str) -> FfiResult<&'a Self::RustType> {
        Ok(&unsafe { check::<Self>(ptr, name) }?.value)
    }

    /// A new owning reference to the shared value (for a handle that keeps it alive, e.g. a
    /// world that keeps its model). The caller's handle stays valid.
    ///
    /// # Safety
    /// As for [`arc_ref`](ArcCastPtr::arc_ref).
    unsafe fn arc_clone(ptr: *const Self, name: &str) -> FfiResult<Arc<Tagged<Self::RustType>>> {
        unsafe { check::<Self>(ptr, name) }?;
        let p = ptr as *const Tagged<Self::RustType>;
        // SAFETY: a live handle made by `new_arc` (tag checked).
        unsafe {
            Arc::increment_strong_count(p);
            Ok(Arc::from_raw(p))
        }
    }

    /// Release the caller's reference. NULL is a no-op; a pointer that is not a live handle of
    /// this type is left alone. The value is dropped when the last reference goes.
    ///
    /// # Safety
    /// As for [`arc_ref`](ArcCastPtr::arc_ref); after this call the caller's `ptr` is dangling.
    unsafe fn free_arc(ptr: *const Self) {
        let Ok(cell) = (unsafe { check::<Self>(ptr, "handle") }) else { return };
        let p = ptr as *const Tagged<Self::RustType>;
        // SAFETY: a live handle from `new_arc`.
        let arc = unsafe { Arc::from_raw(p) };
        if Arc::strong_count(&arc) == 1 {
            cell.tag.store(DEAD_TAG, Ordering::Release);
        }
        drop(arc);
    }
}

impl<C: Castable<Ownership = OwnershipArc>> ArcCastPtr for C where C::RustType: Send + Sync {}

impl<T> Deref for Tagged<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ffi::status::*;

    struct test_owned {
        _p: [u8; 0],
    }
    impl Castable for test_owned {
        type Ownership = OwnershipBox;
        type RustType = Vec<u32>;
        const NAME: &'static str = "test_owned";
        const TAG: u64 = handle_tag(b"town");
    }
    struct test_shared {
        _p: [u8; 0],
    }
    impl Castable for test_shared {
        type Ownership = OwnershipArc;
        type RustType = String;
        const NAME: &'static str = "test_shared";
        const TAG: u64 = handle_tag(b"tsha");
    }

    #[test]
    fn box_handles_are_exclusive_and_typed() {
        let h = test_owned::new_box(vec![1, 2]);
        unsafe {
            {
                let mut g = test_owned::box_mut(h, "h").unwrap();
                g.push(3);
                let second = test_owned::box_mut(h, "h");
                assert_eq!(second.err().unwrap().status, PHYSIINTER_HANDLE_BUSY);
            }
            assert_eq!(*test_owned::box_ref(h, "h").unwrap(), vec![1, 2, 3]);
            // The same memory seen as another handle type is rejected.
            let wrong = test_shared::arc_ref(h as *const test_shared, "h");
            assert_eq!(wrong.err().unwrap().status, PHYSIINTER_INVALID_HANDLE);
            assert_eq!(
                test_owned::box_mut(std::ptr::null_mut(), "h").err().unwrap().status,
                PHYSIINTER_NULL_ARGUMENT
            );
            let junk = [0u64; 4];
            let e = test_owned::box_mut(junk.as_ptr() as *mut test_owned, "h").err().unwrap();
            assert_eq!(e.status, PHYSIINTER_INVALID_HANDLE);
            test_owned::free_box(junk.as_ptr() as *mut test_owned); // ignored
            test_owned::free_box(std::ptr::null_mut());
            test_owned::free_box(h);
        }
    }

    #[test]
    fn arc_handles_share_and_count() {
        let h = test_shared::new_arc("hello".to_string());
        unsafe {
            let extra = test_shared::arc_clone(h, "h").unwrap();
            test_shared::free_arc(h);
            assert_eq!(extra.as_str(), "hello");
            drop(extra);
            let h2 = test_shared::new_arc("x".into());
            std::thread::scope(|s| {
                let p = h2 as usize;
                for _ in 0..4 {
                    s.spawn(move || {
                        let r = test_shared::arc_ref(p as *const test_shared, "h").unwrap();
                        assert_eq!(r, "x");
                    });
                }
            });
            test_shared::free_arc(h2);
            test_shared::free_arc(std::ptr::null());
        }
    }
}
