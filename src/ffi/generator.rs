//! The generator C ABI (`physiinter_generator`, `physiinter_job`, `physiinter_report`): open a
//! model bundle, generate a clip from text (blocking, with a progress callback, or as a job on
//! a worker thread), and read the report. Conversion only; the work is `crate::generator`.

use std::ffi::{c_char, c_void};
use std::sync::Arc;

use parking_lot::Mutex;

use super::boundary::{copy_str_out, guard, guard_value, options_in, path_in, str_in, FfiError, FfiResult, Out};
use super::clip::physiinter_clip;
use super::handle::{handle_tag, ArcCastPtr, Castable, OwnershipArc, Tagged};
use super::status::physiinter_status;
use crate::generator::{self, Generator, GeneratorConfig, Progress, Reconstruction, Report, Request, Stage};

/// A loaded model bundle (ONNX sessions, text encoder).
///
/// Shared and thread-safe: one `const physiinter_generator*` may be used from several threads
/// at once (calls serialize only inside ONNX Runtime's sessions). Created by
/// `physiinter_generator_new`, released with `physiinter_generator_free`; jobs keep the
/// generator alive until they are freed. Keeps its own last error text
/// (`physiinter_generator_last_error`), the message of the most recent failed generation on it.
pub struct physiinter_generator {
    _private: [u8; 0],
}

/// What a generator handle holds.
pub struct GeneratorHandle {
    generator: Arc<Generator>,
    last_error: Mutex<String>,
}

impl Castable for physiinter_generator {
    type Ownership = OwnershipArc;
    type RustType = GeneratorHandle;
    const NAME: &'static str = "physiinter_generator";
    const TAG: u64 = handle_tag(b"gen");
}

/// A generation running on a worker thread (`physiinter_generate_submit`).
///
/// Shared and thread-safe: poll, cancel and take from any thread. Released with
/// `physiinter_job_free`, which cancels an unfinished job and waits for its worker (at most one
/// denoising step).
pub struct physiinter_job {
    _private: [u8; 0],
}

/// What a job handle holds.
pub struct JobHandle {
    job: generator::Job,
    owner: Arc<Tagged<GeneratorHandle>>,
}

impl Castable for physiinter_job {
    type Ownership = OwnershipArc;
    type RustType = JobHandle;
    const NAME: &'static str = "physiinter_job";
    const TAG: u64 = handle_tag(b"job");
}

/// The report of one generation (timings, steps, warnings, metrics) — read it as JSON with
/// `physiinter_report_json`. Shared, read-only, thread-safe; released with
/// `physiinter_report_free`.
pub struct physiinter_report {
    _private: [u8; 0],
}

impl Castable for physiinter_report {
    type Ownership = OwnershipArc;
    type RustType = String;
    const NAME: &'static str = "physiinter_report";
    const TAG: u64 = handle_tag(b"rep");
}

/// Options for `physiinter_generator_new`. Initialise with
/// `physiinter_generator_config_default`, then change fields.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct physiinter_generator_config {
    /// `sizeof(physiinter_generator_config)`; lets the struct grow in later versions.
    pub struct_size: u32,
    /// Intra-op threads per ONNX session; 0 = the number of cores, at most 8 (default).
    pub threads: u32,
    /// Model bundle folder (UTF-8 path, borrowed for the call); NULL = `$PHYSIINTER_MODEL`,
    /// else the repository's `models/default` (default NULL).
    pub model_dir: *const c_char,
    /// ONNX Runtime shared library, an absolute path; NULL = `$PHYSIINTER_ORT_LIB`, else
    /// `.ort/libonnxruntime.so` from `scripts/setup.sh` (default NULL). The runtime is loaded
    /// once per process: a later generator naming another library file fails with
    /// `PHYSIINTER_MODEL_ERROR`.
    pub ort_library: *const c_char,
}

impl Default for physiinter_generator_config {
    fn default() -> Self {
        physiinter_generator_config {
            struct_size: std::mem::size_of::<physiinter_generator_config>() as u32,
            threads: 0,
            model_dir: std::ptr::null(),
            ort_library: std::ptr::null(),
        }
    }
}

