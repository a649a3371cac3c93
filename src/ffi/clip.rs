//! The clip handle (`physiinter_clip`): load and save BVH, read the clip's shape, and copy its
//! joint positions and local rotations into caller buffers. Conversion only; the work is done
//! by `crate::io` and `crate::motion`.

use std::ffi::c_char;

use super::boundary::{
    copy_out_with, defaults_out, guard, guard_value, options_in, path_in, paths_in, FfiError, Out,
};
use super::handle::{handle_tag, ArcCastPtr, Castable, OwnershipArc};
use super::status::physiinter_status;
use crate::io::{load_bvh_clip, save_bvh_clip, ImportOptions};
use crate::skeleton::{Skeleton, NUM_BODY_JOINTS, NUM_JOINTS};
use crate::Clip;

/// A motion clip: persons × frames on the standard 24-joint skeleton.
///
/// Shared and read-only: a `const physiinter_clip*` may be used from several threads at once.
/// Created by `physiinter_clip_load_bvh` (and by other areas' functions that return clips);
/// released with `physiinter_clip_free`.
pub struct physiinter_clip {
    _private: [u8; 0],
}

impl Castable for physiinter_clip {
    type Ownership = OwnershipArc;
    type RustType = Clip;
    const NAME: &'static str = "physiinter_clip";
    const TAG: u64 = handle_tag(b"clip");
}

/// Options for `physiinter_clip_load_bvh`. Initialise with `physiinter_bvh_options_default`
/// (the header's macro, which writes at most `sizeof` of your struct), then change fields;
/// keep `struct_size` as it was set (`sizeof(physiinter_bvh_options)` of your header, or the
/// smaller size of an older library).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct physiinter_bvh_options {
    /// `sizeof(physiinter_bvh_options)`; lets the struct grow in later versions.
    pub struct_size: u32,
    /// Frame rate to assume instead of the files' `Frame Time`, frames per second;
    /// 0 = use the files' own rate (default).
    pub fps_override: f32,
    /// Frame rate to resample the clip to, frames per second; 0 = keep the source rate.
    /// Default 30.
    pub target_fps: f32,
    /// 1 = shift the clip vertically so the feet stand on y = 0 (default), 0 = keep heights.
    pub calibrate_floor: u8,
    /// Must be zero.
    pub reserved: [u8; 3],
}

impl Default for physiinter_bvh_options {
    fn default() -> Self {
        let io = ImportOptions::default();
        physiinter_bvh_options {
            struct_size: std::mem::size_of::<physiinter_bvh_options>() as u32,
            fps_override: io.fps_override.unwrap_or(0.0),
            target_fps: io.target_fps.unwrap_or(0.0),
            calibrate_floor: io.calibrate_floor as u8,
            reserved: [0; 3],
        }
    }
}

impl physiinter_bvh_options {
    fn to_import(self) -> Result<ImportOptions, FfiError> {
        let rate = |v: f32, name: &str| -> Result<Option<f32>, FfiError> {
            if !v.is_finite() || v < 0.0 {
                return Err(FfiError::invalid(format!(
                    "options->{name} must be 0 (unset) or a positive frame rate, got {v}"
                )));
            }
            Ok((v > 0.0).then_some(v))
        };
        if self.calibrate_floor > 1 {
            return Err(FfiError::invalid(format!(
                "options->calibrate_floor must be 0 or 1, got {}",
                self.calibrate_floor
            )));
        }
        if self.reserved != [0; 3] {
            return Err(FfiError::invalid("options->reserved must be zero"));
        }
        Ok(ImportOptions {
            fps_override: rate(self.fps_override, "fps_override")?,
            target_fps: rate(self.target_fps, "target_fps")?,
            calibrate_floor: self.calibrate_floor == 1,
            ..ImportOptions::default()
        })
    }
}

/// Write the default BVH import options into `*out` (`struct_size` set, `fps_override` 0,
/// `target_fps` 30, `calibrate_floor` 1). Thread-safe.
///
/// Writes the library's full current struct (`sizeof` as this library defines it): a program built
/// against an older, smaller header would have memory past its struct overwritten. Kept for
/// programs already built; new code calls `physiinter_bvh_options_default_sized` — the header's
/// macro `physiinter_bvh_options_default(out)` does that with `sizeof *(out)`, so prefer the macro.
#[no_mangle]
pub unsafe extern "C" fn physiinter_bvh_options_default(
    out: *mut physiinter_bvh_options,
) -> physiinter_status {
    guard("physiinter_bvh_options_default", || {
        let out = unsafe { Out::new(out, "out") }?;
        out.write(physiinter_bvh_options::default());
        Ok(())
    })
}

