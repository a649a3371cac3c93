//! Integration tests of the generator runtime against a random-weight bundle exported by
//! `python3 -m training.export --random` and the real ONNX Runtime library (found the same way
//! the library finds it: `$PHYSIINTER_ORT_LIB`, then `.ort/libonnxruntime.so` from
//! `scripts/setup.sh`).

mod common;

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use common::{bundle_copy, bundle_dir, edit_manifest, replace};
use physiinter::generator::{self, Generator, GeneratorConfig, Reconstruction, Request};
use physiinter::{Clip, Error, Skeleton};

fn generator() -> Arc<Generator> {
    static GEN: OnceLock<Arc<Generator>> = OnceLock::new();
    GEN.get_or_init(|| {
        let cfg = GeneratorConfig { threads: 2, ..GeneratorConfig::new(bundle_dir()) };
        Arc::new(Generator::new(&cfg).unwrap_or_else(|e| panic!("cannot load the test bundle: {e}")))
    })
    .clone()
}

fn req(text: &str, frames: usize, seed: u64) -> Request {
    Request { frames: Some(frames), seed, steps: Some(4), physics: false, ..Request::new(text) }
}

fn gen_ok(g: &Generator, r: &Request) -> (Clip, generator::Report) {
    g.generate(r, |_| true).unwrap_or_else(|e| panic!("generation failed: {e}"))
}

fn open(dir: &Path) -> physiinter::Result<Generator> {
    Generator::new(&GeneratorConfig { threads: 1, ..GeneratorConfig::new(dir) })
}

fn still_usable() {
    let (clip, _) = gen_ok(&generator(), &req("two people wave", 16, 1));
    assert_eq!(clip.frames(), 16);
}

#[test]
fn same_seed_same_clip_different_seed_different_clip() {
    let g = generator();
    let (a, ra) = gen_ok(&g, &req("two people shake hands", 40, 11));
    let (b, _) = gen_ok(&g, &req("two people shake hands", 40, 11));
    let (c, _) = gen_ok(&g, &req("two people shake hands", 40, 12));
    assert_eq!(a.data(), b.data(), "same request and seed must give the same clip");
    assert_ne!(a.data(), c.data(), "a different seed must give a different clip");
    let diff = a.data().iter().zip(c.data()).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    assert!(diff > 1e-3, "seeds 11 and 12 differ only by {diff}");
    assert_eq!(ra.steps, 4);
    assert_eq!(ra.seed, 11);
}

#[test]
fn clip_has_requested_shape_and_is_consistent() {
    let g = generator();
    let sk = Skeleton::standard();
    // 45 is not a multiple of frames_per_token (4): the model runs 48 frames, the clip has 45.
    for how in [Reconstruction::Positions, Reconstruction::Rotations] {
        let r = Request { reconstruction: how, ..req("one person pushes the other", 45, 3) };
        let (clip, rep) = gen_ok(&g, &r);
        assert_eq!((clip.persons(), clip.frames()), (2, 45));
        assert_eq!(clip.fps(), g.manifest().fps);
        assert!(clip.data().iter().all(|v| v.is_finite()));
        let (max, _) = clip.consistency(&sk);
        assert!(max < 2e-3, "{how:?}: positions and FK of rotations differ by up to {max} m");
        assert_eq!((rep.persons, rep.frames), (2, 45));
        assert!(rep.raw_pos_rot_mpjpe_mm.is_finite() && rep.raw_pos_rot_mpjpe_mm >= 0.0);
        assert_eq!(clip.text.as_deref(), Some("one person pushes the other"));
    }
    // Length in seconds at the model's fps.
    let r = Request { frames: None, seconds: Some(1.0), ..req("two people dance", 1, 3) };
    let (clip, _) = gen_ok(&g, &r);
    assert_eq!(clip.frames(), 30);
}

#[test]
fn fewer_persons_keeps_the_first() {
    let g = generator();
    let two = gen_ok(&g, &req("two people hug", 20, 5)).0;
    let one = gen_ok(&g, &Request { persons: Some(1), ..req("two people hug", 20, 5) }).0;
    assert_eq!(one.persons(), 1);
    assert_eq!(one.data(), two.select_persons(&[0]).unwrap().data());
}

