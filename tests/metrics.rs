//! Known-answer tests of the metrics (DESIGN.md §5, issue 3) on synthetic clips, and the metrics
//! of the real CMU clips against the committed table `docs/metrics-cmu.md`.

use glam::{Quat, Vec3};
use physiinter::metrics::{
    self, body, compute, compute_series, compute_series_with, contact_mask, fid_star,
    float_split_mm, hand_contact_mask, hand_gaps_m, lens, tracking_error_mm, InterpenetrationMode,
    MetricsOptions,
};
use physiinter::motion::RotationTrack;
use physiinter::skeleton::{joint, Skeleton, NUM_BODY_JOINTS, NUM_JOINTS};
use physiinter::{Clip, Error};

const FPS: f32 = 30.0;

/// A rest-pose track with the root at `root(f)`, facing `yaw` about Y.
fn rest_track(frames: usize, yaw: f32, root: impl Fn(usize) -> Vec3) -> RotationTrack {
    let mut t = RotationTrack::default();
    for f in 0..frames {
        t.root.push(root(f));
        for j in 0..NUM_BODY_JOINTS {
            t.local.push(if j == 0 { Quat::from_rotation_y(yaw) } else { Quat::IDENTITY });
        }
    }
    t
}

fn rest_clip(frames: usize, root: impl Fn(usize) -> Vec3) -> Clip {
    let sk = Skeleton::standard();
    Clip::from_rotations(&sk, FPS, &[rest_track(frames, 0.0, root)]).unwrap()
}

fn standing_root() -> Vec3 {
    Vec3::new(0.0, Skeleton::standard().rest_root_height, 0.0)
}

#[test]
fn standing_rest_pose_lowest_sphere_touches_the_ground() {
    let p = Skeleton::standard().standing_rest_positions();
    let p: [Vec3; NUM_JOINTS] = std::array::from_fn(|j| p[j]);
    let s = body::body_spheres(&p);
    assert_eq!(s.len(), 45);
    let low = body::lowest_surface(&s);
    assert!(low.abs() < 0.01, "lowest surface {low} m");
    let m = compute(&rest_clip(10, |_| standing_root())).unwrap();
    assert!(m.penetration_mm < 1.0 && m.float_mm < 1.0, "{m:?}");
}

#[test]
fn lowered_rest_pose_penetrates_50mm() {
    let m = compute(&rest_clip(20, |_| standing_root() - Vec3::Y * 0.05)).unwrap();
    assert!((m.penetration_mm - 50.0).abs() <= 1.0, "penetration {}", m.penetration_mm);
    assert_eq!(m.float_mm, 0.0);
    assert!((m.foot_contact_mm - m.penetration_mm).abs() < 1e-4);
    assert_eq!(m.interpenetration_cm3, None);
    assert_eq!(m.skate_cm_s, 0.0, "a still body does not skate");
}

#[test]
fn raised_rest_pose_floats_30mm() {
    let m = compute(&rest_clip(20, |_| standing_root() + Vec3::Y * 0.03)).unwrap();
    assert!((m.float_mm - 30.0).abs() <= 1.0, "float {}", m.float_mm);
    assert_eq!(m.penetration_mm, 0.0);
    assert!((m.foot_contact_mm - 30.0).abs() <= 1.0);
}

#[test]
fn sliding_10mm_under_ground_at_1m_s_skates_100cm_s() {
    let c = rest_clip(31, |f| standing_root() + Vec3::new(f as f32 / FPS, -0.01, 0.0));
    let m = compute(&c).unwrap();
    assert!((m.skate_cm_s - 100.0).abs() <= 2.0, "skate {}", m.skate_cm_s);
    assert!((m.penetration_mm - 10.0).abs() <= 1.0);
    // The same slide above the ground does not skate.
    let c = rest_clip(31, |f| standing_root() + Vec3::new(f as f32 / FPS, 0.005, 0.0));
    assert_eq!(compute(&c).unwrap().skate_cm_s, 0.0);
    // Speed uses the clip's fps: the same per-frame motion at 60 fps is twice as fast.
    let sk = Skeleton::standard();
    let t = rest_track(31, 0.0, |f| standing_root() + Vec3::new(f as f32 / FPS, -0.01, 0.0));
    let c60 = Clip::from_rotations(&sk, 60.0, &[t]).unwrap();
    assert!((compute(&c60).unwrap().skate_cm_s - 200.0).abs() <= 4.0);
}

