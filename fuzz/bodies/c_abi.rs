//! Fuzz target: the C ABI entry points driven with random arguments — NULLs, handles of the
//! wrong type, junk memory where a handle is expected, buffer lengths (short, zero, size
//! queries), out-of-range enum/flag values, struct sizes that are too small, too large or cut
//! through a field, NaN/Inf floats, non-UTF-8 strings. Pointers are always ones the caller
//! could legally pass (NULL, a live object, or readable memory of the claimed size): passing a
//! dangling pointer is the caller's undefined behaviour and not fuzzed.
//!
//! Every call must return a status (never crash, never panic: libFuzzer aborts on any panic,
//! even one the boundary guard would catch), out-parameters must be untouched on failure, and
//! the handles it creates are freed again (LeakSanitizer checks).
//!
//! Shared by the cargo-fuzz target `fuzz/fuzz_targets/c_abi.rs` and the CI replay
//! `tests/reliability_fuzz.rs`.
use std::ffi::{c_char, c_void, CString};
use std::path::PathBuf;
use std::sync::OnceLock;

use physiinter::ffi::clip::*;
use physiinter::ffi::generator::*;
use physiinter::ffi::*;

/// The fuzz input, read front to back; zeros when it runs out.
struct Input<'a>(&'a [u8]);
impl Input<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, r)) => {
                self.0 = r;
                b
            }
            None => 0,
        }
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn u64(&mut self) -> u64 {
        self.u32() as u64 | (self.u32() as u64) << 32
    }
    fn f32(&mut self) -> f32 {
        match self.u8() % 6 {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => f32::NEG_INFINITY,
            3 => -1.0,
            4 => (self.u8() as f32) * 0.5,
            _ => f32::from_bits(self.u32()),
        }
    }
    fn bytes(&mut self, max: usize) -> &[u8] {
        let n = (self.u8() as usize).min(max).min(self.0.len());
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        a
    }
}

struct Fixtures {
    dir: PathBuf,
    bvh: CString,
    clip: *const physiinter_clip,
    generator: *const physiinter_generator,
}
unsafe impl Send for Fixtures {}
unsafe impl Sync for Fixtures {}

const SMALL_BVH: &str = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT LeftUpLeg\n {\n  OFFSET 1 -2 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 10 0 0 0 0 0 0 0\n0 10 1 5 0 0 0 10 0\n";

fn fixtures() -> &'static Fixtures {
    static F: OnceLock<Fixtures> = OnceLock::new();
    F.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("physiinter-fuzz-abi-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let d = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let root = if d.ends_with("fuzz") { d.parent().unwrap() } else { d };
        let cmu = root.join("../shared/data/cmu/22_25.bvh");
        let bvh_path = match std::fs::read_to_string(&cmu) {
            // A real CMU file, cut to 8 frames so a load stays cheap.
            Ok(t) => {
                let mut out = String::new();
                let mut frames = None;
                for line in t.lines() {
                    match frames {
                        None if line.starts_with("Frames:") => out.push_str("Frames: 8\n"),
                        None => {
                            if line.starts_with("Frame Time") {
                                frames = Some(0)
                            }
                            out.push_str(line);
                            out.push('\n');
                        }
                        Some(n) if n < 8 => {
                            out.push_str(line);
                            out.push('\n');
                            frames = Some(n + 1)
                        }
                        Some(_) => break,
                    }
                }
                out
            }
            Err(_) => SMALL_BVH.to_string(),
        };
        let p = dir.join("small.bvh");
        std::fs::write(&p, bvh_path).unwrap();
        let bvh = CString::new(p.to_str().unwrap()).unwrap();
        let mut clip = std::ptr::null();
        let paths = [bvh.as_ptr()];
        let st = unsafe { physiinter_clip_load_bvh(paths.as_ptr(), 1, std::ptr::null(), &mut clip) };
        assert_eq!(st, PHYSIINTER_OK, "the fixture BVH must load");
        // A real generator if the runtime and the random-weight bundle are present.
        let bundle = std::env::var("PHYSIINTER_FUZZ_BUNDLE")
            .unwrap_or_else(|_| root.join("models/tiny-random").to_string_lossy().into_owned());
        let model = CString::new(bundle).unwrap();
        let mut cfg = physiinter_generator_config::default();
        cfg.model_dir = model.as_ptr();
        cfg.threads = 1;
        let mut generator = std::ptr::null();
        if unsafe { physiinter_generator_new(&cfg, &mut generator) } != PHYSIINTER_OK {
            generator = std::ptr::null();
        }
        Fixtures { dir, bvh, clip, generator }
    })
}