#[test]
fn guidance_and_text_change_the_output() {
    let g = generator();
    let a = gen_ok(&g, &req("two people shake hands", 20, 9)).0;
    let b = gen_ok(&g, &req("a person kicks the other", 20, 9)).0;
    let c = gen_ok(&g, &Request { guidance: Some(1.0), ..req("two people shake hands", 20, 9) }).0;
    assert_ne!(a.data(), b.data(), "the prompt must condition the output");
    assert_ne!(a.data(), c.data(), "guidance must change the output");
}

#[test]
fn text_embeddings_are_cached() {
    let g = generator();
    let text = "two people toss a ball back and forth";
    let (_, r1) = gen_ok(&g, &req(text, 16, 1));
    let (_, r2) = gen_ok(&g, &req(&format!("  {text} "), 16, 1));
    assert!(!r1.text_info.cached || r2.text_info.cached);
    assert!(r2.text_info.cached, "the second identical prompt must hit the cache");
    assert_eq!(r1.text_info.tokens, r2.text_info.tokens);
}

#[test]
fn cancel_stops_within_one_step() {
    let g = generator();
    let mut seen = Vec::new();
    let r = Request { steps: Some(8), ..req("two people fight", 32, 2) };
    let res = g.generate(&r, |p| {
        if p.stage == generator::Stage::Denoise {
            seen.push(p.step);
        }
        p.step < 3
    });
    assert!(matches!(res, Err(Error::Cancelled)), "expected cancellation, got {res:?}");
    assert_eq!(seen, vec![0, 1, 2, 3], "no denoising step may run after the callback cancels");
    still_usable();
}

#[test]
fn job_runs_cancels_and_matches_blocking() {
    let g = generator();
    let r = req("two people greet each other", 24, 21);
    let job = g.submit(r.clone()).unwrap();
    let (clip, rep) = job.wait().unwrap();
    assert_eq!(clip.data(), gen_ok(&g, &r).0.data(), "job and blocking call must agree");
    assert_eq!(rep.frames, 24);
    assert!(job.is_finished());
    assert_eq!(job.progress().fraction, 1.0);
    assert!(matches!(job.try_take(), Some(Err(Error::InvalidArgument(_)))), "result is taken once");

    // A long job, cancelled once it has started denoising.
    let long = Request { steps: Some(1000), frames: Some(300), ..req("two people dance", 1, 4) };
    let job = g.submit(long).unwrap();
    let t0 = std::time::Instant::now();
    while job.progress().step < 1 {
        assert!(t0.elapsed().as_secs() < 60, "the job did not start");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let at_cancel = job.progress().step;
    job.cancel();
    let res = job.wait();
    assert!(matches!(res, Err(Error::Cancelled)), "expected cancellation, got {res:?}");
    let after = job.progress().step;
    assert!(after <= at_cancel + 1, "cancelled at step {at_cancel}, but the job reached step {after}");
    assert!(after < 1000);
    // Dropping an unfinished job cancels it without hanging.
    drop(g.submit(Request { steps: Some(1000), ..req("two people dance", 300, 4) }).unwrap());
    still_usable();
}

#[test]
fn one_generator_many_threads() {
    let g = generator();
    let expect: Vec<Vec<f32>> =
        (0..3).map(|s| gen_ok(&g, &req("two people spar", 20, 100 + s)).0.data().to_vec()).collect();
    let handles: Vec<_> = (0..3)
        .map(|s| {
            let g = g.clone();
            std::thread::spawn(move || gen_ok(&g, &req("two people spar", 20, 100 + s)).0.data().to_vec())
        })
        .collect();
    for (h, e) in handles.into_iter().zip(expect) {
        assert_eq!(h.join().unwrap(), e);
    }
}

#[test]
fn bad_requests_are_clear_errors() {
    let g = generator();
    let m = g.manifest().clone();
    let cases: Vec<(Request, &str)> = vec![
        (req("", 20, 0), "empty"),
        (req("   \n\t", 20, 0), "empty"),
        (req("two people", 0, 0), "at least one frame"),
        (req("two people", m.min_frames - 1, 0), "minimum"),
        (req("two people", m.max_frames + 1, 0), "maximum"),
        (Request { frames: None, seconds: Some(-1.0), ..req("two people", 1, 0) }, "positive"),
        (Request { frames: None, seconds: Some(f32::NAN), ..req("two people", 1, 0) }, "positive"),
        (Request { frames: None, seconds: Some(1e6), ..req("two people", 1, 0) }, "at most"),
        (Request { seconds: Some(2.0), ..req("two people", 20, 0) }, "not both"),
        (Request { persons: Some(0), ..req("two people", 20, 0) }, "persons"),
        (Request { persons: Some(m.persons + 1), ..req("two people", 20, 0) }, "persons"),
        (Request { steps: Some(0), ..req("two people", 20, 0) }, "steps"),
        (Request { guidance: Some(f32::NAN), ..req("two people", 20, 0) }, "guidance"),
        (Request { smoothing_frames: f32::NAN, ..req("two people", 20, 0) }, "smoothing_frames"),
        (Request { smoothing_frames: -1.0, ..req("two people", 20, 0) }, "smoothing_frames"),
        (Request { smoothing_frames: 11.0, ..req("two people", 20, 0) }, "smoothing_frames"),
        (req("two\0people", 20, 0), "NUL"),
    ];
    for (r, needle) in cases {
        match g.generate(&r, |_| true) {
            Ok(_) => panic!("request {r:?} should fail"),
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(needle), "error for {r:?} is {msg:?}, expected it to mention {needle:?}");
                assert!(matches!(e, Error::InvalidArgument(_) | Error::Limit(_)), "{e:?}");
            }
        }
    }
    still_usable();
}