/// ∫ n(x)² dx over space, n(x) = number of the body's spheres containing x, by Monte Carlo: the
/// volume two identical, coincident bodies share counted pair by pair.
fn monte_carlo_self_overlap(spheres: &[body::Sphere]) -> f64 {
    let (lo, hi) = body::bounds(spheres);
    let ext = hi - lo;
    let mut s = 0x9E3779B97F4A7C15u64;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f32 / (1u64 << 53) as f32
    };
    let n = 2_000_000;
    let mut acc = 0u64;
    for _ in 0..n {
        let x = lo + Vec3::new(rnd(), rnd(), rnd()) * ext;
        let k = spheres.iter().filter(|sp| (x - sp.center).length_squared() <= sp.radius * sp.radius).count() as u64;
        acc += k * k;
    }
    acc as f64 / n as f64 * (ext.x * ext.y * ext.z) as f64
}

#[test]
fn identical_people_in_one_place_interpenetrate_by_their_own_overlap() {
    let sk = Skeleton::standard();
    let t = rest_track(3, 0.3, |_| standing_root());
    let c = Clip::from_rotations(&sk, FPS, &[t.clone(), t]).unwrap();
    let m = compute(&c).unwrap();
    let got = m.interpenetration_cm3.expect("two persons");
    let spheres = body::body_spheres(&c.fk_positions(&sk, 0, 0));
    let expected_cm3 = monte_carlo_self_overlap(&spheres) * 1e6;
    assert!(
        ((got as f64) - expected_cm3).abs() < 0.02 * expected_cm3,
        "interpenetration {got} cm³, Monte Carlo {expected_cm3} cm³"
    );
    // It is more than the bodies' volume (every sphere overlaps its twin fully, plus neighbours).
    let vol: f32 = spheres.iter().map(|s| s.volume()).sum::<f32>() * 1e6;
    assert!(got > vol);
}

#[test]
fn people_3m_apart_do_not_interpenetrate() {
    let sk = Skeleton::standard();
    let a = rest_track(5, 0.0, |_| standing_root());
    let b = rest_track(5, std::f32::consts::PI, |_| standing_root() + Vec3::new(0.0, 0.0, 3.0));
    let c = Clip::from_rotations(&sk, FPS, &[a, b]).unwrap();
    assert_eq!(compute(&c).unwrap().interpenetration_cm3, Some(0.0));
}

#[test]
fn culled_interpenetration_equals_all_pairs() {
    let sk = Skeleton::standard();
    // Two people walking through each other: overlap grows, peaks and vanishes.
    let a = rest_track(40, 0.0, |_| standing_root());
    let b = rest_track(40, 1.2, |f| standing_root() + Vec3::new(2.4 - 0.06 * f as f32, 0.02, 0.1));
    let c = Clip::from_rotations(&sk, FPS, &[a, b]).unwrap();
    let culled = compute_series(&c).unwrap();
    let all = compute_series_with(&c, &MetricsOptions { interpenetration: InterpenetrationMode::AllPairs }).unwrap();
    let mut nonzero = 0;
    for (x, y) in culled.interpenetration_cm3.iter().zip(&all.interpenetration_cm3) {
        assert!((x - y).abs() <= 1e-3 * y.max(1.0), "{x} vs {y}");
        nonzero += (*y > 0.0) as usize;
    }
    assert!(nonzero > 5 && nonzero < 40, "{nonzero} frames overlap");
    let skip = compute_series_with(&c, &MetricsOptions { interpenetration: InterpenetrationMode::Skip }).unwrap();
    assert!(skip.interpenetration_cm3.iter().all(|&v| v == 0.0));
    // Two single spheres against the closed form: r = 0.1 and 0.05 m, 0.12 m apart.
    let s1 = [body::Sphere { center: Vec3::ZERO, radius: 0.1 }];
    let s2 = [body::Sphere { center: Vec3::new(0.12, 0.0, 0.0), radius: 0.05 }];
    let v = lens::interpenetration_volume(&s1, &s2);
    let (r, q, d) = (0.1f32, 0.05f32, 0.12f32);
    let h1 = (q - r + d) * (q + r - d) / (2.0 * d); // cap heights of the lens
    let h2 = (r - q + d) * (r + q - d) / (2.0 * d);
    let caps = std::f32::consts::PI / 3.0 * (h1 * h1 * (3.0 * r - h1) + h2 * h2 * (3.0 * q - h2));
    assert!((v - caps).abs() < 1e-7, "{v} vs {caps}");
}

