//! Reliability: faults. Each test injects one fault a host can meet — a truncated ONNX file,
//! a manifest whose shapes do not match, a missing/foreign/wrong-version ONNX Runtime library,
//! a read-only or full output disk, a progress callback that panics or cancels at every step,
//! a handle freed by another thread while a call is running — and checks the expected result:
//! a clear status / `Error`, no crash, and nothing of the caller's lost (the shared generator
//! keeps working and gives the same clips; existing files are untouched).

mod common;
mod reliability_common;

use std::ffi::{c_void, CString};
use std::path::{Path, PathBuf};

use physiinter::ffi::clip::*;
use physiinter::ffi::generator::*;
use physiinter::ffi::*;
use physiinter::io::{load_bvh_clip, save_bvh_clip, ImportOptions};
use physiinter::{Clip, Error};
use reliability_common::*;

fn cmu(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/cmu").join(name)
}

/// The shared generator still produces exactly the clip it produced before the fault.
fn unchanged_after_fault(reference: &Clip) {
    let (clip, _) = generator().generate(&req("two people wave", 16, 7, 2), |_| true).unwrap();
    assert_eq!(clip.data(), reference.data(), "a fault changed what the shared generator produces");
}

fn reference_clip() -> Clip {
    generator().generate(&req("two people wave", 16, 7, 2), |_| true).unwrap().0
}

fn expect_model_error(dir: &Path, needle: &str) {
    let (st, h) = c_generator_new(dir, None);
    let msg = last_error();
    assert_eq!(st, PHYSIINTER_MODEL_ERROR, "{needle}: status {st:?}, message {msg}");
    assert!(h.is_null(), "out_generator written on failure");
    assert!(msg.contains(needle), "message {msg:?} should mention {needle:?}");
}

#[test]
fn truncated_onnx_files_give_model_error() {
    let reference = reference_clip();
    for file in ["denoiser.onnx", "text_encoder.onnx"] {
        let bytes = std::fs::read(bundle_dir().join(file)).unwrap();
        for cut in [0, 1, 16, bytes.len() / 2, bytes.len() - 1] {
            let t = bundle_copy();
            replace(t.path(), file, &bytes[..cut]);
            expect_model_error(t.path(), file);
        }
    }
    unchanged_after_fault(&reference);
}

#[test]
fn manifest_with_wrong_shapes_is_refused_or_fails_cleanly() {
    let reference = reference_clip();
    // Shapes the manifest validation itself can see.
    let refused: Vec<(&str, Box<dyn Fn(&mut serde_json::Value)>)> = vec![
        ("feature_dim", Box::new(|m| m["feature_dim"] = 263.into())),
        ("joints", Box::new(|m| m["joints"] = 24.into())),
        ("mean has 1 values", Box::new(|m| m["mean"] = serde_json::json!([0.0]))),
        ("std has 100000", Box::new(|m| m["std"] = serde_json::json!(vec![1.0; 100_000]))),
        ("alphas_cumprod", Box::new(|m| m["diffusion"]["alphas_cumprod"] = serde_json::json!([0.5]))),
        ("frame range", Box::new(|m| m["max_frames"] = 1_000_000_000_000u64.into())),
        ("persons", Box::new(|m| m["persons"] = 1_000_000.into())),
        ("max_tokens", Box::new(|m| m["text_encoder"]["dim"] = 1_000_000_000u64.into())),
    ];
    for (needle, edit) in refused {
        let t = bundle_copy();
        edit_manifest(t.path(), |m| edit(m));
        expect_model_error(t.path(), needle);
    }
    // Shapes only the ONNX graphs can contradict: the text width and the person count. They
    // must be refused when the bundle opens or give a clear status on generation, never a
    // panic or a wrong-shaped clip.
    for (what, edit) in [
        ("text_encoder.dim", Box::new(|m: &mut serde_json::Value| m["text_encoder"]["dim"] = 512.into())
            as Box<dyn Fn(&mut serde_json::Value)>),
        ("persons", Box::new(|m: &mut serde_json::Value| m["persons"] = 3.into())),
        ("frames_per_token", Box::new(|m: &mut serde_json::Value| m["frames_per_token"] = 5.into())),
    ] {
        let t = bundle_copy();
        edit_manifest(t.path(), |m| {
            edit(m);
            m["max_frames"] = 300.into();
        });
        let (st, g) = c_generator_new(t.path(), None);
        if st != PHYSIINTER_OK {
            assert!(matches!(st, PHYSIINTER_MODEL_ERROR | PHYSIINTER_RUNTIME_ERROR), "{what}: {st:?}");
            continue;
        }
        let (r, _t) = c_request("two people wave", 20, 1, 2);
        let mut clip = std::ptr::null();
        let st = unsafe { physiinter_generate(g, &r, None, std::ptr::null_mut(), &mut clip, std::ptr::null_mut()) };
        let msg = last_error();
        if st == PHYSIINTER_OK {
            // Accepted (the graph is shape-polymorphic there): the clip must match the request.
            let mut frames = 0u32;
            assert_eq!(unsafe { physiinter_clip_frames(clip, &mut frames) }, PHYSIINTER_OK);
            assert_eq!(frames, 20, "{what}");
            unsafe { physiinter_clip_free(clip) };
        } else {
            assert!(
                matches!(st, PHYSIINTER_MODEL_ERROR | PHYSIINTER_RUNTIME_ERROR),
                "{what}: status {st:?} ({msg})"
            );
            assert!(clip.is_null());
            assert!(!msg.is_empty());
        }
        unsafe { physiinter_generator_free(g) };
    }
    unchanged_after_fault(&reference);
}