#[test]
fn long_prompt_is_truncated_with_a_warning() {
    let g = generator();
    let max = g.manifest().text_encoder.max_tokens;
    let long = "two people walk towards each other and then shake hands firmly ".repeat(40);
    let (clip, rep) = gen_ok(&g, &req(&long, 16, 0));
    assert_eq!(clip.frames(), 16);
    assert!(rep.text_info.truncated);
    assert_eq!(rep.text_info.tokens, max);
    assert!(rep.text_info.tokens_full > max);
    assert!(rep.warnings.iter().any(|w| w.contains("truncated")), "{:?}", rep.warnings);
    let (_, short) = gen_ok(&g, &req("two people wave", 16, 0));
    assert!(!short.text_info.truncated && short.warnings.is_empty());
    // Absurdly long text is refused before tokenizing.
    let huge = "a".repeat(generator::text::MAX_TEXT_BYTES + 1);
    assert!(matches!(g.generate(&req(&huge, 16, 0), |_| true), Err(Error::Limit(_))));
}

#[test]
fn broken_bundles_are_clear_errors() {
    let _ = generator();
    let expect = |dir: &Path, needle: &str| match open(dir) {
        Ok(_) => panic!("bundle should be rejected ({needle})"),
        Err(e) => {
            assert!(matches!(e, Error::Model(_)), "{e:?}");
            assert!(e.to_string().contains(needle), "{e} should mention {needle:?}");
        }
    };
    expect(Path::new("/nonexistent/bundle"), "not found");

    let t = bundle_copy();
    std::fs::remove_file(t.path().join("denoiser.onnx")).unwrap();
    expect(t.path(), "denoiser.onnx");

    let t = bundle_copy();
    replace(t.path(), "denoiser.onnx", b"this is not an onnx file");
    expect(t.path(), "denoiser.onnx");

    let t = bundle_copy();
    let bytes = std::fs::read(bundle_dir().join("text_encoder.onnx")).unwrap();
    replace(t.path(), "text_encoder.onnx", &bytes[..bytes.len() / 3]);
    expect(t.path(), "text_encoder.onnx");

    let t = bundle_copy();
    replace(t.path(), "tokenizer.json", b"{ not json");
    expect(t.path(), "tokenizer");

    let t = bundle_copy();
    replace(t.path(), "manifest.json", b"{ not json");
    expect(t.path(), "JSON");

    let t = bundle_copy();
    edit_manifest(t.path(), |m| m["format_version"] = 2.into());
    expect(t.path(), "format version 2");

    let t = bundle_copy();
    edit_manifest(t.path(), |m| m["std"][7] = 0.0.into());
    expect(t.path(), "std[7]");

    let t = bundle_copy();
    edit_manifest(t.path(), |m| m["mean"].as_array_mut().unwrap().pop().map(|_| ()).unwrap());
    expect(t.path(), "mean has 263");

    let t = bundle_copy();
    edit_manifest(t.path(), |m| m["diffusion"]["alphas_cumprod"][500] = 0.99999.into());
    expect(t.path(), "monotone");

    let t = bundle_copy();
    edit_manifest(t.path(), |m| m["denoiser"]["output"] = "eps".into());
    expect(t.path(), "\"eps\"");

    let t = bundle_copy();
    edit_manifest(t.path(), |m| m["text_encoder"]["inputs"][1] = "mask".into());
    expect(t.path(), "\"mask\"");

    // A good copy still loads, and the shared generator still works.
    let t = bundle_copy();
    assert!(open(t.path()).is_ok());
    still_usable();
}