/// A squat: the feet stay planted, the pelvis and upper body go down by `depth(f)` with the
/// knees bending forward; everything is shifted horizontally by `shift(f)`.
fn squat_clip(frames: usize, depth: impl Fn(usize) -> f32, shift: impl Fn(usize) -> Vec3) -> Clip {
    let sk = Skeleton::standard();
    let rest = sk.standing_rest_positions();
    let l1 = sk.bone_length(joint::LEFT_KNEE);
    let l2 = sk.bone_length(joint::LEFT_ANKLE);
    let mut all = Vec::new();
    for f in 0..frames {
        let d = depth(f);
        let mut p: Vec<Vec3> = rest.iter().map(|&q| q - Vec3::Y * d).collect();
        for (hip, knee, ankle, foot) in [
            (joint::LEFT_HIP, joint::LEFT_KNEE, joint::LEFT_ANKLE, joint::LEFT_FOOT),
            (joint::RIGHT_HIP, joint::RIGHT_KNEE, joint::RIGHT_ANKLE, joint::RIGHT_FOOT),
        ] {
            p[ankle] = rest[ankle];
            p[foot] = rest[foot];
            let dist = (p[hip] - p[ankle]).length();
            let a = (dist * dist + l1 * l1 - l2 * l2) / (2.0 * dist);
            let h = (l1 * l1 - a * a).max(0.0).sqrt();
            p[knee] = p[hip] - Vec3::Y * a + Vec3::Z * h;
        }
        let s = shift(f);
        all.extend(p.into_iter().map(|q| q + s));
    }
    Clip::from_positions(&sk, FPS, NUM_JOINTS, &[all]).unwrap()
}

#[test]
fn pfc_is_zero_for_still_feet_and_grows_when_feet_slide_while_the_root_accelerates() {
    let n = 60;
    let depth = |f: usize| 0.08 * (1.0 - (f as f32 * 0.25).cos());
    let still = compute(&squat_clip(n, depth, |_| Vec3::ZERO)).unwrap();
    let sliding = compute(&squat_clip(n, depth, |f| Vec3::new(0.25 * (f as f32 * 0.2).sin(), 0.0, 0.0))).unwrap();
    assert!(still.pfc < 1e-2, "still feet: PFC {}", still.pfc);
    assert!(sliding.pfc > 1.0, "sliding feet: PFC {}", sliding.pfc);
    assert!(sliding.pfc > 100.0 * still.pfc.max(1e-4));
    // A body at rest has no root acceleration at all.
    assert_eq!(compute(&rest_clip(10, |_| standing_root())).unwrap().pfc, 0.0);
}

#[test]
fn fk_consistent_rotations_have_sub_0_1mm_pos_rot_error_and_a_broken_block_does_not() {
    let c = squat_clip(30, |f| 0.05 * (f as f32 * 0.3).sin().abs(), |f| Vec3::new(0.01 * f as f32, 0.0, 0.0));
    let m = compute(&c).unwrap();
    assert!(m.mpjpe_pos_rot_mm < 0.1, "{}", m.mpjpe_pos_rot_mm);
    // Move every stored position of the left wrist by 22 cm: 22 joints → mean 10 mm.
    let mut broken = c.clone();
    for f in 0..broken.frames() {
        let mut p = broken.positions(0, f);
        p[joint::LEFT_WRIST] += Vec3::new(0.0, 0.22, 0.0);
        broken.set_positions(0, f, &p);
    }
    let mb = compute(&broken).unwrap();
    assert!((mb.mpjpe_pos_rot_mm - 10.0).abs() < 0.1, "{}", mb.mpjpe_pos_rot_mm);
}

