//! Reliability: load. One generator shared by 4 threads issuing requests at once gives the
//! same clips as sequential calls with the same seeds; the job queue under 100 queued jobs
//! with random cancels (Rust API and C ABI) ends every job as finished-with-the-right-clip or
//! cancelled, and leaves the generator usable.

mod common;
mod reliability_common;

use std::sync::Arc;

use physiinter::ffi::clip::*;
use physiinter::ffi::generator::*;
use physiinter::ffi::*;
use physiinter::Error;
use common::Rng;
use reliability_common::*;

const PROMPTS: [&str; 4] = ["two people shake hands", "two people spar", "one pushes the other", "two people dance"];

#[test]
fn four_threads_share_one_generator_and_match_sequential_calls() {
    let g = generator();
    let reqs: Vec<_> = (0..12u64).map(|i| req(PROMPTS[i as usize % 4], 16 + 4 * (i as usize % 3), 1000 + i, 3)).collect();
    let sequential: Vec<Vec<f32>> = reqs.iter().map(|r| g.generate(r, |_| true).unwrap().0.data().to_vec()).collect();
    let barrier = Arc::new(std::sync::Barrier::new(4));
    let threads: Vec<_> = (0..4)
        .map(|t| {
            let (g, b, reqs) = (g.clone(), barrier.clone(), reqs.clone());
            std::thread::spawn(move || {
                b.wait(); // all four start at once
                // Thread t takes requests t, t+4, t+8, in a different order per thread.
                let mut mine: Vec<usize> = (t..12).step_by(4).collect();
                if t % 2 == 1 {
                    mine.reverse();
                }
                mine.into_iter().map(|i| (i, g.generate(&reqs[i], |_| true).unwrap().0.data().to_vec())).collect::<Vec<_>>()
            })
        })
        .collect();
    let mut n = 0;
    for t in threads {
        for (i, data) in t.join().unwrap() {
            assert!(data == sequential[i], "request {i}: concurrent result differs from the sequential one");
            n += 1;
        }
    }
    assert_eq!(n, 12);
}

#[test]
fn hundred_queued_jobs_with_random_cancels() {
    let g = generator();
    let mut rng = Rng(42);
    let reqs: Vec<_> = (0..100u64).map(|i| req(PROMPTS[i as usize % 4], 16, i, 2 + (i % 3) as usize)).collect();
    let jobs: Vec<_> = reqs.iter().map(|r| g.submit(r.clone()).unwrap()).collect();
    let mut cancelled = vec![false; 100];
    for (i, j) in jobs.iter().enumerate() {
        if rng.next() % 3 == 0 {
            j.cancel();
            cancelled[i] = true;
        }
        if rng.next() % 10 == 0 {
            std::thread::yield_now();
        }
    }
    let (mut ok, mut cancel) = (0, 0);
    for (i, j) in jobs.iter().enumerate() {
        match j.wait() {
            Ok((clip, rep)) => {
                // A cancel can come after the last step: then the job finishes normally.
                assert_eq!(rep.seed, i as u64);
                let expect = g.generate(&reqs[i], |_| true).unwrap().0;
                assert!(clip.data() == expect.data(), "job {i} differs from the blocking call");
                ok += 1;
            }
            Err(Error::Cancelled) => {
                assert!(cancelled[i], "job {i} was cancelled without a cancel");
                cancel += 1;
            }
            Err(e) => panic!("job {i}: unexpected error {e}"),
        }
        assert!(j.is_finished());
    }
    assert_eq!(ok + cancel, 100);
    let asked = cancelled.iter().filter(|&&c| c).count();
    eprintln!("100 jobs: {ok} finished, {cancel} cancelled ({asked} cancel requests)");
    assert!(ok >= 100 - asked);
    // Dropping the remaining handles (results already taken) and a fresh request still work.
    drop(jobs);
    assert!(g.generate(&req("two people wave", 16, 1, 2), |_| true).is_ok());
}

#[test]
fn hundred_c_jobs_cancelled_polled_and_freed_from_two_threads() {
    let (st, g) = c_generator_new(&bundle_dir(), None);
    assert_eq!(st, PHYSIINTER_OK, "{}", last_error());
    let mut rng = Rng(7);
    let mut texts = Vec::new();
    let mut jobs = Vec::new();
    for i in 0..100u64 {
        let (r, t) = c_request(PROMPTS[i as usize % 4], 16, i, 2);
        texts.push(t);
        let mut job = std::ptr::null();
        assert_eq!(unsafe { physiinter_generate_submit(g, &r, &mut job) }, PHYSIINTER_OK);
        jobs.push(SendPtr(job));
    }
    // A second host thread cancels a random third of the jobs while this one polls.
    let to_cancel: Vec<_> = jobs.iter().copied().filter(|_| rng.next() % 3 == 0).collect();
    let canceller = std::thread::spawn(move || {
        for j in to_cancel {
            assert_eq!(unsafe { physiinter_job_cancel(j.0) }, PHYSIINTER_OK);
        }
    });
    let mut prog = std::mem::MaybeUninit::<physiinter_progress>::zeroed();
    for j in &jobs {
        let mut fin = 9u8;
        assert_eq!(unsafe { physiinter_job_poll(j.0, prog.as_mut_ptr(), &mut fin) }, PHYSIINTER_OK);
        assert!(fin <= 1);
    }
    canceller.join().unwrap();
    let (mut ok, mut cancelled) = (0, 0);
    for (i, j) in jobs.iter().enumerate() {
        // Free every fifth job unwaited (free cancels and joins); wait for the others.
        if i % 5 == 0 {
            unsafe { physiinter_job_free(j.0) };
            continue;
        }
        let mut clip = std::ptr::null();
        match unsafe { physiinter_job_wait(j.0, &mut clip, std::ptr::null_mut()) } {
            PHYSIINTER_OK => {
                let mut f = 0u32;
                assert_eq!(unsafe { physiinter_clip_frames(clip, &mut f) }, PHYSIINTER_OK);
                assert_eq!(f, 16);
                unsafe { physiinter_clip_free(clip) };
                ok += 1;
            }
            PHYSIINTER_CANCELLED => {
                assert!(clip.is_null());
                cancelled += 1;
            }
            st => panic!("job {i}: status {st:?}"),
        }
        unsafe { physiinter_job_free(j.0) };
    }
    eprintln!("C jobs: {ok} finished, {cancelled} cancelled, 20 freed unwaited");
    assert_eq!(ok + cancelled, 80);
    unsafe { physiinter_generator_free(g) };
}
