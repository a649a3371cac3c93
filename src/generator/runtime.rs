//! ONNX Runtime loading: finds the shared library, checks its version, initialises `ort` once
//! per process, and builds the sessions (one per model, explicit threads, spinning off).
//!
//! Lookup order for the library (first hit wins, see [`resolve_library`]): an explicit path
//! (`GeneratorConfig::ort_library`), the environment variable [`ORT_LIB_ENV`], then the
//! project's setup location `.ort/libonnxruntime.so` at the repository root (written by
//! `scripts/setup.sh` from the `onnxruntime` PyPI wheel).
//!
//! `ort` can load a runtime library only once per process. The first successful load wins; a
//! later request for a *different* library file is refused with [`Error::Model`] (the same file
//! under another name is accepted).

use std::path::{Path, PathBuf};

use parking_lot::Mutex;

use crate::error::{Error, Result};

/// Environment variable naming the ONNX Runtime shared library (an absolute path).
pub const ORT_LIB_ENV: &str = "PHYSIINTER_ORT_LIB";

/// The project's setup location of the runtime library, relative to the repository root.
pub const ORT_SETUP_PATH: &str = ".ort/libonnxruntime.so";

/// Oldest ONNX Runtime accepted: `1.MIN_ORT_MINOR` (the `ort` crate's API level).
pub const MIN_ORT_MINOR: u32 = ort::MINOR_VERSION;

/// Where a runtime library path came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LibrarySource {
    /// The explicit configuration setting.
    Config,
    /// The environment variable [`ORT_LIB_ENV`].
    Env,
    /// The project's setup location [`ORT_SETUP_PATH`].
    Setup,
}

/// A loaded ONNX Runtime: its library file, version string, and the process-wide environment.
#[derive(Clone)]
pub struct Runtime {
    /// Canonical path of the loaded library.
    pub path: PathBuf,
    /// Version string reported by the library (`1.32.0`).
    pub version: String,
    env: ort::environment::Environment,
}

impl std::fmt::Debug for Runtime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runtime").field("path", &self.path).field("version", &self.version).finish()
    }
}

static RUNTIME: Mutex<Option<Runtime>> = Mutex::new(None);

fn setup_location() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(ORT_SETUP_PATH)
}

/// The library path to use: `explicit`, else `$PHYSIINTER_ORT_LIB`, else the setup location.
/// Only the choice is made here; existence and version are checked by [`load`].
pub fn resolve_library(explicit: Option<&Path>) -> Result<(PathBuf, LibrarySource)> {
    if let Some(p) = explicit {
        return Ok((p.to_path_buf(), LibrarySource::Config));
    }
    if let Some(v) = std::env::var_os(ORT_LIB_ENV) {
        if !v.is_empty() {
            return Ok((PathBuf::from(v), LibrarySource::Env));
        }
    }
    Ok((setup_location(), LibrarySource::Setup))
}

/// Checks a candidate library without initialising `ort`: it must exist, export
/// `OrtGetApiBase`, and report a version `1.x` with `x >= MIN_ORT_MINOR`. Returns the version.
pub fn probe_library(path: &Path) -> Result<String> {
    if !path.is_absolute() {
        return Err(Error::Model(format!(
            "the ONNX Runtime library path must be absolute, got {}",
            path.display()
        )));
    }
    if !path.is_file() {
        return Err(Error::Model(format!(
            "ONNX Runtime library not found at {} (set {ORT_LIB_ENV}, pass the path in the \
             generator config, or run scripts/setup.sh to install it into .ort/)",
            path.display()
        )));
    }
    check_elf_complete(path)?;
    // SAFETY: loading a shared library runs its initialisers; the caller named this file as the
    // ONNX Runtime library. The handle is dropped (dlclose) at the end of this function.
    let lib = unsafe { libloading::Library::new(path) }.map_err(|e| {
        Error::Model(format!("cannot load ONNX Runtime library {}: {e}", path.display()))
    })?;
    type GetApiBase = unsafe extern "C" fn() -> *const ort::sys::OrtApiBase;
    // SAFETY: the symbol's signature is ONNX Runtime's documented `OrtGetApiBase`.
    let getter: libloading::Symbol<GetApiBase> = unsafe { lib.get(b"OrtGetApiBase\0") }
        .map_err(|_| {
            Error::Model(format!(
                "{} is not an ONNX Runtime library (no OrtGetApiBase symbol)",
                path.display()
            ))
        })?;
    // SAFETY: OrtGetApiBase takes no arguments and returns a pointer to a static struct.
    let base = unsafe { getter() };
    if base.is_null() {
        return Err(Error::Model(format!("{}: OrtGetApiBase returned NULL", path.display())));
    }
    // SAFETY: `base` is non-null and points to the library's static OrtApiBase; the version
    // string is a static NUL-terminated C string.
    let version = unsafe {
        let f = (*base).GetVersionString;
        std::ffi::CStr::from_ptr(f()).to_string_lossy().into_owned()
    };
    let mut parts = version.split('.');
    let major = parts.next().and_then(|s| s.parse::<u32>().ok());
    let minor = parts.next().and_then(|s| s.parse::<u32>().ok());
    match (major, minor) {
        (Some(1), Some(m)) if m >= MIN_ORT_MINOR => Ok(version),
        _ => Err(Error::Model(format!(
            "ONNX Runtime at {} is version {version}; this build needs 1.{MIN_ORT_MINOR} or newer",
            path.display()
        ))),
    }
}