/// One generation request. Initialise with `physiinter_request_default`, then set `text` and
/// whatever else differs.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct physiinter_request {
    /// `sizeof(physiinter_request)`.
    pub struct_size: u32,
    /// Persons in the clip: 0 = the model's count (default); 1..the model's count keeps the
    /// first persons.
    pub persons: u32,
    /// The prompt, UTF-8, NUL-terminated, borrowed for the call (`physiinter_generate_submit`
    /// copies it). Required; empty or blank text is `PHYSIINTER_INVALID_ARGUMENT`. Prompts
    /// longer than the text encoder's token limit are truncated with a warning in the report.
    pub text: *const c_char,
    /// Length in seconds, used when `frames` is 0; 0 = 5 s (default).
    pub seconds: f32,
    /// Length in frames at the model's fps; 0 = use `seconds` (default).
    pub frames: u32,
    /// Noise seed; the same request with the same seed gives the same clip (default 0).
    pub seed: u64,
    /// DDIM steps; 0 = the model's default (default).
    pub steps: u32,
    /// Classifier-free guidance scale; negative = the model's default (default -1).
    pub guidance: f32,
    /// 1 = run the physical mapping on the result (default), 0 = skip it.
    pub physics: u8,
    /// How the clip is built from the model's raw prediction: 0 = from the predicted joint
    /// positions (IK, then FK on the standard skeleton; default), 1 = from the predicted local
    /// rotations and root position (FK).
    pub from_rotations: u8,
    /// 0 = put each person on the floor before the physical mapping (one vertical shift per
    /// person, reported as `ground_shift_mm`; default), 1 = keep the model's own heights.
    /// (Takes what was the first reserved byte: older callers' zeroed struct means the default.)
    pub keep_model_height: u8,
    /// 0 = smooth the predicted joint positions over time before the clip is built (a Gaussian
    /// of σ = 1 frame, which brings the model's jitter to the level of motion capture;
    /// default), 1 = keep the model's frame-to-frame jitter. (Was a reserved byte.)
    pub keep_model_jitter: u8,
    /// Must be zero.
    pub reserved: [u8; 4],
}

impl Default for physiinter_request {
    fn default() -> Self {
        physiinter_request {
            struct_size: std::mem::size_of::<physiinter_request>() as u32,
            persons: 0,
            text: std::ptr::null(),
            seconds: 0.0,
            frames: 0,
            seed: 0,
            steps: 0,
            guidance: -1.0,
            physics: 1,
            from_rotations: 0,
            keep_model_height: 0,
            keep_model_jitter: 0,
            reserved: [0; 4],
        }
    }
}

/// Which part of a generation runs (`physiinter_progress.stage`; 32-bit).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum physiinter_stage {
    /// Queued (a job that has not started).
    PHYSIINTER_STAGE_QUEUED = 0,
    /// Encoding the prompt.
    PHYSIINTER_STAGE_TEXT = 1,
    /// Denoising (`step` of `total_steps`).
    PHYSIINTER_STAGE_DENOISE = 2,
    /// Building the clip.
    PHYSIINTER_STAGE_POST = 3,
    /// Physical mapping.
    PHYSIINTER_STAGE_PHYSICS = 4,
    /// Finished (successfully, failed or cancelled).
    PHYSIINTER_STAGE_DONE = 5,
}

/// Progress of a generation.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct physiinter_progress {
    /// `sizeof(physiinter_progress)` (set by the library).
    pub struct_size: u32,
    /// Current stage.
    pub stage: physiinter_stage,
    /// Denoising steps done.
    pub step: u32,
    /// Denoising steps in total.
    pub total_steps: u32,
    /// Overall fraction done, 0..1.
    pub fraction: f32,
}

/// Progress callback of `physiinter_generate`: return 1 to continue, 0 to cancel (the call
/// then returns `PHYSIINTER_CANCELLED` before the next denoising step). Runs on the thread
/// that called `physiinter_generate`, before each stage and after every denoising step;
/// `progress` is valid during the call only. It must not unwind (throw) into the library.
pub type physiinter_progress_fn =
    Option<unsafe extern "C" fn(progress: *const physiinter_progress, user_data: *mut c_void) -> u8>;