#[test]
fn tracking_error_of_a_shifted_clip_is_the_shift() {
    let a = rest_clip(10, |_| standing_root());
    let b = rest_clip(10, |_| standing_root() + Vec3::new(0.06, 0.0, 0.08));
    assert!((tracking_error_mm(&a, &b).unwrap() - 100.0).abs() < 0.01);
    assert_eq!(tracking_error_mm(&a, &a).unwrap(), 0.0);
    let short = rest_clip(9, |_| standing_root());
    assert!(matches!(tracking_error_mm(&a, &short), Err(Error::InvalidArgument(_))));
}

#[test]
fn jerk_is_zero_for_constant_velocity_and_6_for_a_cubic() {
    let c = rest_clip(20, |f| standing_root() + Vec3::X * (0.7 * f as f32 / FPS));
    assert!(compute(&c).unwrap().jerk < 1e-2);
    // x(t) = t³ has jerk 6 m/s³ at every joint (the rest pose moves rigidly).
    let c = rest_clip(30, |f| {
        let t = f as f32 / FPS;
        standing_root() + Vec3::X * (t * t * t)
    });
    let j = compute(&c).unwrap().jerk;
    assert!((j - 6.0).abs() < 0.1, "jerk {j}");
}

fn wobble_clip(frames: usize, seed: f32, lift: f32) -> Clip {
    let sk = Skeleton::standard();
    let mut t = RotationTrack::default();
    for f in 0..frames {
        let s = f as f32 / FPS + seed;
        t.root.push(standing_root() + Vec3::new(s.sin(), lift, s.cos()));
        for j in 0..NUM_BODY_JOINTS {
            let a = (s * 2.3 + j as f32 * 0.7).sin() * 0.5;
            t.local.push(if j == 0 {
                Quat::from_rotation_y(s * 1.7)
            } else {
                Quat::from_euler(glam::EulerRot::XYZ, a, 0.4 * a, -0.3 * a)
            });
        }
    }
    Clip::from_rotations(&sk, FPS, &[t]).unwrap()
}

#[test]
fn fid_star_is_zero_against_itself_and_grows_with_a_shift() {
    let set: Vec<Clip> = (0..4).map(|i| wobble_clip(60, i as f32 * 1.3, 0.0)).collect();
    let self_fid = fid_star(&set, &set).unwrap();
    assert!(self_fid.abs() < 1e-6, "FID* of a set against itself: {self_fid}");
    // Root translation and facing do not matter (root-relative, facing-canonical) ...
    let moved: Vec<Clip> = set
        .iter()
        .map(|c| physiinter::motion::ops::transform(&Skeleton::standard(), c, Quat::from_rotation_y(1.0), Vec3::new(3.0, 0.0, -2.0)).unwrap())
        .collect();
    assert!(fid_star(&set, &moved).unwrap() < 1e-6);
    // ... a vertical shift s does, by exactly 22 s² (means move, covariances do not).
    let mut last = 0.0;
    for s in [0.05f32, 0.1, 0.2] {
        let shifted: Vec<Clip> = (0..4).map(|i| wobble_clip(60, i as f32 * 1.3, s)).collect();
        let fid = fid_star(&set, &shifted).unwrap();
        assert!(fid > last, "FID* {fid} at shift {s} does not grow");
        assert!((fid - 22.0 * (s as f64).powi(2)).abs() < 1e-3, "FID* {fid} at shift {s}");
        last = fid;
    }
    // Different motion is far.
    let other: Vec<Clip> = (0..4).map(|i| wobble_clip(60, 10.0 + i as f32, 0.0)).collect();
    assert!(fid_star(&set, &other).unwrap() > 0.0);
}