/// Write the default BVH import options (see `physiinter_bvh_options_default`) into the caller's
/// `*out`, which holds `size` bytes — pass `sizeof *out` as the caller's header defines
/// `physiinter_bvh_options` (the macro `physiinter_bvh_options_default(out)` does). At most `size`
/// bytes are written: the first `min(size, sizeof)` bytes of the defaults, with `struct_size` set
/// to that count, so a program built against an older, smaller struct gets the fields it knows and
/// nothing past them, and the struct is then accepted as it is by the functions that read it (the
/// fields it lacks get the defaults); a larger `size` gets this library's whole struct
/// (`struct_size` = this library's size, the bytes beyond untouched). `out` NULL gives
/// `PHYSIINTER_NULL_ARGUMENT`, a misaligned `out` `PHYSIINTER_INVALID_ARGUMENT`, a `size` below 4
/// or ending inside a field (for a size below this library's, not a multiple of the struct's
/// alignment) `PHYSIINTER_INVALID_STRUCT_SIZE`; nothing is written then. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_bvh_options_default_sized(
    out: *mut physiinter_bvh_options,
    size: usize,
) -> physiinter_status {
    guard("physiinter_bvh_options_default_sized", || unsafe {
        defaults_out(out, size, "physiinter_bvh_options", |v, n| v.struct_size = n)
    })
}

/// Load a clip from `n_paths` BVH files, one per person, sharing one world frame (a two-person
/// clip is two files), and retarget it to the standard skeleton. `options` may be NULL for the
/// defaults. On success `*out_clip` receives a new clip (free it with `physiinter_clip_free`).
/// BVH files are untrusted input: malformed files give `PHYSIINTER_PARSE_ERROR`, unreadable
/// ones `PHYSIINTER_IO_ERROR`, oversized ones `PHYSIINTER_LIMIT_EXCEEDED`. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_clip_load_bvh(
    paths: *const *const c_char,
    n_paths: usize,
    options: *const physiinter_bvh_options,
    out_clip: *mut *const physiinter_clip,
) -> physiinter_status {
    guard("physiinter_clip_load_bvh", || {
        let out = unsafe { Out::new(out_clip, "out_clip") }?;
        let paths = unsafe { paths_in(paths, n_paths, "paths") }?;
        let opts = unsafe { options_in(options, "options") }?.to_import()?;
        let clip = load_bvh_clip(&paths, &opts)?;
        out.write(physiinter_clip::new_arc(clip));
        Ok(())
    })
}

/// Write the clip as BVH on the standard skeleton, one file per person:
/// `{out_prefix}_0.bvh`, `{out_prefix}_1.bvh`, … (the directory must exist). If `out_n_files`
/// is not NULL it receives the number of files written. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_clip_save_bvh(
    clip: *const physiinter_clip,
    out_prefix: *const c_char,
    out_n_files: *mut usize,
) -> physiinter_status {
    guard("physiinter_clip_save_bvh", || {
        // Hold a reference for the call: a host thread freeing the clip meanwhile cannot free it.
        let clip: std::sync::Arc<_> = unsafe { physiinter_clip::arc_clone(clip, "clip") }?;
        let prefix = unsafe { path_in(out_prefix, "out_prefix") }?;
        let n = unsafe { Out::optional(out_n_files, "out_n_files") }?;
        let files = save_bvh_clip(&clip, prefix)?;
        if let Some(n) = n {
            n.write(files.len());
        }
        Ok(())
    })
}

/// Number of persons in the clip (1..16). Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_clip_persons(
    clip: *const physiinter_clip,
    out_persons: *mut u32,
) -> physiinter_status {
    guard("physiinter_clip_persons", || {
        let clip = unsafe { physiinter_clip::arc_ref(clip, "clip") }?;
        let out = unsafe { Out::new(out_persons, "out_persons") }?;
        out.write(clip.persons() as u32);
        Ok(())
    })
}

