//! Generator of `docs/physical-mapping.md` (`physiinter map --doc docs/physical-mapping.md`):
//! maps the CMU two-person pairs, clean and broken, and writes tables, target verdicts and a
//! before/after filmstrip.

use std::fmt::Write as _;
use std::path::Path;

use glam::{Quat, Vec3};
use physiinter::io::{load_bvh_clip, ImportOptions};
use physiinter::metrics;
use physiinter::motion::{ops, Clip, RotationTrack};
use physiinter::render::{filmstrip_png, RenderOptions};
use physiinter::tracker::{map_clips, BodyModel, MapReport, TrackerConfig};
use physiinter::{Error, Result, Skeleton};

const PAIRS: [(&str, &str, &str, &str); 8] = [
    ("20", "21", "02", "link arms, walk"),
    ("20", "21", "08", "zombie march side by side"),
    ("20", "21", "11", "high-five, walk"),
    ("22", "23", "04", "B comforts A, hand on shoulder"),
    ("22", "23", "08", "hold hands, swing arms, walk"),
    ("22", "23", "12", "A stumbles into B"),
    ("22", "23", "16", "synchronized jumping jacks"),
    ("22", "23", "25", "walk, catch a wallet"),
];

fn tracks(c: &Clip) -> Vec<RotationTrack> {
    (0..c.persons()).map(|p| c.rotation_track(p)).collect()
}

/// The broken versions of a clean clip: (name, broken clip).
fn broken(sk: &Skeleton, c: &Clip) -> Result<Vec<(&'static str, Clip)>> {
    let fps = c.fps();
    let lowered = ops::transform(sk, c, Quat::IDENTITY, Vec3::new(0.0, -0.06, 0.0))?;
    // Partner B shifted 0.25 m toward A (horizontal direction between the roots at frame 0).
    let mut t = tracks(c);
    let d = c.root(0, 0) - c.root(1, 0);
    let d = Vec3::new(d.x, 0.0, d.z).normalize_or(Vec3::X) * 0.25;
    for r in &mut t[1].root {
        *r += d;
    }
    let shifted = Clip::from_rotations(sk, fps, &t)?;
    // Root jitter: a deterministic ±2.5 cm horizontal shake of both roots (feet slide with it).
    let mut t = tracks(c);
    let mut s: u32 = 12345;
    for tr in &mut t {
        for r in &mut tr.root {
            let mut rnd = || {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                (s as f32 / u32::MAX as f32) * 2.0 - 1.0
            };
            *r += Vec3::new(rnd() * 0.025, 0.0, rnd() * 0.025);
        }
    }
    let jitter = Clip::from_rotations(sk, fps, &t)?;
    // Clocks offset: B runs 0.3 s late.
    let lag = (0.3 * fps).round() as usize;
    let mut t = tracks(c);
    let orig = c.rotation_track(1);
    for f in 0..c.frames() {
        let g = f.saturating_sub(lag);
        t[1].root[f] = orig.root[g];
        t[1].local[f * 22..(f + 1) * 22].copy_from_slice(&orig.local[g * 22..(g + 1) * 22]);
    }
    let offset = Clip::from_rotations(sk, fps, &t)?;
    Ok(vec![("lowered 6 cm", lowered), ("B shifted 25 cm into A", shifted), ("root jitter ±2.5 cm", jitter), ("B 0.3 s late", offset)])
}

fn pct(b: f32, a: f32) -> String {
    if b.abs() < 1e-9 {
        return "n/a".into();
    }
    format!("{:+.0} %", (a - b) / b * 100.0)
}