/// A shared library that exports `OrtGetApiBase` but reports ONNX Runtime 1.10.0 (too old),
/// built with the system C compiler; `None` if there is none.
fn fake_old_ort(dir: &Path) -> Option<PathBuf> {
    let src = dir.join("fake_ort.c");
    std::fs::write(
        &src,
        "typedef struct { const void* (*GetApi)(unsigned); const char* (*GetVersionString)(void); } OrtApiBase;\n\
         static const void* get_api(unsigned v) { (void)v; return 0; }\n\
         static const char* version(void) { return \"1.10.0\"; }\n\
         static const OrtApiBase base = { get_api, version };\n\
         const OrtApiBase* OrtGetApiBase(void) { return &base; }\n",
    )
    .unwrap();
    let lib = dir.join("libonnxruntime.so.1.10.0");
    let ok = std::process::Command::new("cc")
        .args(["-shared", "-fPIC", "-o"])
        .arg(&lib)
        .arg(&src)
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some(lib)
}

#[test]
fn missing_foreign_or_old_runtime_library_gives_model_error() {
    let reference = reference_clip();
    let t = tempfile::tempdir().unwrap();
    let text = t.path().join("libonnxruntime.so");
    std::fs::write(&text, "this is a text file, not a shared library\n").unwrap();
    let real = physiinter::generator::runtime::loaded().expect("loaded by reference_clip").path;
    let truncated = t.path().join("libtruncated.so");
    let bytes = std::fs::read(&real).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() / 4]).unwrap();
    let mut cases: Vec<(PathBuf, &str)> = vec![
        (t.path().join("missing/libonnxruntime.so"), "not found"),
        (text, "cannot load"),
        (truncated, "cannot load"),
        (t.path().to_path_buf(), "not found"), // a directory
    ];
    match fake_old_ort(t.path()) {
        Some(lib) => cases.push((lib, "version 1.10.0")),
        None => eprintln!("no C compiler: the wrong-version library case is skipped"),
    }
    for (lib, needle) in cases {
        let (st, g) = c_generator_new(&bundle_dir(), Some(&lib));
        let msg = last_error();
        assert_eq!(st, PHYSIINTER_MODEL_ERROR, "{}: {msg}", lib.display());
        assert!(g.is_null());
        assert!(msg.contains(needle), "{}: {msg:?} should mention {needle:?}", lib.display());
    }
    unchanged_after_fault(&reference);
}

fn small_clip() -> Clip {
    load_bvh_clip(&[cmu("22_25.bvh")], &ImportOptions::default()).unwrap()
}