/// Readable memory that is not a handle (the tag check must reject it).
static JUNK: [u64; 16] = [0x5048_5949_0000_0000; 16];

fn clip_arg(inp: &mut Input, f: &Fixtures, own: &[*const physiinter_clip]) -> *const physiinter_clip {
    match inp.u8() % 5 {
        0 => std::ptr::null(),
        1 => f.clip,
        2 if !own.is_empty() => own[inp.u8() as usize % own.len()],
        3 => JUNK.as_ptr() as *const physiinter_clip,
        4 if !f.generator.is_null() => f.generator as *const physiinter_clip, // wrong handle type
        _ => f.clip,
    }
}

unsafe extern "C" fn cancel_at(p: *const physiinter_progress, user: *mut c_void) -> u8 {
    // Continue while fewer than `*user` calls were made (at most 2: keeps runs short).
    let n = unsafe { &mut *(user as *mut u32) };
    assert!(!p.is_null());
    let go = *n > 0;
    *n = n.saturating_sub(1);
    go as u8
}

/// A status is one of the documented codes, with a message.
fn check_status(st: physiinter_status) {
    let mut n = 0usize;
    assert_eq!(unsafe { physiinter_status_message(st as u32, std::ptr::null_mut(), 0, &mut n) }, PHYSIINTER_OK);
    assert!(n > 0);
    assert_ne!(st, PHYSIINTER_PANIC, "a call panicked");
}

