//! Non-blocking generation: a [`Job`] runs one request on its own worker thread; the host polls
//! its progress, may cancel it, and takes the result when it is finished.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

use parking_lot::{Condvar, Mutex};

use super::{Generator, Progress, Report, Request, Stage};
use crate::error::{Error, Result};
use crate::motion::Clip;

/// Where a job is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobState {
    /// Still running (or queued).
    Running,
    /// Finished; the result is waiting to be taken.
    Finished,
    /// The result was taken.
    Taken,
}

struct Shared {
    progress: Mutex<Progress>,
    cancel: AtomicBool,
    result: Mutex<Option<Result<(Clip, Report)>>>,
    finished: AtomicBool,
    taken: AtomicBool,
    done_cv: Condvar,
}

/// A running or finished generation (see [`Generator::submit`]). `Send + Sync`; dropping an
/// unfinished job cancels it and waits for the worker (at most one denoising step).
pub struct Job {
    shared: Arc<Shared>,
    thread: Mutex<Option<JoinHandle<()>>>,
}

impl std::fmt::Debug for Job {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Job").field("state", &self.state()).field("progress", &self.progress()).finish()
    }
}

impl Generator {
    /// Starts `req` on a new worker thread and returns at once. The progress callback of the
    /// blocking call is replaced by [`Job::progress`] and [`Job::cancel`].
    pub fn submit(self: &Arc<Self>, req: Request) -> Result<Job> {
        let shared = Arc::new(Shared {
            progress: Mutex::new(Progress { stage: Stage::Queued, step: 0, total_steps: 0, fraction: 0.0 }),
            cancel: AtomicBool::new(false),
            result: Mutex::new(None),
            finished: AtomicBool::new(false),
            taken: AtomicBool::new(false),
            done_cv: Condvar::new(),
        });
        let gen = Arc::clone(self);
        let sh = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("physiinter-generate".into())
            .spawn(move || {
                let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    gen.generate(&req, |p| {
                        *sh.progress.lock() = *p;
                        !sh.cancel.load(Ordering::Relaxed)
                    })
                }));
                let res = run.unwrap_or_else(|_| Err(Error::Runtime("generation panicked".into())));
                {
                    let mut pr = sh.progress.lock();
                    pr.stage = Stage::Done;
                    if res.is_ok() {
                        pr.fraction = 1.0;
                    }
                }
                *sh.result.lock() = Some(res);
                sh.finished.store(true, Ordering::Release);
                let _g = sh.result.lock();
                sh.done_cv.notify_all();
            })
            .map_err(|e| Error::Runtime(format!("cannot start a worker thread: {e}")))?;
        Ok(Job { shared, thread: Mutex::new(Some(thread)) })
    }
}

impl Job {
    /// The latest progress.
    pub fn progress(&self) -> Progress {
        *self.shared.progress.lock()
    }

    /// Running, finished, or taken.
    pub fn state(&self) -> JobState {
        if self.shared.taken.load(Ordering::Acquire) {
            JobState::Taken
        } else if self.shared.finished.load(Ordering::Acquire) {
            JobState::Finished
        } else {
            JobState::Running
        }
    }

    /// Whether the worker has finished (result available or taken).
    pub fn is_finished(&self) -> bool {
        self.shared.finished.load(Ordering::Acquire)
    }

    /// Asks the job to stop; it ends with [`Error::Cancelled`] before its next denoising step
    /// (a job already past denoising finishes its current stage first). Idempotent.
    pub fn cancel(&self) {
        self.shared.cancel.store(true, Ordering::Relaxed);
    }

    /// The result if the job has finished, else `None`. The result can be taken once; later
    /// calls return an [`Error::InvalidArgument`] saying so.
    pub fn try_take(&self) -> Option<Result<(Clip, Report)>> {
        if !self.is_finished() {
            return None;
        }
        self.join();
        let r = self.shared.result.lock().take();
        match r {
            Some(r) => {
                self.shared.taken.store(true, Ordering::Release);
                Some(r)
            }
            None => Some(Err(Error::invalid("the job's result was already taken"))),
        }
    }

    /// Blocks until the job finishes and takes its result.
    pub fn wait(&self) -> Result<(Clip, Report)> {
        {
            let mut g = self.shared.result.lock();
            while !self.shared.finished.load(Ordering::Acquire) {
                self.shared.done_cv.wait(&mut g);
            }
        }
        self.try_take().unwrap_or_else(|| Err(Error::Runtime("job finished without a result".into())))
    }

    fn join(&self) {
        if let Some(t) = self.thread.lock().take() {
            let _ = t.join();
        }
    }
}

impl Drop for Job {
    fn drop(&mut self) {
        self.cancel();
        self.join();
    }
}