/// Save through both APIs into `prefix`; both must fail with an I/O error.
fn save_must_fail(clip: &Clip, prefix: &Path) {
    match save_bvh_clip(clip, prefix) {
        Err(Error::Io { .. }) => {}
        other => panic!("saving to {} should be an I/O error, got {other:?}", prefix.display()),
    }
    let h = physiinter_clip::new_arc(clip.clone());
    let p = CString::new(prefix.to_str().unwrap()).unwrap();
    let mut n = 1234usize;
    let st = unsafe { physiinter_clip_save_bvh(h, p.as_ptr(), &mut n) };
    assert_eq!(st, PHYSIINTER_IO_ERROR, "{}", last_error());
    assert_eq!(n, 1234, "out_n_files written on failure");
    assert!(last_error().contains(prefix.parent().unwrap().to_str().unwrap()), "{}", last_error());
    unsafe { physiinter_clip_free(h) };
}

fn dir_listing(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap_or_default())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn saving_bvh_to_a_read_only_directory_fails_cleanly() {
    let clip = small_clip();
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("ro");
    std::fs::create_dir(&dir).unwrap();
    std::fs::write(dir.join("take_0.bvh"), b"the caller's old file").unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o555)).unwrap();
    let writable = std::fs::write(dir.join("probe"), b"x").is_ok();
    let _ = std::fs::remove_file(dir.join("probe"));
    let mut mounted = None;
    if writable {
        // Root ignores permission bits: use a read-only tmpfs holding the old file instead.
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        let m = t.path().join("ro-mount");
        std::fs::create_dir(&m).unwrap();
        if mount_tmpfs(&m, "size=64k") {
            std::fs::write(m.join("take_0.bvh"), b"the caller's old file").unwrap();
            let ok = std::process::Command::new("mount").args(["-o", "remount,ro"]).arg(&m).status();
            assert!(ok.is_ok_and(|s| s.success()));
            mounted = Some(m);
        } else {
            eprintln!("running as root without mount: only the /proc case is tested");
        }
    }
    let target = mounted.clone().unwrap_or(dir.clone());
    let before = dir_listing(&target);
    if !writable || mounted.is_some() {
        save_must_fail(&clip, &target.join("take"));
        assert_eq!(dir_listing(&target), before, "the caller's files changed");
    }
    // procfs refuses new files for everyone.
    save_must_fail(&clip, Path::new("/proc/physiinter-reliability/take"));
    if let Some(m) = mounted {
        umount(&m);
    }
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn saving_bvh_to_a_full_disk_fails_and_keeps_the_old_file() {
    let clip = small_clip();
    let bvh_len = physiinter::io::clip_to_bvh_string(&clip, 0).len();
    let t = tempfile::tempdir().unwrap();
    let m = t.path().join("full");
    std::fs::create_dir(&m).unwrap();
    if !mount_tmpfs(&m, "size=16k") {
        eprintln!("cannot mount a tmpfs here (needs root): the full-disk case is skipped");
        return;
    }
    assert!(bvh_len > 16 * 1024, "the test clip must not fit the 16 KiB disk ({bvh_len} bytes)");
    std::fs::write(m.join("take_0.bvh"), b"the caller's old file").unwrap();
    let before = dir_listing(&m);
    let res = std::panic::catch_unwind(|| {
        save_must_fail(&clip, &m.join("take"));
        assert_eq!(dir_listing(&m), before, "a failed save must leave the old file and no partial file");
        // A small clip still fits afterwards: the failed save left no space behind.
        let one = clip.slice_frames(0, 2).unwrap();
        let files = save_bvh_clip(&one, &m.join("take")).unwrap();
        assert_eq!(files, vec![m.join("take_0.bvh")]);
        let back = load_bvh_clip(&files, &ImportOptions { target_fps: None, ..ImportOptions::default() });
        assert_eq!(back.unwrap().frames(), 2);
    });
    umount(&m);
    if let Err(e) = res {
        std::panic::resume_unwind(e);
    }
}

