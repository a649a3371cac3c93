//! The metrics exports: a clip handle's physical metrics into a caller-provided, growable
//! struct (`physiinter_metrics`), and the tracking error between two clips. Conversion only; the
//! work is done by `crate::metrics`.

use super::boundary::{guard, sized_out_size, sized_out_write, Out};
use super::clip::physiinter_clip;
use super::handle::ArcCastPtr;
use super::status::physiinter_status;
use crate::metrics::{compute, tracking_error_mm, ClipMetrics};

/// Physical metrics of a clip (DESIGN.md §5), filled by `physiinter_clip_metrics`.
///
/// Set `struct_size = sizeof(physiinter_metrics)` before the call; the library fills the fields
/// that fit in `struct_size` bytes (so an older caller with a smaller struct still works, and a
/// newer one keeps its extra fields untouched) and stores the number of bytes it filled back in
/// `struct_size`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct physiinter_metrics {
    /// In: `sizeof(physiinter_metrics)` as the caller knows it. Out: the bytes filled.
    pub struct_size: u32,
    /// Number of persons.
    pub persons: u32,
    /// Number of frames.
    pub frames: u32,
    /// Frame rate the rates use, frames per second.
    pub fps: f32,
    /// Mean depth of the lowest body-sphere surface below the ground, millimetres.
    pub penetration_mm: f32,
    /// Mean height of the lowest body-sphere surface above the ground, millimetres.
    pub float_mm: f32,
    /// Penetration + float, millimetres.
    pub foot_contact_mm: f32,
    /// Mean horizontal speed of spheres below the ground in consecutive frames, cm/s.
    pub skate_cm_s: f32,
    /// EDGE's physical foot contact score (×10⁴).
    pub pfc: f32,
    /// Mean sphere–sphere lens volume between persons per frame, cm³; 0 for one person (see
    /// `has_interpenetration`).
    pub interpenetration_cm3: f32,
    /// Mean distance between the stored positions and FK of the rotations, millimetres.
    pub mpjpe_pos_rot_mm: f32,
    /// Mean joint jerk, m/s³.
    pub jerk_m_s3: f32,
    /// 1 when the clip has two or more persons (interpenetration is defined), else 0.
    pub has_interpenetration: u8,
    /// Zero.
    pub reserved: [u8; 3],
}

impl From<&ClipMetrics> for physiinter_metrics {
    fn from(m: &ClipMetrics) -> Self {
        physiinter_metrics {
            struct_size: std::mem::size_of::<physiinter_metrics>() as u32,
            persons: m.persons as u32,
            frames: m.frames as u32,
            fps: m.fps,
            penetration_mm: m.penetration_mm,
            float_mm: m.float_mm,
            foot_contact_mm: m.foot_contact_mm,
            skate_cm_s: m.skate_cm_s,
            pfc: m.pfc,
            interpenetration_cm3: m.interpenetration_cm3.unwrap_or(0.0),
            mpjpe_pos_rot_mm: m.mpjpe_pos_rot_mm,
            jerk_m_s3: m.jerk,
            has_interpenetration: m.interpenetration_cm3.is_some() as u8,
            reserved: [0; 3],
        }
    }
}

/// Compute the physical metrics of `clip` into `*out`. `out->struct_size` must be set (at least
/// 8, at most 65536; normally `sizeof(physiinter_metrics)`), else
/// `PHYSIINTER_INVALID_STRUCT_SIZE`. `*out` is written only on success. Thread-safe; costs about
/// 2 ms for 10 s of two-person motion at 30 fps.
#[no_mangle]
pub unsafe extern "C" fn physiinter_clip_metrics(
    clip: *const physiinter_clip,
    out: *mut physiinter_metrics,
) -> physiinter_status {
    guard("physiinter_clip_metrics", || {
        let clip = unsafe { physiinter_clip::arc_ref(clip, "clip") }?;
        let size = unsafe { sized_out_size(out, "physiinter_metrics") }?;
        let m = compute(clip)?;
        // SAFETY: `out` was checked by `sized_out_size`; the caller's struct holds `size` bytes.
        unsafe { sized_out_write(out, physiinter_metrics::from(&m), size, |v, n| v.struct_size = n) };
        Ok(())
    })
}

/// `sizeof(physiinter_metrics)` as this library defines it, so bindings that cannot include
/// the header (Python ctypes, other FFIs) can check their struct layout at load. Thread-safe.
#[no_mangle]
pub extern "C" fn physiinter_metrics_size() -> usize {
    std::mem::size_of::<physiinter_metrics>()
}

/// Mean distance between corresponding body joints of clips `a` and `b` (same persons and
/// frames, else `PHYSIINTER_INVALID_ARGUMENT`), millimetres, into `*out_mm`. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_clip_tracking_error(
    a: *const physiinter_clip,
    b: *const physiinter_clip,
    out_mm: *mut f32,
) -> physiinter_status {
    guard("physiinter_clip_tracking_error", || {
        let a = unsafe { physiinter_clip::arc_ref(a, "a") }?;
        let b = unsafe { physiinter_clip::arc_ref(b, "b") }?;
        let out = unsafe { Out::new(out_mm, "out_mm") }?;
        let e = tracking_error_mm(a, b)?;
        out.write(e);
        Ok(())
    })
}