#[test]
fn bad_input_gives_clear_errors() {
    // Zero frames cannot even make a clip.
    assert!(matches!(Clip::from_raw(30.0, 1, 0, vec![]), Err(Error::InvalidArgument(_))));
    // NaN positions.
    let mut c = rest_clip(5, |_| standing_root());
    let mut p = c.positions(0, 2);
    p[3].y = f32::NAN;
    c.set_positions(0, 2, &p);
    let e = compute(&c).unwrap_err();
    assert!(matches!(e, Error::NonFinite(_)), "{e}");
    assert!(e.to_string().contains("frame 2"), "{e}");
    assert!(fid_star(&[c.clone()], &[rest_clip(5, |_| standing_root())]).is_err());
    // FID*: empty sets and mismatched person counts.
    let one = rest_clip(5, |_| standing_root());
    assert!(matches!(fid_star(&[], std::slice::from_ref(&one)), Err(Error::InvalidArgument(_))));
    let sk = Skeleton::standard();
    let two = Clip::from_rotations(&sk, FPS, &[rest_track(5, 0.0, |_| standing_root()), rest_track(5, 0.0, |_| standing_root() + Vec3::X * 2.0)]).unwrap();
    let e = fid_star(std::slice::from_ref(&one), std::slice::from_ref(&two)).unwrap_err();
    assert!(e.to_string().contains("same number of persons"), "{e}");
    // Hand contact needs two persons; a contact mask of the wrong length is rejected.
    assert!(hand_gaps_m(&one).is_err());
    assert!(float_split_mm(&one, &[true; 3]).is_err());
}

#[test]
fn json_has_the_contract_keys() {
    let sk = Skeleton::standard();
    let two = Clip::from_rotations(&sk, FPS, &[rest_track(5, 0.0, |_| standing_root()), rest_track(5, 0.0, |_| standing_root() + Vec3::X * 2.0)]).unwrap();
    let v = serde_json::to_value(compute(&two).unwrap()).unwrap();
    for k in ["penetration_mm", "float_mm", "foot_contact_mm", "skate_cm_s", "pfc", "interpenetration_cm3", "mpjpe_pos_rot_mm", "persons", "frames", "fps", "jerk"] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    assert_eq!(v["persons"], 2);
    assert_eq!(v["interpenetration_cm3"], 0.0);
    let one = serde_json::to_value(compute(&rest_clip(5, |_| standing_root())).unwrap()).unwrap();
    assert!(one["interpenetration_cm3"].is_null());
}

#[test]
fn float_split_separates_contact_from_flight_frames() {
    // Stand for 10 frames, jump 20 cm for 10, stand again for 10.
    let up = |f: usize| if (10..20).contains(&f) { 0.2 } else { 0.0 };
    let reference = rest_clip(30, |f| standing_root() + Vec3::Y * up(f));
    let mask = contact_mask(&reference).unwrap();
    assert_eq!(mask.len(), 30);
    // The take-off and landing frames move fast; the frames well inside each phase are clear.
    assert!(mask[..9].iter().all(|&m| m) && mask[21..].iter().all(|&m| m));
    assert!(mask[10..20].iter().all(|&m| !m));
    // A "corrected" clip that floats 15 mm during contact frames and 50 mm in flight.
    let corrected = rest_clip(30, |f| standing_root() + Vec3::Y * if mask[f] { 0.015 } else { 0.05 });
    let (contact, flight) = float_split_mm(&corrected, &mask).unwrap();
    assert!((contact - 15.0).abs() < 1.0 && (flight - 50.0).abs() < 1.0, "{contact} {flight}");
}