fn progress_to_c(p: &Progress) -> physiinter_progress {
    physiinter_progress {
        struct_size: std::mem::size_of::<physiinter_progress>() as u32,
        stage: match p.stage {
            Stage::Queued => physiinter_stage::PHYSIINTER_STAGE_QUEUED,
            Stage::Text => physiinter_stage::PHYSIINTER_STAGE_TEXT,
            Stage::Denoise => physiinter_stage::PHYSIINTER_STAGE_DENOISE,
            Stage::Post => physiinter_stage::PHYSIINTER_STAGE_POST,
            Stage::Physics => physiinter_stage::PHYSIINTER_STAGE_PHYSICS,
            Stage::Done => physiinter_stage::PHYSIINTER_STAGE_DONE,
        },
        step: p.step as u32,
        total_steps: p.total_steps as u32,
        fraction: p.fraction,
    }
}

/// Converts a C request (text copied).
unsafe fn request_in(req: *const physiinter_request) -> FfiResult<Request> {
    if req.is_null() {
        return Err(FfiError::null("request"));
    }
    let r = unsafe { options_in(req, "request") }?;
    let text = unsafe { str_in(r.text, "request->text") }?;
    if r.reserved != [0; 4] {
        return Err(FfiError::invalid("request->reserved must be zero"));
    }
    if r.physics > 1 {
        return Err(FfiError::invalid(format!("request->physics must be 0 or 1, got {}", r.physics)));
    }
    let reconstruction = match r.from_rotations {
        0 => Reconstruction::Positions,
        1 => Reconstruction::Rotations,
        v => return Err(FfiError::invalid(format!("request->from_rotations must be 0 or 1, got {v}"))),
    };
    for (name, v) in [("keep_model_height", r.keep_model_height), ("keep_model_jitter", r.keep_model_jitter)] {
        if v > 1 {
            return Err(FfiError::invalid(format!("request->{name} must be 0 or 1, got {v}")));
        }
    }
    if r.seconds.is_nan() || r.guidance.is_nan() {
        return Err(FfiError::invalid("request->seconds and request->guidance must not be NaN"));
    }
    Ok(Request {
        text: text.to_string(),
        persons: (r.persons > 0).then_some(r.persons as usize),
        seconds: (r.frames == 0 && r.seconds != 0.0).then_some(r.seconds),
        frames: (r.frames > 0).then_some(r.frames as usize),
        seed: r.seed,
        steps: (r.steps > 0).then_some(r.steps as usize),
        guidance: (r.guidance >= 0.0).then_some(r.guidance),
        physics: r.physics == 1,
        reconstruction,
        ground: r.keep_model_height == 0,
        smoothing_frames: if r.keep_model_jitter == 0 { crate::generator::DEFAULT_SMOOTHING_FRAMES } else { 0.0 },
    })
}

fn report_json(r: &Report) -> String {
    serde_json::to_string(r).unwrap_or_else(|e| format!("{{\"error\":\"report not serializable: {e}\"}}"))
}

/// Write the default generator configuration into `*out` (`struct_size` set, `threads` 0,
/// `model_dir` and `ort_library` NULL). Thread-safe.
///
/// Writes the library's full current struct (`sizeof` as this library defines it): a program built
/// against an older, smaller header would have memory past its struct overwritten. Kept for
/// programs already built; new code calls `physiinter_generator_config_default_sized` — the
/// header's macro `physiinter_generator_config_default(out)` does that with `sizeof *(out)`, so
/// prefer the macro.
#[no_mangle]
pub unsafe extern "C" fn physiinter_generator_config_default(
    out: *mut physiinter_generator_config,
) -> physiinter_status {
    guard("physiinter_generator_config_default", || {
        let out = unsafe { Out::new(out, "out") }?;
        out.write(physiinter_generator_config::default());
        Ok(())
    })
}

/// Write the default generator configuration (see `physiinter_generator_config_default`) into the
/// caller's `*out`, which holds `size` bytes — pass `sizeof *out` as the caller's header defines
/// `physiinter_generator_config` (the macro `physiinter_generator_config_default(out)` does). At
/// most `size` bytes are written: the first `min(size, sizeof)` bytes of the defaults, with
/// `struct_size` set to that count, so a program built against an older, smaller struct gets the
/// fields it knows and nothing past them, and the struct is then accepted as it is by the functions
/// that read it (the fields it lacks get the defaults); a larger `size` gets this library's whole
/// struct (`struct_size` = this library's size, the bytes beyond untouched). `out` NULL gives
/// `PHYSIINTER_NULL_ARGUMENT`, a misaligned `out` `PHYSIINTER_INVALID_ARGUMENT`, a `size` below 4
/// or ending inside a field (for a size below this library's, not a multiple of the struct's
/// alignment) `PHYSIINTER_INVALID_STRUCT_SIZE`; nothing is written then. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_generator_config_default_sized(
    out: *mut physiinter_generator_config,
    size: usize,
) -> physiinter_status {
    guard("physiinter_generator_config_default_sized", || unsafe {
        super::boundary::defaults_out(out, size, "physiinter_generator_config", |v, n| v.struct_size = n)
    })
}

