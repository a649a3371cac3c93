//! Helpers shared by several integration test binaries (each includes this file with
//! `mod common;` and uses what it needs): a counting global allocator with `counted(f)`, the
//! random-weight test bundle (exported once) with bundle copies that have one file replaced,
//! flat per-tick tracker buffers (`Bufs`) and a small seeded random number generator (`Rng`).
//!
//! The allocator counts only while armed; a binary that measures allocations installs it itself,
//! once: `#[global_allocator] static GLOBAL: common::Counting = common::Counting;`.
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::OnceLock;

use glam::{Quat, Vec3};
use physiinter::skeleton::NUM_JOINTS;
use physiinter::tracker::{PoseOut, Targets, World, POSITION_FLOATS, ROTATION_FLOATS};
use physiinter::Clip;

// ---------------------------------------------------------------- counting allocator

/// The system allocator, counting `alloc` and `realloc` calls while [`counted`] runs its closure.
pub struct Counting;

static COUNT: AtomicUsize = AtomicUsize::new(0);
static ARMED: AtomicBool = AtomicBool::new(false);
/// How many more counted allocations print a backtrace (see [`trace_first`]).
static TRACE_LEFT: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
            if TRACE_LEFT.load(Ordering::Relaxed) > 0 {
                TRACE_LEFT.fetch_sub(1, Ordering::Relaxed);
                ARMED.store(false, Ordering::Relaxed); // the backtrace allocates
                eprintln!("alloc {} bytes:\n{}", l.size(), std::backtrace::Backtrace::force_capture());
                ARMED.store(true, Ordering::Relaxed);
            }
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
            if TRACE_LEFT.load(Ordering::Relaxed) > 0 {
                TRACE_LEFT.fetch_sub(1, Ordering::Relaxed);
                ARMED.store(false, Ordering::Relaxed);
                eprintln!("realloc {} bytes:\n{}", n, std::backtrace::Backtrace::force_capture());
                ARMED.store(true, Ordering::Relaxed);
            }
        }
        unsafe { System.realloc(p, l, n) }
    }
}

/// Runs `f` with the counting allocator armed; returns its result and the number of heap
/// allocations (alloc + realloc) made meanwhile, on any thread. Needs [`Counting`] installed as
/// the binary's global allocator (else the count is always 0).
pub fn counted<R>(f: impl FnOnce() -> R) -> (R, usize) {
    COUNT.store(0, Ordering::SeqCst);
    ARMED.store(true, Ordering::SeqCst);
    let r = f();
    ARMED.store(false, Ordering::SeqCst);
    (r, COUNT.load(Ordering::SeqCst))
}

/// Print a backtrace for each of the next `n` allocations counted inside [`counted`] (where
/// they come from), then stop.
pub fn trace_first(n: usize) {
    TRACE_LEFT.store(n, Ordering::SeqCst);
}

// ---------------------------------------------------------------- the test bundle

/// The test bundle: `$PHYSIINTER_TEST_BUNDLE`, else exported once (`python3 -m training.export
/// --random`) into cargo's test tmp dir, shared by every test binary that uses it.
pub fn bundle_dir() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        if let Some(d) = std::env::var_os("PHYSIINTER_TEST_BUNDLE") {
            return PathBuf::from(d);
        }
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("tiny-random-bundle");
        if dir.join("manifest.json").is_file() {
            return dir;
        }
        let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("tiny-random-{}", std::process::id()));
        let out = std::process::Command::new("python3")
            .args(["-m", "training.export", "--random", "--out"])
            .arg(&tmp)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("python3 must be installed (scripts/setup.sh)");
        assert!(
            out.status.success(),
            "python3 -m training.export --random failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        if std::fs::rename(&tmp, &dir).is_err() {
            let _ = std::fs::remove_dir_all(&tmp); // another test process won the race
        }
        assert!(dir.join("manifest.json").is_file());
        dir
    })
    .clone()
}

/// A folder whose files link to the test bundle's, so that one file can be replaced.
pub fn bundle_copy() -> tempfile::TempDir {
    let t = tempfile::tempdir().unwrap();
    for f in ["manifest.json", "denoiser.onnx", "text_encoder.onnx", "tokenizer.json"] {
        std::os::unix::fs::symlink(bundle_dir().join(f), t.path().join(f)).unwrap();
    }
    t
}