#[test]
fn hand_gap_is_surface_to_surface() {
    let sk = Skeleton::standard();
    let rest = sk.standing_rest_positions();
    let reach = rest[joint::LEFT_HAND].x; // T-pose: hands on the x axis
    let hand_r = body::sphere_radius(body::LEFT_HAND_SPHERE);
    let pair = |gap: f32| {
        let dx = 2.0 * reach + 2.0 * hand_r + gap;
        Clip::from_rotations(&sk, FPS, &[rest_track(2, 0.0, |_| standing_root()), rest_track(2, 0.0, |_| standing_root() + Vec3::X * dx)]).unwrap()
    };
    let g = hand_gaps_m(&pair(0.03)).unwrap();
    assert!((g[0] - 0.03).abs() < 1e-4, "gap {}", g[0]);
    assert!(hand_contact_mask(&pair(0.03)).unwrap().iter().all(|&m| m));
    assert!(hand_contact_mask(&pair(0.2)).unwrap().iter().all(|&m| !m));
    let _ = metrics::HAND_CONTACT_M;
}

#[test]
fn render_makes_a_filmstrip_png_with_people_and_marks() {
    use physiinter::render::{filmstrip, filmstrip_png, RenderOptions};
    let sk = Skeleton::standard();
    let a = rest_track(30, 0.0, |f| standing_root() + Vec3::X * (0.01 * f as f32));
    let b = rest_track(30, std::f32::consts::PI, |_| standing_root() + Vec3::new(0.0, 0.0, 2.5));
    let clip = Clip::from_rotations(&sk, FPS, &[a, b]).unwrap();
    let opts = RenderOptions { frames: 4, panel_width: 200, panel_height: 260, ..RenderOptions::default() };
    let png = filmstrip_png(&clip, &opts).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let pm = tiny_skia::Pixmap::decode_png(&png).unwrap();
    assert_eq!((pm.width(), pm.height()), (4 * 200 + 3 * 4, 260));
    let bg = opts.background;
    let count = |pm: &tiny_skia::Pixmap, pred: &dyn Fn([u8; 4]) -> bool| {
        pm.pixels().iter().filter(|p| pred([p.red(), p.green(), p.blue(), p.alpha()])).count()
    };
    let total = (pm.width() * pm.height()) as usize;
    let non_bg = count(&pm, &|c| c != bg && c != [255, 255, 255, 255]);
    assert!(non_bg > total / 25 && non_bg < total / 2, "{non_bg} of {total} pixels drawn");
    // Both persons' colours show up.
    let near = |c: [u8; 4], rgb: [u8; 3]| (0..3).all(|i| (c[i] as i32 - rgb[i] as i32).abs() < 12);
    for rgb in &opts.person_colors[..2] {
        assert!(count(&pm, &|c| near(c, *rgb)) > 500, "colour {rgb:?} missing");
    }
    let red = |c: [u8; 4]| c[0] > 200 && c[1] < 60 && c[2] < 60;
    assert_eq!(count(&pm, &red), 0, "nothing to mark in a clean clip");
    // The same clip 5 cm under the ground: every panel is marked.
    let sunk = rest_clip(30, |_| standing_root() - Vec3::Y * 0.05);
    let pm = filmstrip(&sunk, &opts).unwrap();
    assert!(count(&pm, &red) > 4 * 2 * (200 + 260), "marks missing");
    // Bad options are errors.
    assert!(filmstrip(&clip, &RenderOptions { frames: 0, ..RenderOptions::default() }).is_err());
    assert!(filmstrip(&clip, &RenderOptions { panel_width: 5, ..RenderOptions::default() }).is_err());
}

fn cmu_dir() -> &'static str {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/cmu/")
}