#[test]
fn panicking_or_cancelling_progress_callbacks() {
    let g = generator();
    let reference = reference_clip();
    // Rust API: a callback that panics unwinds to the caller; the generator stays usable and
    // gives the same clip.
    for panic_at in [0usize, 1, 2] {
        let mut calls = 0;
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            g.generate(&req("two people wave", 16, 7, 2), |_| {
                calls += 1;
                if calls > panic_at {
                    panic!("host callback failure");
                }
                true
            })
        }));
        assert!(r.is_err(), "the panic must reach the caller");
    }
    unchanged_after_fault(&reference);
    // Cancel at every step: Cancelled, immediately.
    let mut calls = 0;
    let r = g.generate(&req("two people wave", 16, 7, 8), |_| {
        calls += 1;
        false
    });
    assert!(matches!(r, Err(Error::Cancelled)), "{r:?}");
    assert_eq!(calls, 1, "no work after the first cancel");
    unchanged_after_fault(&reference);

    // C ABI: a callback returning 0 (cancel) at every call.
    let (st, h) = c_generator_new(&bundle_dir(), None);
    assert_eq!(st, PHYSIINTER_OK, "{}", last_error());
    unsafe extern "C" fn cancel(_p: *const physiinter_progress, user: *mut c_void) -> u8 {
        unsafe { *(user as *mut u32) += 1 };
        0
    }
    let (r, _t) = c_request("two people wave", 16, 7, 8);
    let mut n = 0u32;
    let mut clip = std::ptr::null();
    let mut rep = std::ptr::null();
    let st = unsafe { physiinter_generate(h, &r, Some(cancel), &mut n as *mut u32 as *mut c_void, &mut clip, &mut rep) };
    assert_eq!(st, PHYSIINTER_CANCELLED);
    assert_eq!(n, 1);
    assert!(clip.is_null() && rep.is_null(), "out-parameters written on cancel");
    // A callback that cancels after k steps, for every k: always CANCELLED, never a clip.
    unsafe extern "C" fn cancel_after(_p: *const physiinter_progress, user: *mut c_void) -> u8 {
        let left = unsafe { &mut *(user as *mut u32) };
        if *left == 0 {
            return 0;
        }
        *left -= 1;
        1
    }
    for k in 0..10u32 {
        let mut left = k;
        let st = unsafe {
            physiinter_generate(h, &r, Some(cancel_after), &mut left as *mut u32 as *mut c_void, &mut clip, &mut rep)
        };
        assert_eq!(st, PHYSIINTER_CANCELLED, "cancel after {k} calls");
        assert!(clip.is_null());
    }
    // The same handle then generates normally.
    let (r, _t2) = c_request("two people wave", 16, 7, 2);
    let st = unsafe { physiinter_generate(h, &r, None, std::ptr::null_mut(), &mut clip, std::ptr::null_mut()) };
    assert_eq!(st, PHYSIINTER_OK, "{}", last_error());
    let mut pos = vec![0f32; 2 * 16 * 24 * 3];
    let mut w = 0;
    assert_eq!(unsafe { physiinter_clip_positions(clip, pos.as_mut_ptr(), pos.len(), &mut w) }, PHYSIINTER_OK);
    assert_eq!(w, pos.len());
    unsafe {
        physiinter_clip_free(clip);
        physiinter_generator_free(h);
    }
    // A C callback must not unwind: the header says so, and Rust aborts at an `extern "C"`
    // boundary before an unwind could reach the library — not testable in-process.
}