/// Replace `file` of a bundle copy by `bytes`.
pub fn replace(dir: &Path, file: &str, bytes: &[u8]) {
    let p = dir.join(file);
    std::fs::remove_file(&p).unwrap();
    std::fs::write(&p, bytes).unwrap();
}

/// Edit the manifest of a bundle copy as JSON.
pub fn edit_manifest(dir: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    f(&mut m);
    replace(dir, "manifest.json", serde_json::to_string(&m).unwrap().as_bytes());
}

// ---------------------------------------------------------------- random numbers

/// A small deterministic generator of pseudo-random numbers (SplitMix64); the field is the seed.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A number in `0..n` (0 for `n == 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

// ---------------------------------------------------------------- tracker buffers

/// Flat target and output buffers for `n` agents of a tracker `World`.
pub struct Bufs {
    /// Root targets, 3 per agent.
    pub root: Vec<f32>,
    /// Local rotation targets, `ROTATION_FLOATS` per agent.
    pub local: Vec<f32>,
    /// Output joint positions, `POSITION_FLOATS` per agent.
    pub pos: Vec<f32>,
    /// Output local rotations, `ROTATION_FLOATS` per agent.
    pub out_local: Vec<f32>,
    /// Output root velocities, 3 per agent.
    pub vel: Vec<f32>,
}

impl Bufs {
    /// Zeroed buffers for `n` agents.
    pub fn new(n: usize) -> Bufs {
        Bufs {
            root: vec![0.0; 3 * n],
            local: vec![0.0; ROTATION_FLOATS * n],
            pos: vec![0.0; POSITION_FLOATS * n],
            out_local: vec![0.0; ROTATION_FLOATS * n],
            vel: vec![0.0; 3 * n],
        }
    }
    /// Targets of agent `a`: `root` and local rotations `q` (joints past `q.len()` at identity).
    pub fn set(&mut self, a: usize, root: Vec3, q: &[Quat]) {
        self.root[3 * a..3 * a + 3].copy_from_slice(&root.to_array());
        for j in 0..NUM_JOINTS {
            let r = q.get(j).copied().unwrap_or(Quat::IDENTITY);
            self.local[a * ROTATION_FLOATS + 4 * j..a * ROTATION_FLOATS + 4 * j + 4].copy_from_slice(&r.to_array());
        }
    }
    /// Targets from frame `f` of `clip` (person `a % persons`), shifted 2 m apart per agent.
    pub fn set_from_clip(&mut self, agents: usize, clip: &Clip, f: usize) {
        for a in 0..agents {
            let p = a % clip.persons();
            let local = clip.local_rotations(p, f % clip.frames());
            let root = clip.root(p, f % clip.frames()) + Vec3::new(2.0 * a as f32, 0.0, 0.0);
            self.set(a, root, &local);
        }
    }
    /// One tick of `w` toward the rotation targets, into the output buffers.
    pub fn step(&mut self, w: &mut World, dt: f32) -> physiinter::Result<()> {
        let t = Targets::Rotations { root: &self.root, local: &self.local };
        let mut out = PoseOut { positions: &mut self.pos, local: &mut self.out_local, root_velocity: &mut self.vel };
        w.step(&t, dt, &mut out)
    }
    /// Output position of joint `j` of agent `a`.
    pub fn joint(&self, a: usize, j: usize) -> Vec3 {
        Vec3::from_slice(&self.pos[a * POSITION_FLOATS + 3 * j..a * POSITION_FLOATS + 3 * j + 3])
    }
    /// Whether every output value is finite.
    pub fn finite(&self) -> bool {
        self.pos.iter().chain(&self.out_local).chain(&self.vel).all(|v| v.is_finite())
    }
    /// Folds the output bits into an FNV-1a style hash.
    pub fn hash_into(&self, h: &mut u64) {
        for v in self.pos.iter().chain(&self.out_local).chain(&self.vel) {
            for b in v.to_bits().to_le_bytes() {
                *h = (*h ^ b as u64).wrapping_mul(0x100_0000_01b3);
            }
        }
    }
}