/// Load the ONNX Runtime library (once per process) and the model bundle. `config` may be NULL
/// for the defaults. On success `*out_generator` receives a new generator (free it with
/// `physiinter_generator_free`). A missing or wrong runtime library, or a missing or invalid
/// bundle, gives `PHYSIINTER_MODEL_ERROR` with the reason in the last error text. Takes about
/// a second; thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_generator_new(
    config: *const physiinter_generator_config,
    out_generator: *mut *const physiinter_generator,
) -> physiinter_status {
    guard("physiinter_generator_new", || {
        let out = unsafe { Out::new(out_generator, "out_generator") }?;
        let c = unsafe { options_in(config, "config") }?;
        let model_dir = if c.model_dir.is_null() {
            generator::default_model_dir()
        } else {
            unsafe { path_in(c.model_dir, "config->model_dir") }?.to_path_buf()
        };
        let ort_library = if c.ort_library.is_null() {
            None
        } else {
            Some(unsafe { path_in(c.ort_library, "config->ort_library") }?.to_path_buf())
        };
        let cfg = GeneratorConfig { ort_library, threads: c.threads as usize, ..GeneratorConfig::new(model_dir) };
        let g = Generator::new(&cfg)?;
        out.write(physiinter_generator::new_arc(GeneratorHandle {
            generator: Arc::new(g),
            last_error: Mutex::new(String::new()),
        }));
        Ok(())
    })
}

/// Write the default request into `*out` (`struct_size` set, `text` NULL, 5 s, the model's
/// persons, steps and guidance, seed 0, physics on, `from_rotations` 0).
/// Thread-safe.
///
/// Writes the library's full current struct (`sizeof` as this library defines it): a program built
/// against an older, smaller header would have memory past its struct overwritten. Kept for
/// programs already built; new code calls `physiinter_request_default_sized` — the header's macro
/// `physiinter_request_default(out)` does that with `sizeof *(out)`, so prefer the macro.
#[no_mangle]
pub unsafe extern "C" fn physiinter_request_default(out: *mut physiinter_request) -> physiinter_status {
    guard("physiinter_request_default", || {
        let out = unsafe { Out::new(out, "out") }?;
        out.write(physiinter_request::default());
        Ok(())
    })
}

/// Write the default request (see `physiinter_request_default`) into the caller's `*out`, which
/// holds `size` bytes — pass `sizeof *out` as the caller's header defines `physiinter_request` (the
/// macro `physiinter_request_default(out)` does). At most `size` bytes are written: the first
/// `min(size, sizeof)` bytes of the defaults, with `struct_size` set to that count, so a program
/// built against an older, smaller struct gets the fields it knows and nothing past them, and the
/// struct is then accepted as it is by the functions that read it (the fields it lacks get the
/// defaults); a larger `size` gets this library's whole struct (`struct_size` = this library's
/// size, the bytes beyond untouched). `out` NULL gives `PHYSIINTER_NULL_ARGUMENT`, a misaligned
/// `out` `PHYSIINTER_INVALID_ARGUMENT`, a `size` below 4 or ending inside a field (for a size below
/// this library's, not a multiple of the struct's alignment) `PHYSIINTER_INVALID_STRUCT_SIZE`;
/// nothing is written then. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_request_default_sized(
    out: *mut physiinter_request,
    size: usize,
) -> physiinter_status {
    guard("physiinter_request_default_sized", || unsafe {
        super::boundary::defaults_out(out, size, "physiinter_request", |v, n| v.struct_size = n)
    })
}