/// Refuses a truncated ELF library before `dlopen`: glibc maps the file's load segments and
/// touches them, so a segment that reaches past the end of the file kills the process with
/// SIGBUS instead of failing. Files that are not 64-bit little-endian ELF are left to `dlopen`.
fn check_elf_complete(path: &Path) -> Result<()> {
    use std::io::{Read, Seek, SeekFrom};
    let truncated = |what: &str| {
        Err(Error::Model(format!(
            "cannot load ONNX Runtime library {}: the file is truncated ({what})",
            path.display()
        )))
    };
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let len = f.metadata().map_err(|e| Error::io(path, e))?.len();
    let mut eh = [0u8; 64];
    if f.read_exact(&mut eh).is_err() || &eh[..4] != b"\x7fELF" || eh[4] != 2 || eh[5] != 1 {
        return Ok(());
    }
    let u16_at = |b: &[u8], o: usize| u16::from_le_bytes([b[o], b[o + 1]]) as u64;
    let u64_at = |b: &[u8], o: usize| u64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"));
    let (phoff, phentsize, phnum) = (u64_at(&eh, 0x20), u16_at(&eh, 0x36), u16_at(&eh, 0x38));
    if phentsize < 56 || phoff.checked_add(phentsize * phnum).is_none_or(|end| end > len) {
        return truncated("program headers missing");
    }
    let mut ph = vec![0u8; (phentsize * phnum) as usize];
    f.seek(SeekFrom::Start(phoff)).and_then(|_| f.read_exact(&mut ph)).map_err(|e| Error::io(path, e))?;
    for h in ph.chunks_exact(phentsize as usize) {
        let (p_type, p_offset, p_filesz) = (u32::from_le_bytes([h[0], h[1], h[2], h[3]]), u64_at(h, 8), u64_at(h, 32));
        if p_type == 1 && p_offset.checked_add(p_filesz).is_none_or(|end| end > len) {
            return truncated(&format!("a load segment ends at byte {}, the file has {len}", p_offset.saturating_add(p_filesz)));
        }
    }
    Ok(())
}

/// Loads (once per process) and returns the runtime from `explicit` or the default lookup.
///
/// Errors: [`Error::Model`] when the library is missing, not ONNX Runtime, too old, or when
/// another library file was already loaded in this process; [`Error::Runtime`] when ONNX
/// Runtime fails to create its environment.
pub fn load(explicit: Option<&Path>) -> Result<Runtime> {
    let (path, source) = resolve_library(explicit)?;
    let mut guard = RUNTIME.lock();
    let version = probe_library(&path).map_err(|e| match (source, e) {
        (LibrarySource::Setup, Error::Model(m)) => Error::Model(format!(
            "{m}; no explicit path was configured and {ORT_LIB_ENV} is not set"
        )),
        (_, e) => e,
    })?;
    let canonical = path.canonicalize().map_err(|e| Error::io(&path, e))?;
    if let Some(rt) = guard.as_ref() {
        if rt.path == canonical {
            return Ok(rt.clone());
        }
        return Err(Error::Model(format!(
            "ONNX Runtime is already initialised in this process from {}; cannot switch to {} \
             (the runtime library can be loaded only once per process)",
            rt.path.display(),
            canonical.display()
        )));
    }
    let builder = ort::init_from(&canonical).map_err(|e| {
        Error::Model(format!("cannot load ONNX Runtime from {}: {e}", canonical.display()))
    })?;
    let env = builder
        .with_name("physiinter")
        .with_telemetry(false)
        .build()
        .map_err(|e| Error::Runtime(format!("cannot create the ONNX Runtime environment: {e}")))?;
    let rt = Runtime { path: canonical, version, env };
    *guard = Some(rt.clone());
    Ok(rt)
}

/// The runtime already loaded in this process, if any.
pub fn loaded() -> Option<Runtime> {
    RUNTIME.lock().clone()
}

impl Runtime {
    /// Creates a session for the ONNX file at `path` with `threads` intra-op threads, thread
    /// spinning off, sequential execution and full graph optimisation.
    pub fn session(&self, path: &Path, threads: usize) -> Result<ort::session::Session> {
        if !path.is_file() {
            return Err(Error::Model(format!("ONNX file not found: {}", path.display())));
        }
        let b = |e: ort::Error<ort::session::builder::SessionBuilder>| {
            Error::Runtime(format!("cannot configure an ONNX Runtime session: {e}"))
        };
        let mut builder = ort::session::Session::builder(&self.env)
            .map_err(|e| Error::Runtime(format!("cannot create an ONNX Runtime session: {e}")))?
            .with_intra_threads(threads.max(1))
            .map_err(b)?
            .with_inter_threads(1)
            .map_err(b)?
            .with_intra_op_spinning(false)
            .map_err(b)?
            .with_inter_op_spinning(false)
            .map_err(b)?
            .with_optimization_level(ort::session::builder::GraphOptimizationLevel::Level3)
            .map_err(b)?;
        builder
            .commit_from_file(path)
            .map_err(|e| Error::Model(format!("cannot load ONNX model {}: {e}", path.display())))
    }
}