fn row(md: &mut String, name: &str, variant: &str, r: &MapReport, vs_clean: Option<f32>) {
    let (b, a) = (&r.before, &r.after);
    let _ = writeln!(
        md,
        "| {name} | {variant} | {:.2} → {:.2} | {:.1} → {:.1} | {:.1} → {:.1} | {:.2} → {:.2} | {:.2} → {:.2} | {:.1} → {:.1} | {:.0} → {:.0} | {:.1}{} | {:.3} | {:.0}× | {} / {:.2} | {:.2} / {:.2} | {:.2} / {:.0} / {:.0} |",
        b.penetration_mm, a.penetration_mm, r.float_contact_mm[0], r.float_contact_mm[1], r.float_flight_mm[0], r.float_flight_mm[1],
        b.skate_cm_s, a.skate_cm_s, b.pfc, a.pfc, b.interpenetration_cm3.unwrap_or(0.0), a.interpenetration_cm3.unwrap_or(0.0),
        b.jerk, a.jerk, r.tracking_error_mm, vs_clean.map(|v| format!(" ({v:.1} vs clean)")).unwrap_or_default(), r.success_rate,
        r.realtime_factor, r.hand_contact_frames, r.hand_contact_kept, r.assist.mean_force_fraction, r.assist.mean_up_fraction,
        r.foot_lock.held_share, r.foot_lock.mean_shift_mm, r.foot_lock.max_shift_mm
    );
}