/// Generate one clip, blocking the calling thread. `progress` (may be NULL) is called on this
/// thread with `user_data`; returning 0 cancels (`PHYSIINTER_CANCELLED`). On success
/// `*out_clip` receives the clip (free with `physiinter_clip_free`) and, if `out_report` is not
/// NULL, `*out_report` the report (free with `physiinter_report_free`). Bad requests give
/// `PHYSIINTER_INVALID_ARGUMENT` / `PHYSIINTER_LIMIT_EXCEEDED`; the generator stays usable
/// after any failure. Thread-safe: several threads may generate on one generator.
#[no_mangle]
pub unsafe extern "C" fn physiinter_generate(
    generator: *const physiinter_generator,
    request: *const physiinter_request,
    progress: physiinter_progress_fn,
    user_data: *mut c_void,
    out_clip: *mut *const physiinter_clip,
    out_report: *mut *const physiinter_report,
) -> physiinter_status {
    guard("physiinter_generate", || {
        // Hold a reference for the whole call: a host thread freeing the generator meanwhile
        // only drops its own reference (no use after free).
        let h = unsafe { physiinter_generator::arc_clone(generator, "generator") }?;
        let out = unsafe { Out::new(out_clip, "out_clip") }?;
        let out_rep = unsafe { Out::optional(out_report, "out_report") }?;
        let req = unsafe { request_in(request) }?;
        let res = h.generator.generate(&req, |p| match progress {
            None => true,
            Some(cb) => {
                let cp = progress_to_c(p);
                // SAFETY: the callback and user_data come from the caller, who vouches for
                // them; `cp` lives for the duration of the call.
                unsafe { cb(&cp, user_data) != 0 }
            }
        });
        let (clip, report) = res.inspect_err(|e| *h.last_error.lock() = e.to_string())?;
        if let Some(o) = out_rep {
            o.write(physiinter_report::new_arc(report_json(&report)));
        }
        out.write(physiinter_clip::new_arc(clip));
        Ok(())
    })
}

/// Start a generation on a new worker thread and return at once with `*out_job` (free it with
/// `physiinter_job_free`). The request (including its text) is copied. Request errors that can
/// be seen at once (NULL or non-UTF-8 text, bad enum values) are returned here; all others
/// come from `physiinter_job_take`. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_generate_submit(
    generator: *const physiinter_generator,
    request: *const physiinter_request,
    out_job: *mut *const physiinter_job,
) -> physiinter_status {
    guard("physiinter_generate_submit", || {
        let out = unsafe { Out::new(out_job, "out_job") }?;
        let owner = unsafe { physiinter_generator::arc_clone(generator, "generator") }?;
        let req = unsafe { request_in(request) }?;
        let job = owner.generator.submit(req)?;
        out.write(physiinter_job::new_arc(JobHandle { job, owner }));
        Ok(())
    })
}

/// The job's progress (`*out_progress`) and whether it has finished (`*out_finished`, 1 or 0;
/// may be NULL). Never blocks; thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_job_poll(
    job: *const physiinter_job,
    out_progress: *mut physiinter_progress,
    out_finished: *mut u8,
) -> physiinter_status {
    guard("physiinter_job_poll", || {
        let j = unsafe { physiinter_job::arc_ref(job, "job") }?;
        let out = unsafe { Out::new(out_progress, "out_progress") }?;
        let fin = unsafe { Out::optional(out_finished, "out_finished") }?;
        // Read "finished" first: a finished job's progress is final.
        let finished = j.job.is_finished();
        out.write(progress_to_c(&j.job.progress()));
        if let Some(f) = fin {
            f.write(finished as u8);
        }
        Ok(())
    })
}

/// Ask the job to stop: it ends with `PHYSIINTER_CANCELLED` before its next denoising step.
/// Idempotent; never blocks; thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_job_cancel(job: *const physiinter_job) -> physiinter_status {
    guard("physiinter_job_cancel", || {
        let j = unsafe { physiinter_job::arc_ref(job, "job") }?;
        j.job.cancel();
        Ok(())
    })
}

fn take_into(
    res: crate::Result<(crate::Clip, Report)>,
    out: Out<*const physiinter_clip>,
    out_rep: Option<Out<*const physiinter_report>>,
) -> FfiResult<()> {
    let (clip, report) = res?;
    if let Some(o) = out_rep {
        o.write(physiinter_report::new_arc(report_json(&report)));
    }
    out.write(physiinter_clip::new_arc(clip));
    Ok(())
}