/// Number of frames per person. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_clip_frames(
    clip: *const physiinter_clip,
    out_frames: *mut u32,
) -> physiinter_status {
    guard("physiinter_clip_frames", || {
        let clip = unsafe { physiinter_clip::arc_ref(clip, "clip") }?;
        let out = unsafe { Out::new(out_frames, "out_frames") }?;
        out.write(clip.frames() as u32);
        Ok(())
    })
}

/// Frame rate, frames per second. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_clip_fps(
    clip: *const physiinter_clip,
    out_fps: *mut f32,
) -> physiinter_status {
    guard("physiinter_clip_fps", || {
        let clip = unsafe { physiinter_clip::arc_ref(clip, "clip") }?;
        let out = unsafe { Out::new(out_fps, "out_fps") }?;
        out.write(clip.fps());
        Ok(())
    })
}

/// Copy the global joint positions (metres, Y up) of all 24 joints of the standard skeleton
/// (including the two hands, `PHYSIINTER_NUM_JOINTS`) into `buf`, laid out
/// `[person][frame][joint][x, y, z]`: `persons * frames * 24 * 3` floats. Positions are the
/// forward kinematics of the clip's local rotations and root positions, so they agree exactly
/// with `physiinter_clip_rotations`. `len` is the capacity of `buf` in floats; a short buffer
/// gives `PHYSIINTER_BUFFER_TOO_SMALL` and nothing is written; `buf == NULL && len == 0` only
/// stores the needed count. `*out_written` receives the number of floats. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_clip_positions(
    clip: *const physiinter_clip,
    buf: *mut f32,
    len: usize,
    out_written: *mut usize,
) -> physiinter_status {
    guard("physiinter_clip_positions", || {
        // Hold a reference for the call: a host thread freeing the clip meanwhile cannot free it.
        let clip: std::sync::Arc<_> = unsafe { physiinter_clip::arc_clone(clip, "clip") }?;
        let needed = clip.persons() * clip.frames() * NUM_JOINTS * 3;
        let sk = Skeleton::standard();
        unsafe {
            copy_out_with(needed, buf, len, out_written, "buf", |dst| {
                for (i, chunk) in dst.chunks_exact_mut(NUM_JOINTS * 3).enumerate() {
                    let (p, f) = (i / clip.frames(), i % clip.frames());
                    for (d, v) in chunk.chunks_exact_mut(3).zip(clip.fk_positions(&sk, p, f)) {
                        d.copy_from_slice(&v.to_array());
                    }
                }
            })
        }
    })
}

/// Copy the local joint rotations of all 24 joints into `buf` as unit quaternions in
/// `(x, y, z, w)` order, laid out `[person][frame][joint][x, y, z, w]`:
/// `persons * frames * 24 * 4` floats. Each rotation is relative to the parent joint; the
/// root's (joint 0) is its global orientation. The hands (joints 22, 23) are not articulated
/// and are always the identity `(0, 0, 0, 1)`. Buffer rules as for `physiinter_clip_positions`.
/// Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_clip_rotations(
    clip: *const physiinter_clip,
    buf: *mut f32,
    len: usize,
    out_written: *mut usize,
) -> physiinter_status {
    guard("physiinter_clip_rotations", || {
        // Hold a reference for the call: a host thread freeing the clip meanwhile cannot free it.
        let clip: std::sync::Arc<_> = unsafe { physiinter_clip::arc_clone(clip, "clip") }?;
        let needed = clip.persons() * clip.frames() * NUM_JOINTS * 4;
        unsafe {
            copy_out_with(needed, buf, len, out_written, "buf", |dst| {
                for (i, chunk) in dst.chunks_exact_mut(NUM_JOINTS * 4).enumerate() {
                    let (p, f) = (i / clip.frames(), i % clip.frames());
                    let local = clip.local_rotations(p, f);
                    for (j, d) in chunk.chunks_exact_mut(4).enumerate() {
                        let q = if j < NUM_BODY_JOINTS { local[j] } else { glam::Quat::IDENTITY };
                        d.copy_from_slice(&q.to_array());
                    }
                }
            })
        }
    })
}

/// Release the caller's reference to `clip`. NULL is a no-op. Thread-safe (the clip is freed
/// when the last reference goes).
#[no_mangle]
pub unsafe extern "C" fn physiinter_clip_free(clip: *const physiinter_clip) {
    guard_value("physiinter_clip_free", (), || unsafe { physiinter_clip::free_arc(clip) })
}
