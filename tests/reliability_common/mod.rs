//! Shared helpers of the `reliability_*` tests: a generator on the random-weight test bundle,
//! C ABI wrappers and the process's RSS; the bundle itself and bundle copies with one file
//! replaced come from `tests/common` (re-exported here; the test binary declares `mod common;`).
#![allow(dead_code)]

use std::ffi::{c_char, CString};
use std::path::Path;
use std::sync::{Arc, OnceLock};

#[allow(unused_imports)] // each reliability_* binary uses some of them
pub use crate::common::{bundle_copy, bundle_dir, edit_manifest, replace};
use physiinter::ffi::generator::*;
use physiinter::ffi::*;
use physiinter::generator::{Generator, GeneratorConfig, Request};

/// One generator on the test bundle per test process.
pub fn generator() -> Arc<Generator> {
    static GEN: OnceLock<Arc<Generator>> = OnceLock::new();
    GEN.get_or_init(|| {
        let cfg = GeneratorConfig { threads: 1, ..GeneratorConfig::new(bundle_dir()) };
        Arc::new(Generator::new(&cfg).unwrap_or_else(|e| panic!("cannot load the test bundle: {e}")))
    })
    .clone()
}

/// A short request without physics.
pub fn req(text: &str, frames: usize, seed: u64, steps: usize) -> Request {
    Request { frames: Some(frames), seed, steps: Some(steps), physics: false, ..Request::new(text) }
}

/// A raw pointer that may be moved to another thread (the tests share C handles between threads
/// on purpose).
pub struct SendPtr<T>(pub *const T);
impl<T> Clone for SendPtr<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for SendPtr<T> {}
unsafe impl<T> Send for SendPtr<T> {}

/// This thread's last error text from the C ABI.
pub fn last_error() -> String {
    let mut buf = vec![0 as c_char; 4096];
    let mut n = 0usize;
    let st = unsafe { physiinter_last_error_message(buf.as_mut_ptr(), buf.len(), &mut n) };
    assert_eq!(st, PHYSIINTER_OK);
    let bytes: Vec<u8> = buf[..n].iter().map(|&c| c as u8).collect();
    String::from_utf8(bytes).unwrap()
}

/// `physiinter_generator_new` with `model_dir` and `ort_library` (None = default); the status
/// and the handle (NULL on failure).
pub fn c_generator_new(model_dir: &Path, ort: Option<&Path>) -> (physiinter_status, *const physiinter_generator) {
    let md = CString::new(model_dir.to_str().unwrap()).unwrap();
    let ol = ort.map(|p| CString::new(p.to_str().unwrap()).unwrap());
    let mut cfg = physiinter_generator_config::default();
    cfg.threads = 1;
    cfg.model_dir = md.as_ptr();
    cfg.ort_library = ol.as_ref().map_or(std::ptr::null(), |c| c.as_ptr());
    let mut out = std::ptr::null();
    let st = unsafe { physiinter_generator_new(&cfg, &mut out) };
    (st, out)
}

/// A C request for `text` (kept alive by the returned CString).
pub fn c_request(text: &str, frames: u32, seed: u64, steps: u32) -> (physiinter_request, CString) {
    let t = CString::new(text).unwrap();
    let mut r = physiinter_request::default();
    r.text = t.as_ptr();
    r.frames = frames;
    r.seed = seed;
    r.steps = steps;
    r.physics = 0;
    (r, t)
}

/// Resident set size of this process in KiB (`VmRSS` from /proc/self/status).
pub fn rss_kib() -> u64 {
    proc_status_kib("VmRSS:")
}

/// Peak resident set size of this process in KiB (`VmHWM`).
pub fn peak_rss_kib() -> u64 {
    proc_status_kib("VmHWM:")
}

fn proc_status_kib(key: &str) -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap();
    s.lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no {key} in /proc/self/status"))
}

/// Whether this process may mount file systems (root with CAP_SYS_ADMIN); tests that need a
/// tiny tmpfs skip that part otherwise.
pub fn mount_tmpfs(dir: &Path, opts: &str) -> bool {
    std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", opts, "tmpfs"])
        .arg(dir)
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Unmount what [`mount_tmpfs`] mounted.
pub fn umount(dir: &Path) {
    let _ = std::process::Command::new("umount").arg(dir).status();
}