/// Take a finished job's result: `*out_clip` (and `*out_report` if not NULL) as in
/// `physiinter_generate`, or the job's error (`PHYSIINTER_CANCELLED` for a cancelled job).
/// An unfinished job gives `PHYSIINTER_INVALID_ARGUMENT` ("not finished") without waiting;
/// the result can be taken once. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_job_take(
    job: *const physiinter_job,
    out_clip: *mut *const physiinter_clip,
    out_report: *mut *const physiinter_report,
) -> physiinter_status {
    guard("physiinter_job_take", || {
        let j = unsafe { physiinter_job::arc_ref(job, "job") }?;
        let out = unsafe { Out::new(out_clip, "out_clip") }?;
        let out_rep = unsafe { Out::optional(out_report, "out_report") }?;
        match j.job.try_take() {
            None => Err(FfiError::invalid("the job has not finished; poll it with physiinter_job_poll")),
            Some(res) => take_into(res.inspect_err(|e| *j.owner.last_error.lock() = e.to_string()), out, out_rep),
        }
    })
}

/// Block until the job finishes, then take its result as `physiinter_job_take` does.
/// Thread-safe (another thread may cancel meanwhile).
#[no_mangle]
pub unsafe extern "C" fn physiinter_job_wait(
    job: *const physiinter_job,
    out_clip: *mut *const physiinter_clip,
    out_report: *mut *const physiinter_report,
) -> physiinter_status {
    guard("physiinter_job_wait", || {
        // Hold a reference while blocked: `physiinter_job_free` from another thread then
        // cancels the job and this call returns `PHYSIINTER_CANCELLED` (no use after free).
        let j = unsafe { physiinter_job::arc_clone(job, "job") }?;
        let out = unsafe { Out::new(out_clip, "out_clip") }?;
        let out_rep = unsafe { Out::optional(out_report, "out_report") }?;
        take_into(j.job.wait(), out, out_rep)
    })
}

/// Release the job. An unfinished job is cancelled and this call waits for its worker (at most
/// one denoising step, or the current post-processing stage). NULL is a no-op.
#[no_mangle]
pub unsafe extern "C" fn physiinter_job_free(job: *const physiinter_job) {
    guard_value("physiinter_job_free", (), || unsafe {
        // Cancel first: a `physiinter_job_wait` still holding the job must not wait for all of it.
        if let Ok(j) = physiinter_job::arc_ref(job, "job") {
            j.job.cancel();
        }
        physiinter_job::free_arc(job)
    })
}

/// Copy the report as one JSON object (UTF-8; keys as in `physiinter generate --json`:
/// `steps`, `frames`, `persons`, `timings`, `warnings`, `text_info`, …) into `buf`, with the
/// copy-out convention of `physiinter_status_message`. `before` holds the metrics of the
/// model's own clip, `after` those of the returned one (grounded, smoothed and mapped, as
/// requested), `ground_shift_mm` each person's vertical shift onto the floor and `mapping` the
/// tracker's report (null without physics). Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_report_json(
    report: *const physiinter_report,
    buf: *mut c_char,
    len: usize,
    out_written: *mut usize,
) -> physiinter_status {
    guard("physiinter_report_json", || {
        let r = unsafe { physiinter_report::arc_ref(report, "report") }?;
        unsafe { copy_str_out(r, buf, len, out_written) }
    })
}

/// Release a report. NULL is a no-op.
#[no_mangle]
pub unsafe extern "C" fn physiinter_report_free(report: *const physiinter_report) {
    guard_value("physiinter_report_free", (), || unsafe { physiinter_report::free_arc(report) })
}

/// Copy the message of the most recent failed generation on this generator (blocking or job)
/// into `buf` (copy-out convention of `physiinter_status_message`); empty if none failed.
/// Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_generator_last_error(
    generator: *const physiinter_generator,
    buf: *mut c_char,
    len: usize,
    out_written: *mut usize,
) -> physiinter_status {
    guard("physiinter_generator_last_error", || {
        let h = unsafe { physiinter_generator::arc_ref(generator, "generator") }?;
        let msg = h.last_error.lock().clone();
        unsafe { copy_str_out(&msg, buf, len, out_written) }
    })
}

/// Release the caller's reference to the generator. NULL is a no-op. Jobs still running keep
/// the model loaded until they are freed.
#[no_mangle]
pub unsafe extern "C" fn physiinter_generator_free(generator: *const physiinter_generator) {
    guard_value("physiinter_generator_free", (), || unsafe { physiinter_generator::free_arc(generator) })
}