/// Map every pair (clean and broken) and write the document `doc` (+ PNG filmstrips beside it).
pub fn write_doc(doc: &Path, data: &Path, fps: f32) -> Result<()> {
    let cfg = TrackerConfig::default();
    let model = BodyModel::standard(&cfg)?;
    let sk = Skeleton::standard();
    let opts = ImportOptions { target_fps: Some(fps), ..ImportOptions::default() };
    let mut clean = Vec::new();
    for (a, b, t, _) in PAIRS {
        let files = [data.join(format!("{a}_{t}.bvh")), data.join(format!("{b}_{t}.bvh"))];
        clean.push(load_bvh_clip(&files, &opts)?);
    }
    let mut jobs = clean.clone();
    let mut labels: Vec<(usize, &str)> = (0..clean.len()).map(|i| (i, "clean")).collect();
    for (i, c) in clean.iter().enumerate() {
        for (name, bc) in broken(&sk, c)? {
            jobs.push(bc);
            labels.push((i, name));
        }
    }
    let results = map_clips(&model, &cfg, &jobs);
    let mut md = String::new();
    let _ = writeln!(md, "# Physical mapping on the CMU two-person pairs\n");
    let _ = writeln!(md, "Generated by `physiinter map --doc docs/physical-mapping.md` (release build; reads `{}`), with the default `TrackerConfig`, clips imported at {fps} fps. Do not edit by hand.\n", data.display());
    let _ = writeln!(md, "The data used in this project was obtained from mocap.cs.cmu.edu. The database was created with funding from NSF EIA-0196217.\n");
    let _ = writeln!(md, "Columns: Penetration (mm), Float on the input's foot-contact frames and on its flight frames (mm), Skate (cm/s), PFC, Interpenetration (cm³), mean joint jerk (m/s³), tracking error against the input (mm; for broken versions also against the clean clip), success rate, realtime factor (clip seconds per wall second, one thread per clip, clips mapped in parallel), input hand-contact frames / share kept within 8 cm, mean root assist force / upward force as fractions of body weight, foot locking (share of ankle/toe frames held / mean / largest horizontal move of a held joint from where the simulation put it, mm; a swing foot caught a frame before it lands moves most). Each cell is before → after.\n");
    let _ = writeln!(md, "| pair | variant | Pen | Float contact | Float flight | Skate | PFC | Interpen | Jerk | Tracking | Success | RT | Hand kept | Assist | Foot lock |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut clean_reports: Vec<MapReport> = Vec::new();
    let mut outs: Vec<Option<Clip>> = Vec::new();
    for (k, res) in results.into_iter().enumerate() {
        let (i, variant) = labels[k];
        let name = format!("{}/{}_{} ({})", PAIRS[i].0, PAIRS[i].1, PAIRS[i].2, PAIRS[i].3);
        match res {
            Ok((out, r)) => {
                let vs = (variant != "clean").then(|| metrics::tracking_error_mm(&out, &clean[i]).unwrap_or(f32::NAN));
                row(&mut md, &name, variant, &r, vs);
                if variant == "clean" {
                    clean_reports.push(r);
                    outs.push(Some(out));
                }
            }
            Err(e) => {
                let _ = writeln!(md, "| {name} | {variant} | mapping failed: {e} |||||||||||");
                if variant == "clean" {
                    return Err(e);
                }
            }
        }
    }
    // Target verdicts over the clean pairs (sums of per-clip means, so every clip counts).
    let sum = |f: &dyn Fn(&MapReport) -> f32| clean_reports.iter().map(f).sum::<f32>();
    let n = clean_reports.len() as f32;
    let _ = writeln!(md, "\n## Targets (issue 4), over the 8 clean pairs\n");
    let _ = writeln!(md, "| target | before | after | change | met |\n|---|---|---|---|---|");
    let mut verdict = |name: &str, b: f32, a: f32, ok: bool| {
        let _ = writeln!(md, "| {name} | {b:.3} | {a:.3} | {} | {} |", pct(b, a), if ok { "yes" } else { "**no**" });
    };
    let (pb, pa) = (sum(&|r| r.before.penetration_mm), sum(&|r| r.after.penetration_mm));
    verdict("Penetration −90 % (mm, summed)", pb, pa, pa <= 0.1 * pb);
    let (sb, sa) = (sum(&|r| r.before.skate_cm_s), sum(&|r| r.after.skate_cm_s));
    verdict("Skate −60 % (cm/s, summed)", sb, sa, sa <= 0.4 * sb);
    let (fb, fa) = (sum(&|r| r.before.pfc), sum(&|r| r.after.pfc));
    verdict("PFC −50 % (summed)", fb, fa, fa <= 0.5 * fb);
    let (ib, ia) = (sum(&|r| r.before.interpenetration_cm3.unwrap_or(0.0)), sum(&|r| r.after.interpenetration_cm3.unwrap_or(0.0)));
    verdict("Interpenetration −50 % (cm³, summed)", ib, ia, ia <= 0.5 * ib);
    let worst_fc = clean_reports.iter().map(|r| r.float_contact_mm[1]).fold(0.0f32, f32::max);
    verdict("Float on contact frames ≤ 10 mm (worst clip, mm)", clean_reports.iter().map(|r| r.float_contact_mm[0]).fold(0.0f32, f32::max), worst_fc, worst_fc <= 10.0);
    let jj = &clean_reports[6];
    verdict("22_16 flight frames stay airborne (Float on flight frames, mm)", jj.float_flight_mm[0], jj.float_flight_mm[1], jj.float_flight_mm[1] >= 0.5 * jj.float_flight_mm[0]);
    let tr = sum(&|r| r.tracking_error_mm) / n;
    verdict("Tracking error ≤ 40 mm (mean)", 0.0, tr, tr <= 40.0);
    let sr = clean_reports.iter().map(|r| r.success_rate).fold(1.0f32, f32::min);
    verdict("Success ≥ 99 % (worst clip)", 1.0, sr, sr >= 0.99);
    let (jb, ja) = (sum(&|r| r.before.jerk), sum(&|r| r.after.jerk));
    verdict("Jerk after ≤ 1.2 × before (summed)", jb, ja, ja <= 1.2 * jb);
    let (hf, hk) = (sum(&|r| r.hand_contact_frames as f32), sum(&|r| r.hand_contact_kept * r.hand_contact_frames as f32));
    let hand_name = format!("Hand contacts kept within 8 cm (share of the input's {hf:.0} contact frames; ≥ 95 %)");
    verdict(&hand_name, 1.0, if hf > 0.0 { hk / hf } else { 1.0 }, hf == 0.0 || hk / hf >= 0.95);
    // Per clip: every clean pair mapped alone, one after another on one thread (median of
    // three runs), with the default solver and with the previous 8 × 1 setting in the same run.
    let base_cfg = TrackerConfig { solver_iterations: 8, solver_pgs_iterations: 1, ..cfg.clone() };
    let base_model = BodyModel::standard(&base_cfg)?;
    let solo_rt = |model: &BodyModel, cfg: &TrackerConfig, c: &Clip| -> Result<f32> {
        let mut v = (0..3).map(|_| Ok(physiinter::tracker::map_clip(model, cfg, c)?.1.realtime_factor)).collect::<Result<Vec<f32>>>()?;
        v.sort_by(f32::total_cmp);
        Ok(v[1])
    };
    let mut solo = Vec::new();
    for c in &clean {
        solo.push((solo_rt(&model, &cfg, c)?, solo_rt(&base_model, &base_cfg, c)?));
    }
    let rt = solo.iter().map(|s| s.0).fold(f32::INFINITY, f32::min);
    verdict("Per clip ≥ 100× real time (slowest clip, each clip mapped alone on one thread)", 0.0, rt, rt >= 100.0);
    // Speed: per-tick cost of 1..4 agents (default vs the previous 8 × 1 setting, same run);
    // the per-clip table follows.
    let _ = writeln!(md, "\n## Speed (this machine, one thread)\n\nPer 60 Hz tick on the synthetic interaction of `physiinter bench tracker` (1200 ticks after warm-up), default settings (3 solver iterations × 4 Gauss–Seidel passes) vs the previous default of 8 iterations × 1 pass, measured in the same run:\n\n| agents | median ms (default) | p99 ms (default) | median ms (8 × 1) | ratio |\n|---|---|---|---|---|");
    for n in 1..=4 {
        let d = crate::bench::tick_stats(&cfg, n, 1200)?;
        let b = crate::bench::tick_stats(&base_cfg, n, 1200)?;
        let (dm, bm) = (d.quantile(0.5), b.quantile(0.5));
        let _ = writeln!(md, "| {n} | {dm:.3} | {:.3} | {bm:.3} | {:.2}× |", d.quantile(0.99), dm / bm);
    }
    let _ = writeln!(md, "\nHeap allocations per tick: none, from the first tick of a world (all memory is allocated when it is created). `cargo test --release --test tracker_alloc` counts them over the first 600 ticks of two agents and 400 of four (contacts between them, rotation and position targets, state get/set, a recovery from a 10 m teleport); the patches to the vendored rapier3d and parry3d that make it so are listed in `third_party/README.md`.");
    let _ = writeln!(md, "\nPer clip: each clean pair mapped alone on one thread, one after another, median of 3 runs (clip seconds per wall second of `map_clip`: simulation, output IK, smoothing and foot locking), default vs 8 × 1 in the same run. The realtime column of the tables above is lower because there the clips ran in parallel on all cores.\n\n| clip | seconds | × real time (default) | × real time (8 × 1) | time ratio |\n|---|---|---|---|---|");
    for (((a, _, t, _), c), (d, b)) in PAIRS.iter().zip(&clean).zip(&solo) {
        let _ = writeln!(md, "| {a}_{t} | {:.1} | {d:.0}× | {b:.0}× | {:.2}× |", c.duration(), b / d);
    }
    // Filmstrip of the stumble pair before and after.
    let dir = doc.parent().unwrap_or(Path::new("."));
    let img_dir = dir.join("physical-mapping");
    std::fs::create_dir_all(&img_dir).map_err(|e| Error::io(&img_dir, e))?;
    let ro = RenderOptions::default();
    if let Some(Some(out)) = outs.get(5) {
        for (tag, c) in [("before", &clean[5]), ("after", out)] {
            let png = filmstrip_png(c, &ro)?;
            let path = img_dir.join(format!("22_12_{tag}.png"));
            std::fs::write(&path, png).map_err(|e| Error::io(&path, e))?;
        }
        let _ = writeln!(md, "\n## Filmstrip: 22/23_12 (A stumbles into B)\n\nBefore (input):\n\n![before](physical-mapping/22_12_before.png)\n\nAfter (mapped):\n\n![after](physical-mapping/22_12_after.png)\n");
    }
    std::fs::write(doc, md).map_err(|e| Error::io(doc, e))?;
    println!("wrote {}", doc.display());
    Ok(())
}
