//! Per-clip physical mapping on real CMU pairs (`physiinter::tracker::map_clip`): the issue's
//! quality targets hold on a pair with hand contact, and foot locking removes the solver's
//! residual foot slide (PFC) without moving the feet up or down.

use std::path::PathBuf;

use physiinter::io::{load_bvh_clip, ImportOptions};
use physiinter::tracker::{map_clip, BodyModel, MapReport, TrackerConfig};
use physiinter::Clip;

fn pair(take: &str, a: &str, b: &str) -> Clip {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/cmu"));
    let files = [dir.join(format!("{a}_{take}.bvh")), dir.join(format!("{b}_{take}.bvh"))];
    load_bvh_clip(&files, &ImportOptions::default()).unwrap()
}

fn map(cfg: &TrackerConfig, clip: &Clip) -> (Clip, MapReport) {
    let model = BodyModel::standard(cfg).unwrap();
    map_clip(&model, cfg, clip).unwrap()
}

#[test]
fn a_hand_contact_pair_meets_the_mapping_targets() {
    // 22_04 + 23_04: two people with hands in contact on most frames.
    let clip = pair("04", "22", "23");
    let (out, r) = map(&TrackerConfig::default(), &clip);
    let (b, a) = (&r.before, &r.after);
    assert!(a.penetration_mm <= 0.1 * b.penetration_mm, "penetration {} -> {}", b.penetration_mm, a.penetration_mm);
    assert!(a.skate_cm_s <= 0.4 * b.skate_cm_s + 1e-3, "skate {} -> {}", b.skate_cm_s, a.skate_cm_s);
    assert!(a.pfc <= 0.5 * b.pfc, "pfc {} -> {}", b.pfc, a.pfc);
    let (ib, ia) = (b.interpenetration_cm3.unwrap(), a.interpenetration_cm3.unwrap());
    assert!(ia <= 0.5 * ib, "interpenetration {ib} -> {ia}");
    assert!(r.float_contact_mm[1] <= 10.0, "float on contact frames {:?}", r.float_contact_mm);
    assert!(r.tracking_error_mm <= 40.0, "tracking {}", r.tracking_error_mm);
    assert!(r.success_rate >= 0.99, "success {}", r.success_rate);
    assert!(a.jerk <= 1.2 * b.jerk, "jerk {} -> {}", b.jerk, a.jerk);
    assert!(r.hand_contact_frames > 30, "the pair's hand contacts: {}", r.hand_contact_frames);
    assert!(r.hand_contact_kept >= 0.9, "hand contacts kept {}", r.hand_contact_kept);
    // The corrected clip is one consistent motion: positions are FK of its rotations.
    let (max, _) = out.consistency(&physiinter::skeleton::Skeleton::standard());
    assert!(max < 1e-3, "pos-vs-FK {max} m");
}

#[test]
fn foot_lock_removes_foot_slide_and_keeps_heights() {
    // 20_02 + 21_02: a walk, whose simulated swing feet land a little late and skid.
    let clip = pair("02", "20", "21");
    let on = TrackerConfig::default();
    assert!(on.foot_lock_speed > 0.0);
    let off = TrackerConfig { foot_lock_speed: 0.0, ..on.clone() };
    let (out_on, r_on) = map(&on, &clip);
    let (out_off, r_off) = map(&off, &clip);
    assert!(r_on.after.pfc < 0.6 * r_off.after.pfc, "pfc locked {} vs unlocked {}", r_on.after.pfc, r_off.after.pfc);
    // Heights and contact are unchanged by the hold.
    assert!(
        (r_on.float_contact_mm[1] - r_off.float_contact_mm[1]).abs() < 1.0,
        "float on contact frames locked {} vs unlocked {}",
        r_on.float_contact_mm[1],
        r_off.float_contact_mm[1]
    );
    assert!(r_on.after.penetration_mm <= r_off.after.penetration_mm + 0.5);
    assert!(r_on.after.skate_cm_s <= r_off.after.skate_cm_s + 0.5);
    // Only the legs move: the pelvis and the upper body are the unlocked ones.
    for p in 0..2 {
        for f in 0..clip.frames() {
            for j in [0, 3, 6, 9, 12, 15, 20, 21] {
                let d = (out_on.position(p, f, j) - out_off.position(p, f, j)).length();
                assert!(d < 1e-5, "person {p} frame {f} joint {j} moved {d} m");
            }
        }
    }
    // The legs stay close to the unlocked solution (a hold corrects millimetres of slide).
    assert!((r_on.tracking_error_mm - r_off.tracking_error_mm).abs() < 2.0);
    let (max, _) = out_on.consistency(&physiinter::skeleton::Skeleton::standard());
    assert!(max < 1e-3, "pos-vs-FK {max} m");
}