/// Every CMU clip's metrics, recomputed, against the committed table (generated by
/// `scripts/metrics-cmu.sh`): the table covers every file, and each printed number matches.
#[test]
fn cmu_metrics_table_is_complete_and_current() {
    use physiinter::io::{load_bvh_clip, ImportOptions};
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/metrics-cmu.md")).unwrap();
    let rows: Vec<Vec<String>> = doc
        .lines()
        .filter(|l| l.starts_with("| ") && l.contains(".bvh"))
        .map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect())
        .collect();
    let mut covered = std::collections::BTreeSet::new();
    for row in &rows {
        let files: Vec<String> = row[0].split(" + ").map(|s| format!("{}{s}", cmu_dir())).collect();
        covered.extend(row[0].split(" + ").map(str::to_string));
        let opts = ImportOptions {
            fps_override: row[0].starts_with("18_01").then_some(120.0),
            ..ImportOptions::default()
        };
        let clip = load_bvh_clip(&files, &opts).unwrap();
        let m = compute(&clip).unwrap();
        let stale = |what: &str, printed: &str, value: f32| {
            let p: f32 = printed.parse().unwrap_or_else(|_| panic!("{}: bad {what} cell {printed:?}", row[0]));
            assert!(
                (p - value).abs() <= 0.06 + 0.01 * value.abs(),
                "{}: {what} is {value}, the table says {p}; regenerate with scripts/metrics-cmu.sh",
                row[0]
            );
        };
        assert_eq!(row[1], m.persons.to_string(), "{}", row[0]);
        assert_eq!(row[2], format!("{} @ {}", m.frames, m.fps), "{}", row[0]);
        stale("penetration", &row[3], m.penetration_mm);
        stale("float", &row[4], m.float_mm);
        stale("foot contact", &row[5], m.foot_contact_mm);
        stale("skate", &row[6], m.skate_cm_s);
        stale("PFC", &row[7], m.pfc);
        match m.interpenetration_cm3 {
            Some(v) => stale("interpenetration", &row[8], v),
            None => assert_eq!(row[8], "–"),
        }
        stale("MPJPE", &row[9], m.mpjpe_pos_rot_mm);
        // Sanity of the real data: finite, small pos-vs-rot gap (the importer writes FK-consistent
        // clips), the floor calibrated to within a few cm.
        assert!(m.mpjpe_pos_rot_mm < 1.0 && m.penetration_mm < 20.0 && m.float_mm < 100.0, "{m:?}");
    }
    let mut all = std::collections::BTreeSet::new();
    for e in std::fs::read_dir(cmu_dir()).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        if n.ends_with(".bvh") {
            all.insert(n);
        }
    }
    assert_eq!(covered, all, "docs/metrics-cmu.md must list every CMU file");
}

/// What the CMU data README says about the takes, seen through the metrics.
#[test]
fn cmu_takes_behave_as_described() {
    use physiinter::io::{load_bvh_clip, ImportOptions};
    let load = |a: &str, b: &str| {
        load_bvh_clip(&[format!("{}{a}.bvh", cmu_dir()), format!("{}{b}.bvh", cmu_dir())], &ImportOptions::default()).unwrap()
    };
    // 22_25: no contact (≥ 1.3 m apart) → no interpenetration, no hand contact.
    let far = load("22_25", "23_25");
    assert_eq!(compute(&far).unwrap().interpenetration_cm3, Some(0.0));
    assert!(hand_contact_mask(&far).unwrap().iter().all(|&c| !c));
    // 22_04: B's hand reaches A's shoulder.
    let comfort = load("22_04", "23_04");
    let gaps = hand_gaps_m(&comfort).unwrap();
    assert!(gaps.iter().cloned().fold(f32::INFINITY, f32::min) < 0.0, "the hand touches A");
    assert!(hand_contact_mask(&comfort).unwrap().iter().filter(|&&c| c).count() > 30);
    // 22_16: jumping jacks: flight frames float far more than contact frames.
    let jumps = load("22_16", "23_16");
    let mask = contact_mask(&jumps).unwrap();
    let (contact, flight) = float_split_mm(&jumps, &mask).unwrap();
    assert!(flight > 3.0 * contact, "contact {contact} mm, flight {flight} mm");
}

#[test]
fn one_frame_and_short_clips_are_measured() {
    let c = rest_clip(1, |_| standing_root() - Vec3::Y * 0.02);
    let m = compute(&c).unwrap();
    assert_eq!((m.frames, m.skate_cm_s, m.pfc, m.jerk), (1, 0.0, 0.0, 0.0));
    assert!((m.penetration_mm - 20.0).abs() < 1.0);
    let s = compute_series(&rest_clip(3, |_| standing_root())).unwrap();
    assert_eq!(s.lowest_surface_m.len(), 3);
    assert!(s.worst_penetration_frames(5).iter().all(|&(_, d)| d < 1e-3));
}