/// Run one fuzz input (panics on a finding).
pub fn run(data: &[u8]) {
    let f = fixtures();
    let mut inp = Input(data);
    let mut own: Vec<*const physiinter_clip> = Vec::new();
    let mut jobs: Vec<*const physiinter_job> = Vec::new();
    for _ in 0..16 {
        if inp.0.is_empty() {
            break;
        }
        match inp.u8() % 14 {
            0 => {
                let mut buf = [0x55 as c_char; 64];
                let len = inp.u8() as usize % 65;
                let mut n = 7usize;
                let (bp, np) = match inp.u8() % 3 {
                    0 => (std::ptr::null_mut(), &mut n as *mut usize),
                    1 => (buf.as_mut_ptr(), std::ptr::null_mut()),
                    _ => (buf.as_mut_ptr(), &mut n as *mut usize),
                };
                let st = unsafe { physiinter_status_message(inp.u32() % 300, bp, len, np) };
                check_status(st);
                if st != PHYSIINTER_OK {
                    assert_eq!(n, 7, "out_written changed on failure");
                }
                let st = unsafe { physiinter_last_error_message(bp, len, np) };
                check_status(st);
            }
            1 => {
                // Load from 0..3 paths of different kinds, with random options.
                let n = inp.u8() as usize % 4;
                let mut keep = Vec::new();
                let mut ptrs: Vec<*const c_char> = Vec::new();
                for _ in 0..n {
                    match inp.u8() % 5 {
                        0 => ptrs.push(std::ptr::null()),
                        1 => ptrs.push(f.bvh.as_ptr()),
                        2 => {
                            let p = f.dir.join(format!("junk{}.bvh", keep.len()));
                            std::fs::write(&p, inp.bytes(200)).unwrap();
                            keep.push(CString::new(p.to_str().unwrap()).unwrap());
                            ptrs.push(keep.last().unwrap().as_ptr());
                        }
                        3 => {
                            keep.push(CString::new(inp.bytes(16).iter().map(|&b| b.max(1)).collect::<Vec<u8>>()).unwrap());
                            ptrs.push(keep.last().unwrap().as_ptr());
                        }
                        _ => ptrs.push(c"/nonexistent/x.bvh".as_ptr()),
                    }
                }
                let mut opts = [0u32; 8];
                let optp = match inp.u8() % 3 {
                    0 => std::ptr::null(),
                    _ => {
                        opts[0] = match inp.u8() % 4 {
                            0 => std::mem::size_of::<physiinter_bvh_options>() as u32,
                            1 => inp.u32() % 40,
                            2 => inp.u32(),
                            _ => 32,
                        };
                        opts[1] = inp.f32().to_bits();
                        opts[2] = inp.f32().to_bits();
                        opts[3] = inp.u32();
                        opts.as_ptr() as *const physiinter_bvh_options
                    }
                };
                let paths = if inp.u8() % 8 == 0 { std::ptr::null() } else { ptrs.as_ptr() };
                let mut out: *const physiinter_clip = std::ptr::null();
                let outp = if inp.u8() % 8 == 0 { std::ptr::null_mut() } else { &mut out as *mut _ };
                let st = unsafe { physiinter_clip_load_bvh(paths, n, optp, outp) };
                check_status(st);
                if st == PHYSIINTER_OK {
                    assert!(!out.is_null());
                    own.push(out);
                } else {
                    assert!(out.is_null(), "out_clip written on failure");
                }
            }
            2 => {
                let c = clip_arg(&mut inp, f, &own);
                let name: String = inp.bytes(12).iter().map(|b| (b'a' + b % 26) as char).collect();
                let prefix = CString::new(f.dir.join(format!("out_{name}")).to_str().unwrap()).unwrap();
                let pp = if inp.u8() % 6 == 0 { std::ptr::null() } else { prefix.as_ptr() };
                let mut n = 99usize;
                let np = if inp.u8() % 2 == 0 { std::ptr::null_mut() } else { &mut n as *mut usize };
                let st = unsafe { physiinter_clip_save_bvh(c, pp, np) };
                check_status(st);
                if st != PHYSIINTER_OK {
                    assert_eq!(n, 99);
                }
            }
            3 => {
                let c = clip_arg(&mut inp, f, &own);
                let mut u = 77u32;
                let mut fl = 77.0f32;
                let null = inp.u8() % 4 == 0;
                let st = unsafe {
                    match inp.u8() % 3 {
                        0 => physiinter_clip_persons(c, if null { std::ptr::null_mut() } else { &mut u }),
                        1 => physiinter_clip_frames(c, if null { std::ptr::null_mut() } else { &mut u }),
                        _ => physiinter_clip_fps(c, if null { std::ptr::null_mut() } else { &mut fl }),
                    }
                };
                check_status(st);
                if st != PHYSIINTER_OK {
                    assert_eq!((u, fl), (77, 77.0));
                }
            }
            4 => {
                let c = clip_arg(&mut inp, f, &own);
                let cap = (inp.u32() % 4096) as usize;
                let mut buf = vec![0.5f32; cap];
                let (bp, len) = match inp.u8() % 4 {
                    0 => (std::ptr::null_mut(), 0),
                    1 => (std::ptr::null_mut(), inp.u32() as usize), // NULL with a length: rejected
                    2 => (buf.as_mut_ptr(), inp.u32() as usize % (cap + 1)),
                    _ => (buf.as_mut_ptr(), cap),
                };
                let mut n = 5usize;
                let np = if inp.u8() % 5 == 0 { std::ptr::null_mut() } else { &mut n as *mut usize };
                let rot = inp.u8() % 2 == 0;
                let st = unsafe {
                    if rot {
                        physiinter_clip_rotations(c, bp, len, np)
                    } else {
                        physiinter_clip_positions(c, bp, len, np)
                    }
                };
                check_status(st);
                if st == PHYSIINTER_OK && !bp.is_null() {
                    assert!(n <= len);
                    assert!(buf[..n].iter().all(|v| v.is_finite()));
                } else if st != PHYSIINTER_OK {
                    assert_eq!(n, 5);
                    assert!(buf.iter().all(|&v| v == 0.5), "buffer written on failure");
                }
            }
            5 => {
                // Free one of our clips, NULL, junk, or a wrong-type handle (all must be safe).
                match inp.u8() % 4 {
                    0 if !own.is_empty() => {
                        let i = inp.u8() as usize % own.len();
                        unsafe { physiinter_clip_free(own.swap_remove(i)) }
                    }
                    1 => unsafe { physiinter_clip_free(JUNK.as_ptr() as *const physiinter_clip) },
                    2 => unsafe { physiinter_report_free(f.clip as *const physiinter_report) },
                    _ => unsafe { physiinter_clip_free(std::ptr::null()) },
                }
            }
            6 => unsafe {
                check_status(physiinter_bvh_options_default(std::ptr::null_mut()));
                check_status(physiinter_request_default(std::ptr::null_mut()));
                check_status(physiinter_generator_config_default(std::ptr::null_mut()));
                assert!(!physiinter::ffi::version::physiinter_version().is_null());
            },
            7 => {
                // Generator construction with bad configurations (never a valid one: slow).
                let mut cfg = [0u64; 6];
                cfg[0] = match inp.u8() % 3 {
                    0 => std::mem::size_of::<physiinter_generator_config>() as u64,
                    1 => inp.u32() as u64 % 40,
                    _ => inp.u32() as u64,
                } | (inp.u32() as u64 % 100) << 32;
                let junk = f.dir.join("junk.so");
                std::fs::write(&junk, inp.bytes(64)).unwrap();
                let junk = CString::new(junk.to_str().unwrap()).unwrap();
                let strs = [c"".as_ptr(), c"relative/lib.so".as_ptr(), junk.as_ptr(), c"/nonexistent".as_ptr()];
                cfg[1] = strs[inp.u8() as usize % 4] as u64; // model_dir: never a real bundle given here
                cfg[2] = if inp.u8() % 2 == 0 { 0 } else { strs[inp.u8() as usize % 4] as u64 };
                let mut out = std::ptr::null();
                let st = unsafe {
                    physiinter_generator_new(cfg.as_ptr() as *const physiinter_generator_config, &mut out)
                };
                check_status(st);
                if st == PHYSIINTER_OK {
                    // A struct_size of at most 8 leaves model_dir at its default: a real bundle.
                    assert!(cfg[0] as u32 <= 8 || cfg[0] as u32 >= 16, "{:#x}", cfg[0]);
                    unsafe { physiinter_generator_free(out) };
                } else {
                    assert!(out.is_null());
                }
            }
            op @ (8..=12) => {
                // A generation request with random fields; the progress callback cancels after
                // at most 2 calls so a valid request stays cheap.
                let g = match inp.u8() % 4 {
                    0 => std::ptr::null(),
                    1 => JUNK.as_ptr() as *const physiinter_generator,
                    2 => f.clip as *const physiinter_generator,
                    _ => f.generator,
                };
                let text = CString::new(inp.bytes(40).iter().map(|&b| b.max(1)).collect::<Vec<u8>>()).unwrap();
                let mut req = [0u64; 8];
                {
                    let r = unsafe { &mut *(req.as_mut_ptr() as *mut physiinter_request) };
                    *r = physiinter_request::default();
                    r.text = match inp.u8() % 4 {
                        0 => std::ptr::null(),
                        1 => c"two people shake hands".as_ptr(),
                        _ => text.as_ptr(),
                    };
                    if inp.u8() % 2 == 0 {
                        r.struct_size = inp.u32() % 64;
                    }
                    r.persons = inp.u32() % 4;
                    r.seconds = if inp.u8() % 2 == 0 { 0.0 } else { inp.f32() };
                    r.frames = if inp.u8() % 2 == 0 { 0 } else { inp.u32() % 400 };
                    r.seed = inp.u64();
                    r.steps = inp.u32() % 4;
                    r.guidance = inp.f32();
                    r.physics = inp.u8() % 3;
                    r.from_rotations = inp.u8() % 3;
                    r.keep_model_height = inp.u8() % 3;
                    r.keep_model_jitter = inp.u8() % 3;
                    if inp.u8() % 4 == 0 {
                        r.reserved[inp.u8() as usize % r.reserved.len()] = inp.u8();
                    }
                }
                let reqp = if inp.u8() % 8 == 0 { std::ptr::null() } else { req.as_ptr() as *const physiinter_request };
                if op < 11 || g.is_null() {
                    let mut calls: u32 = inp.u8() as u32 % 3;
                    let mut clip = std::ptr::null();
                    let mut rep = std::ptr::null();
                    let st = unsafe {
                        physiinter_generate(g, reqp, Some(cancel_at), &mut calls as *mut u32 as *mut c_void, &mut clip, &mut rep)
                    };
                    check_status(st);
                    if st == PHYSIINTER_OK {
                        unsafe {
                            physiinter_clip_free(clip);
                            physiinter_report_free(rep);
                        }
                    } else {
                        assert!(clip.is_null() && rep.is_null());
                    }
                } else {
                    let mut job = std::ptr::null();
                    let st = unsafe { physiinter_generate_submit(g, reqp, &mut job) };
                    check_status(st);
                    if st == PHYSIINTER_OK {
                        unsafe { physiinter_job_cancel(job) };
                        jobs.push(job);
                    } else {
                        assert!(job.is_null());
                    }
                }
            }
            _ => {
                // Job calls: poll/take/wait/free on our jobs, NULL, or wrong handles.
                let j = match inp.u8() % 3 {
                    0 if !jobs.is_empty() => jobs[inp.u8() as usize % jobs.len()],
                    1 => f.clip as *const physiinter_job,
                    _ => std::ptr::null(),
                };
                let mut prog = std::mem::MaybeUninit::<physiinter_progress>::zeroed();
                let mut fin = 9u8;
                let mut clip = std::ptr::null();
                let st = unsafe {
                    match inp.u8() % 3 {
                        0 => physiinter_job_poll(j, prog.as_mut_ptr(), &mut fin),
                        1 => physiinter_job_take(j, &mut clip, std::ptr::null_mut()),
                        _ => physiinter_job_wait(j, &mut clip, std::ptr::null_mut()),
                    }
                };
                check_status(st);
                if !clip.is_null() {
                    unsafe { physiinter_clip_free(clip) };
                }
            }
        }
    }
    for c in own {
        unsafe { physiinter_clip_free(c) };
    }
    for j in jobs {
        unsafe { physiinter_job_free(j) };
    }
}