#[test]
fn missing_or_wrong_runtime_library_is_a_clear_error() {
    let _ = generator();
    let with_lib = |lib: &str| {
        let cfg = GeneratorConfig { ort_library: Some(PathBuf::from(lib)), ..GeneratorConfig::new(bundle_dir()) };
        Generator::new(&cfg)
    };
    let cases = [
        ("/nonexistent/libonnxruntime.so", "not found"),
        ("libonnxruntime.so", "absolute"),
        ("/bin/sh", "cannot load"),
    ];
    for (lib, needle) in cases {
        match with_lib(lib) {
            Ok(_) => panic!("{lib} must be refused"),
            Err(e) => {
                assert!(matches!(e, Error::Model(_)), "{e:?}");
                assert!(e.to_string().contains(needle), "{e} should mention {needle:?}");
            }
        }
    }
    // A real shared library that is not ONNX Runtime.
    let libm = ["/lib/x86_64-linux-gnu/libm.so.6", "/usr/lib/x86_64-linux-gnu/libm.so.6"]
        .into_iter()
        .find(|p| Path::new(p).exists());
    if let Some(libm) = libm {
        let e = with_lib(libm).unwrap_err();
        assert!(e.to_string().contains("not an ONNX Runtime library"), "{e}");
    }
    // The probe also reports the version of the real library.
    let rt = generator().runtime().clone();
    let v = generator::runtime::probe_library(&rt.path).unwrap();
    assert_eq!(v, rt.version);
    // The same file under another name (a symlink) is accepted; another file (a hard link has
    // its own path) is refused, since ort loads one library per process.
    let tmp = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap();
    let sym = tmp.path().join("libonnxruntime-link.so");
    std::os::unix::fs::symlink(&rt.path, &sym).unwrap();
    assert!(with_lib(sym.to_str().unwrap()).is_ok());
    let hard = tmp.path().join("libonnxruntime-other.so");
    if std::fs::hard_link(&rt.path, &hard).is_ok() {
        let e = with_lib(hard.to_str().unwrap()).unwrap_err();
        assert!(e.to_string().contains("already initialised"), "{e}");
    }
    // Loading again from the same file is fine; the generator still works.
    let cfg = GeneratorConfig { ort_library: Some(rt.path.clone()), ..GeneratorConfig::new(bundle_dir()) };
    assert!(Generator::new(&cfg).is_ok());
    still_usable();
}