#[test]
fn freeing_handles_while_calls_run_does_not_corrupt_memory() {
    let (st, g) = c_generator_new(&bundle_dir(), None);
    assert_eq!(st, PHYSIINTER_OK, "{}", last_error());
    let (long, _t) = c_request("two people dance", 300, 3, 1000);

    // 1. The job handle freed by the host while another thread waits on it: the waiter gets
    //    CANCELLED (free cancels), and no memory is used after it is freed.
    for _ in 0..3 {
        let mut job = std::ptr::null();
        assert_eq!(unsafe { physiinter_generate_submit(g, &long, &mut job) }, PHYSIINTER_OK);
        let jp = SendPtr(job);
        let waiter = std::thread::spawn(move || {
            let jp = jp;
            let mut clip = std::ptr::null();
            let st = unsafe { physiinter_job_wait(jp.0, &mut clip, std::ptr::null_mut()) };
            (st, clip.is_null())
        });
        std::thread::sleep(std::time::Duration::from_millis(50));
        unsafe { physiinter_job_free(job) };
        let (st, no_clip) = waiter.join().unwrap();
        assert_eq!(st, PHYSIINTER_CANCELLED);
        assert!(no_clip);
    }

    // 2. The generator freed while a blocking generation runs on another thread: the call
    //    finishes normally with its clip.
    let (st, g2) = c_generator_new(&bundle_dir(), None);
    assert_eq!(st, PHYSIINTER_OK);
    let gp = SendPtr(g2);
    let (mid, _t2) = c_request("two people dance", 64, 3, 20);
    let midp = SendPtr(&mid as *const physiinter_request);
    let started = std::sync::Arc::new(std::sync::Barrier::new(2));
    let s2 = started.clone();
    let worker = std::thread::spawn(move || {
        let (gp, midp) = (gp, midp);
        unsafe extern "C" fn signal(p: *const physiinter_progress, user: *mut c_void) -> u8 {
            let b = unsafe { &*(user as *const std::sync::Barrier) };
            if unsafe { (*p).step } == 1 {
                b.wait();
            }
            1
        }
        let mut clip = std::ptr::null();
        let st = unsafe {
            physiinter_generate(gp.0, midp.0, Some(signal), &*s2 as *const _ as *mut c_void, &mut clip, std::ptr::null_mut())
        };
        let mut frames = 0u32;
        if st == PHYSIINTER_OK {
            assert_eq!(unsafe { physiinter_clip_frames(clip, &mut frames) }, PHYSIINTER_OK);
            unsafe { physiinter_clip_free(clip) };
        }
        (st, frames)
    });
    started.wait(); // the generation is in its denoising loop
    unsafe { physiinter_generator_free(g2) };
    let (st, frames) = worker.join().unwrap();
    assert_eq!((st, frames), (PHYSIINTER_OK, 64));

    // 3. The generator freed while its job runs: the job keeps it alive and finishes.
    let (short, _t3) = c_request("two people wave", 16, 7, 2);
    let (st, g3) = c_generator_new(&bundle_dir(), None);
    assert_eq!(st, PHYSIINTER_OK);
    let mut job = std::ptr::null();
    assert_eq!(unsafe { physiinter_generate_submit(g3, &short, &mut job) }, PHYSIINTER_OK);
    unsafe { physiinter_generator_free(g3) };
    let mut clip = std::ptr::null();
    assert_eq!(unsafe { physiinter_job_wait(job, &mut clip, std::ptr::null_mut()) }, PHYSIINTER_OK);
    let mut a = vec![0f32; 2 * 16 * 24 * 3];
    let mut w = 0;
    assert_eq!(unsafe { physiinter_clip_positions(clip, a.as_mut_ptr(), a.len(), &mut w) }, PHYSIINTER_OK);
    let expect = generator().generate(&req("two people wave", 16, 7, 2), |_| true).unwrap().0;
    let sk = physiinter::Skeleton::standard();
    let first = expect.fk_positions(&sk, 0, 0);
    assert_eq!(&a[..3], &first[0].to_array(), "the job's clip differs from the blocking call's");
    unsafe {
        physiinter_clip_free(clip);
        physiinter_job_free(job);
        physiinter_generator_free(g);
    }
}

#[test]
fn options_struct_size_cutting_a_pointer_is_refused() {
    // Regression (found by fuzz target c_abi): a struct_size that ends inside a pointer field
    // used to copy half a pointer, and the library then read through a wild pointer.
    let text = CString::new("two people wave").unwrap();
    let mut r = physiinter_request::default();
    r.text = text.as_ptr();
    let (st, g) = c_generator_new(&bundle_dir(), None);
    assert_eq!(st, PHYSIINTER_OK);
    for size in [5u32, 9, 10, 12, 15] {
        // (5..15 cut the text pointer at offset 8; 13..23 cut a config pointer)
        r.struct_size = size;
        let mut clip = std::ptr::null();
        let st = unsafe { physiinter_generate(g, &r, None, std::ptr::null_mut(), &mut clip, std::ptr::null_mut()) };
        assert_eq!(st, PHYSIINTER_INVALID_STRUCT_SIZE, "struct_size {size}: {}", last_error());
        let md = CString::new(bundle_dir().to_str().unwrap()).unwrap();
        let mut cfg = physiinter_generator_config::default();
        cfg.model_dir = md.as_ptr();
        cfg.struct_size = size + 8; // cuts model_dir (offset 8) or ort_library (offset 16)
        let mut out = std::ptr::null();
        let st = unsafe { physiinter_generator_new(&cfg, &mut out) };
        assert_eq!(st, PHYSIINTER_INVALID_STRUCT_SIZE, "config struct_size {}", size + 8);
        assert!(out.is_null());
    }
    unsafe { physiinter_generator_free(g) };
}