#[test]
fn physics_is_on_by_default_and_reported() {
    let g = generator();
    let r = Request { frames: Some(60), steps: Some(3), seed: 5, ..Request::new("two people shake hands") };
    assert!(r.physics, "physics must be on by default");
    let (clip, rep) = gen_ok(&g, &r);
    let map = rep.mapping.as_ref().expect("a request with physics returns the tracker's report");
    assert!(rep.physics);
    assert_eq!((clip.persons(), clip.frames()), (2, 60));
    assert!(clip.data().iter().all(|v| v.is_finite()));
    let (max, _) = clip.consistency(&Skeleton::standard());
    assert!(max < 2e-3, "mapped clip: positions and FK of rotations differ by {max} m");
    // `before` is the model's own clip; the mapping started from it grounded and smoothed.
    assert_ne!(rep.before, map.before);
    assert_eq!(rep.after, map.after);
    assert!(rep.timings.physics_ms > 0.0);
    assert!(
        rep.after.penetration_mm < rep.before.penetration_mm,
        "mapping must reduce ground penetration ({} -> {} mm)",
        rep.before.penetration_mm,
        rep.after.penetration_mm
    );
    // The mapped clip differs from the kinematic one, and the whole pipeline is deterministic.
    let (kin, krep) = gen_ok(&g, &Request { physics: false, ..r.clone() });
    assert!(krep.mapping.is_none());
    assert_eq!(krep.after, map.before, "physics must start from the same kinematic clip");
    assert_eq!(krep.before, rep.before);
    assert_ne!(kin.data(), clip.data());
    assert_eq!(gen_ok(&g, &r).0.data(), clip.data(), "same request + seed with physics");
}

/// Lowest body-sphere surface of every frame of person `p` (what Float and Penetration measure).
fn lowest_surfaces(clip: &Clip, p: usize) -> Vec<f32> {
    let b = physiinter::metrics::series::Bodies::of_clip(clip).unwrap();
    (0..clip.frames()).map(|f| physiinter::metrics::body::lowest_surface(b.spheres(p, f))).collect()
}

#[test]
fn clips_are_grounded_and_smoothed_by_default_and_both_can_be_kept_off() {
    let g = generator();
    let r = req("two people walk side by side", 60, 3);
    assert!(r.ground && r.smoothing_frames == generator::DEFAULT_SMOOTHING_FRAMES);
    let own_req = Request { ground: false, smoothing_frames: 0.0, ..r.clone() };
    let (own, own_rep) = gen_ok(&g, &own_req);
    assert_eq!(own_rep.ground_shift_mm, vec![0.0, 0.0]);
    assert_eq!(own_rep.before, own_rep.after, "nothing may change the model's clip when both are off");

    // Grounding alone: each person moves straight up or down by its reported shift, and then
    // a tenth of its frames have the lowest sphere at or below the floor.
    let (gr, gr_rep) = gen_ok(&g, &Request { smoothing_frames: 0.0, ..r.clone() });
    assert_eq!(gr_rep.before, own_rep.before, "`before` describes the model's own clip");
    for p in 0..2 {
        let dy = gr_rep.ground_shift_mm[p] / 1e3;
        assert!(dy.is_finite() && dy != 0.0, "person {p}: shift {dy}");
        for f in 0..gr.frames() {
            for j in 0..22 {
                let d = gr.position(p, f, j) - own.position(p, f, j);
                assert!(d.x.abs() < 1e-6 && d.z.abs() < 1e-6 && (d.y - dy).abs() < 1e-5, "person {p} frame {f} joint {j}: moved by {d}");
            }
            assert_eq!(gr.local_rotations(p, f), own.local_rotations(p, f));
        }
        let lows = lowest_surfaces(&gr, p);
        let below = lows.iter().filter(|&&h| h <= 1e-5).count();
        assert!((5..=8).contains(&below), "person {p}: {below} of 60 frames at or below the floor, expected about 6");
    }

    // Smoothing lowers the jitter of the model's clip; the default does both.
    let (def, def_rep) = gen_ok(&g, &r);
    assert!(
        def_rep.after.jerk < 0.8 * gr_rep.after.jerk,
        "smoothing must lower jerk: {} (smoothed) vs {} m/s³",
        def_rep.after.jerk,
        gr_rep.after.jerk
    );
    assert_ne!(def.data(), gr.data());
    assert!(def_rep.ground_shift_mm.iter().all(|d| *d != 0.0));
    let (max, _) = def.consistency(&Skeleton::standard());
    assert!(max < 2e-3, "grounded, smoothed clip: positions and FK of rotations differ by {max} m");
}
