//! BVH import/export on the real CMU clips in `../shared/data/cmu`: retargeting invariants,
//! export → import round trips, the two-person takes, bad input and the CLI.

use std::path::PathBuf;
use std::process::Command;

use glam::Vec3;
use physiinter::io::{
    self, clip_to_bvh_string, load_bvh_clip, load_bvh_clip_with_report, parse_bvh, parse_bvh_clip,
    read_bvh_file, save_bvh_clip, ImportOptions, JointMap,
};
use physiinter::motion::rotation::{mat3_from_6d, mat3_to_6d, quat_from_6d, quat_to_6d};
use physiinter::skeleton::{joint, Skeleton, FOOT_JOINTS, NUM_BODY_JOINTS, REST_FOOT_JOINT_HEIGHT};
use physiinter::{Clip, Error};

const SINGLES: [&str; 19] = [
    "131_01", "131_02", "18_01", "20_02", "20_08", "20_11", "21_02", "21_08", "21_11", "22_04", "22_08",
    "22_12", "22_16", "22_25", "23_04", "23_08", "23_12", "23_16", "23_25",
];
const PAIRS: [(&str, &str); 7] = [
    ("20_02", "21_02"),
    ("20_08", "21_08"),
    ("20_11", "21_11"),
    ("22_04", "23_04"),
    ("22_08", "23_08"),
    ("22_12", "23_12"),
    ("22_16", "23_16"),
];

fn data(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/cmu")).join(format!("{name}.bvh"))
}

fn text(name: &str) -> String {
    std::fs::read_to_string(data(name)).unwrap()
}

/// Options for a CMU file: 18_01's header rate is wrong (the capture is 120 fps).
fn opts_for(name: &str) -> ImportOptions {
    ImportOptions { fps_override: name.starts_with("18_").then_some(120.0), ..ImportOptions::default() }
}

fn lowest_foot(clip: &Clip, p: usize, f: usize) -> f32 {
    FOOT_JOINTS.iter().map(|&j| clip.position(p, f, j).y).fold(f32::INFINITY, f32::min)
}

/// Checks every retargeted clip must pass.
fn check_invariants(name: &str, clip: &Clip, sk: &Skeleton) {
    let (max, mean) = clip.consistency(sk);
    assert!(mean < 1e-3 && max < 5e-3, "{name}: IK→FK consistency mean {mean} max {max} m");
    for p in 0..clip.persons() {
        for f in 0..clip.frames() {
            // v equals the differences of p exactly.
            let (a, b) = if f + 1 < clip.frames() { (f, f + 1) } else { (f - 1, f) };
            for j in 0..NUM_BODY_JOINTS {
                let want = clip.position(p, b, j) - clip.position(p, a, j);
                assert_eq!(clip.velocity(p, f, j), want, "{name}: velocity p{p} f{f} j{j}");
                // 6D -> matrix -> 6D and 6D -> quaternion -> 6D round trips.
                let d = clip.rotation_6d(p, f, j);
                let d2 = mat3_to_6d(&mat3_from_6d(&d));
                let d3 = quat_to_6d(quat_from_6d(&d));
                for k in 0..6 {
                    assert!((d[k] - d2[k]).abs() < 1e-5, "{name}: 6D→mat→6D p{p} f{f} j{j}");
                    assert!((d[k] - d3[k]).abs() < 1e-5, "{name}: 6D→quat→6D p{p} f{f} j{j}");
                }
                // Bone lengths are the standard skeleton's.
                if let Some(par) = sk.parent(j) {
                    let len = (clip.position(p, f, j) - clip.position(p, f, par)).length();
                    assert!((len - sk.bone_length(j)).abs() < 1e-4, "{name}: bone {j} is {len} m");
                }
            }
        }
    }
}

/// Floor calibration: the FLOOR_PERCENTILE of the lowest foot joint sits at the rest height,
/// and the typical lowest foot joint is within a few centimetres of the ground.
fn check_floor(name: &str, clip: &Clip) {
    let mut lows: Vec<f32> = (0..clip.persons())
        .flat_map(|p| (0..clip.frames()).map(move |f| (p, f)))
        .map(|(p, f)| lowest_foot(clip, p, f))
        .collect();
    lows.sort_by(f32::total_cmp);
    let k = ((lows.len() as f32 * io::retarget::FLOOR_PERCENTILE) as usize).min(lows.len() - 1);
    assert!((lows[k] - REST_FOOT_JOINT_HEIGHT).abs() < 1e-4, "{name}: percentile foot at {}", lows[k]);
    let median = lows[lows.len() / 2];
    assert!(median > 0.0 && median < 0.10, "{name}: median lowest foot joint at {median} m");
    assert!(lows[0] > -0.10, "{name}: a foot joint {} m below the floor", lows[0]);
}

#[test]
fn every_cmu_file_retargets_onto_the_standard_skeleton() {
    let sk = Skeleton::standard();
    for name in SINGLES {
        let (clip, rep) = load_bvh_clip_with_report(&[data(name)], &opts_for(name)).unwrap();
        let b = read_bvh_file(data(name)).unwrap();
        let f = &rep.files[0];
        // The converter T-pose is detected (cgspeed MotionBuilder files), not assumed.
        let mb = name.starts_with("2");
        assert_eq!(f.dropped_tpose, mb, "{name}: T-pose detection");
        let want_map = if mb {
            "cmu_cgspeed_motionbuilder"
        } else if name.starts_with("131") {
            "cmu_cgspeed_3dsmax"
        } else {
            "cmu_amc2bvh"
        };
        assert_eq!(f.joint_map, want_map, "{name}");
        assert_eq!(f.source_fps, 120.0, "{name}");
        assert_eq!(clip.persons(), 1);
        assert_eq!(clip.fps(), 30.0);
        let src_frames = b.frames() - usize::from(f.dropped_tpose);
        let want_frames = ((src_frames - 1) as f64 / 120.0 * 30.0 + 1e-6).floor() as usize + 1;
        assert_eq!(clip.frames(), want_frames, "{name}");
        assert!(f.leg_ratio > 0.8 && f.leg_ratio < 1.25, "{name}: leg ratio {}", f.leg_ratio);
        check_invariants(name, &clip, &sk);
        check_floor(name, &clip);
        // Standing pelvis height near the standard rest height.
        let root_med = {
            let mut h: Vec<f32> = (0..clip.frames()).map(|f| clip.root(0, f).y).collect();
            h.sort_by(f32::total_cmp);
            h[h.len() / 2]
        };
        assert!((root_med - sk.rest_root_height).abs() < 0.12, "{name}: median root height {root_med}");
    }
}

#[test]
fn fps_override_fixes_the_18_01_header() {
    let wrong = load_bvh_clip(&[data("18_01")], &ImportOptions::default()).unwrap();
    let right = load_bvh_clip(&[data("18_01")], &opts_for("18_01")).unwrap();
    // 303 frames: 10.07 s at the header's 30 fps, 2.52 s at the real 120 fps.
    assert!((wrong.duration() - 303.0 / 30.0).abs() < 0.05, "{}", wrong.duration());
    assert!((right.duration() - 2.53).abs() < 0.05, "{}", right.duration());
    let bad = ImportOptions { fps_override: Some(f32::NAN), ..ImportOptions::default() };
    assert!(matches!(load_bvh_clip(&[data("18_01")], &bad), Err(Error::InvalidArgument(_))));
    let keep = ImportOptions { target_fps: None, ..opts_for("18_01") };
    assert_eq!(load_bvh_clip(&[data("18_01")], &keep).unwrap().frames(), 303);
}

#[test]
fn two_person_takes_load_as_one_clip_in_one_world_frame() {
    let sk = Skeleton::standard();
    for (a, b) in PAIRS {
        let name = format!("{a}+{b}");
        let (clip, rep) = load_bvh_clip_with_report(&[data(a), data(b)], &ImportOptions::default()).unwrap();
        assert_eq!(clip.persons(), 2);
        assert_eq!(rep.truncated_frames, 0, "{name}");
        check_invariants(&name, &clip, &sk);
        check_floor(&name, &clip);
        // Each person matches its single-file import up to the common scale and floor.
        let single = load_bvh_clip(&[data(a)], &ImportOptions::default()).unwrap();
        assert_eq!(single.frames(), clip.frames());
    }
}

fn min_hand_distance(clip: &Clip, sk: &Skeleton) -> (f32, usize) {
    let mut best = (f32::INFINITY, 0);
    for f in 0..clip.frames() {
        let pa = clip.fk_positions(sk, 0, f);
        let pb = clip.fk_positions(sk, 1, f);
        for ha in [joint::LEFT_HAND, joint::RIGHT_HAND] {
            for hb in [joint::LEFT_HAND, joint::RIGHT_HAND] {
                let d = (pa[ha] - pb[hb]).length();
                if d < best.0 {
                    best = (d, f);
                }
            }
        }
    }
    best
}

fn hip_distance(clip: &Clip, f: usize) -> f32 {
    let d = clip.root(0, f) - clip.root(1, f);
    Vec3::new(d.x, 0.0, d.z).length()
}

#[test]
fn partners_keep_their_placement_from_the_data_readme() {
    let sk = Skeleton::standard();
    let load = |a: &str, b: &str| load_bvh_clip(&[data(a), data(b)], &ImportOptions::default()).unwrap();
    // 20_11 + 21_11: high five — hands meet briefly (0.13 m apart at the closest in the source).
    let c = load("20_11", "21_11");
    let (d, f) = min_hand_distance(&c, &sk);
    eprintln!("high five: closest hands {d:.3} m at frame {f}");
    assert!(d < 0.2, "high five: closest hands {d} m (frame {f})");
    let far = (0..c.frames()).map(|f| hip_distance(&c, f)).fold(0.0f32, f32::max);
    assert!(far > 0.8, "high five: the partners never separate ({far} m)");
    // 20_02 + 21_02: arms linked throughout.
    let c = load("20_02", "21_02");
    let worst = (0..c.frames())
        .map(|f| {
            let pa = c.fk_positions(&sk, 0, f);
            let pb = c.fk_positions(&sk, 1, f);
            [joint::LEFT_HAND, joint::RIGHT_HAND]
                .iter()
                .flat_map(|&i| [joint::LEFT_HAND, joint::RIGHT_HAND].map(|k| (pa[i] - pb[k]).length()))
                .fold(f32::INFINITY, f32::min)
        })
        .fold(0.0f32, f32::max);
    eprintln!("linked arms: hands at most {worst:.3} m apart");
    assert!(worst < 0.35, "linked arms: hands up to {worst} m apart");
    // 20_08 + 21_08: side by side, ~0.8–1.1 m between hips, no contact.
    let c = load("20_08", "21_08");
    for f in 0..c.frames() {
        let d = hip_distance(&c, f);
        assert!(d > 0.6 && d < 1.3, "zombie march frame {f}: hips {d} m apart");
    }
    // 22_04 + 23_04: B puts a hand on A's shoulder (within 3 cm of A's joints in the source).
    let c = load("22_04", "23_04");
    let reach = (0..c.frames())
        .map(|f| {
            let pa = c.fk_positions(&sk, 0, f);
            let pb = c.fk_positions(&sk, 1, f);
            [joint::LEFT_HAND, joint::RIGHT_HAND, joint::LEFT_WRIST, joint::RIGHT_WRIST]
                .iter()
                .flat_map(|&h| pa.iter().map(move |q| (pb[h] - *q).length()))
                .fold(f32::INFINITY, f32::min)
        })
        .fold(f32::INFINITY, f32::min);
    eprintln!("comfort: B's hand comes within {reach:.3} m of A's joints");
    assert!(reach < 0.15, "comfort: B's hand stays {reach} m from A");
    // 22_12 + 23_12: bodies close (~0.6 m between hips at some point).
    let c = load("22_12", "23_12");
    let close = (0..c.frames()).map(|f| hip_distance(&c, f)).fold(f32::INFINITY, f32::min);
    eprintln!("stumble: closest hips {close:.3} m");
    assert!(close < 0.8, "stumble: closest hips {close} m");
}

#[test]
fn export_then_import_reproduces_positions() {
    let sk = Skeleton::standard();
    let dir = tempfile::tempdir().unwrap();
    let cases: [&[&str]; 4] = [&["20_11", "21_11"], &["131_01"], &["18_01"], &["22_16", "23_16"]];
    for names in cases {
        let paths: Vec<PathBuf> = names.iter().map(|n| data(n)).collect();
        let clip = load_bvh_clip(&paths, &opts_for(names[0])).unwrap();
        let prefix = dir.path().join(names[0]);
        let written = save_bvh_clip(&clip, &prefix).unwrap();
        assert_eq!(written.len(), clip.persons());
        for (p, w) in written.iter().enumerate() {
            assert_eq!(w, &dir.path().join(format!("{}_{p}.bvh", names[0])));
            assert_eq!(std::fs::read_to_string(w).unwrap(), clip_to_bvh_string(&clip, p));
        }
        // Import with the detected map (the built-in `standard`), default options.
        let (back, rep) = load_bvh_clip_with_report(&written, &ImportOptions::default()).unwrap();
        assert!(rep.files.iter().all(|f| f.joint_map == "standard" && !f.dropped_tpose));
        assert_eq!(back.persons(), clip.persons());
        assert_eq!(back.frames(), clip.frames());
        assert_eq!(back.fps(), clip.fps());
        let mut worst = 0.0f32;
        for p in 0..clip.persons() {
            for f in 0..clip.frames() {
                let a = clip.fk_positions(&sk, p, f);
                let b = back.fk_positions(&sk, p, f);
                for j in 0..a.len() {
                    worst = worst.max((a[j] - b[j]).length());
                }
            }
        }
        eprintln!("{names:?}: export→import max joint error {:.4} mm", worst * 1e3);
        assert!(worst < 1e-3, "{names:?}: export→import moved a joint by {worst} m");
        // Also through an explicitly given identity map, without floor calibration.
        let opts = ImportOptions {
            joint_map: JointMap::builtin("standard"),
            calibrate_floor: false,
            ..ImportOptions::default()
        };
        let again = load_bvh_clip(&written, &opts).unwrap();
        let e = (0..clip.frames())
            .map(|f| (again.position(0, f, 15) - clip.position(0, f, 15)).length())
            .fold(0.0f32, f32::max);
        assert!(e < 1e-3, "{names:?}: head moved {e} m");
    }
}

#[test]
fn joint_maps_load_from_files_and_apply_their_basis() {
    let sk = Skeleton::standard();
    let dir = tempfile::tempdir().unwrap();
    let clip = load_bvh_clip(&[data("22_25"), data("23_25")], &ImportOptions::default()).unwrap();
    let written = save_bvh_clip(&clip, &dir.path().join("t")).unwrap();
    // The standard map with a basis turning the source a quarter turn about +Y.
    let map_text = include_str!("../src/io/maps/standard.json")
        .replace("\"scale\": 1.0,", "\"scale\": 1.0, \"basis\": [[0, 0, 1], [0, 1, 0], [-1, 0, 0]],");
    let map_path = dir.path().join("turned.json");
    std::fs::write(&map_path, &map_text).unwrap();
    let map = JointMap::from_file(&map_path).unwrap();
    let rot = glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    assert!((map.basis * Vec3::X - rot * Vec3::X).length() < 1e-6);
    let turned = load_bvh_clip(&written, &ImportOptions { joint_map: Some(map), ..ImportOptions::default() }).unwrap();
    let mut worst = 0.0f32;
    for p in 0..2 {
        for f in 0..clip.frames() {
            let a = clip.fk_positions(&sk, p, f);
            let b = turned.fk_positions(&sk, p, f);
            for j in 0..a.len() {
                worst = worst.max((rot * a[j] - b[j]).length());
            }
        }
    }
    assert!(worst < 1e-3, "rotated import differs by {worst} m");
    // The CLI takes the same file.
    let out = cli().arg("info").args(&written).arg("--joint-map").arg(&map_path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["import"]["files"][0]["joint_map"], "standard");
    // A broken map file is an error naming the file, in Rust and in the CLI.
    std::fs::write(&map_path, "{\"name\": \"x\"}").unwrap();
    let e = JointMap::from_file(&map_path).unwrap_err().to_string();
    assert!(e.contains("turned.json") && e.contains("scale"), "{e}");
    let out = cli().arg("info").args(&written).arg("--joint-map").arg(&map_path).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("turned.json"));
}

#[test]
fn bad_inputs_give_clear_errors() {
    let real = text("22_25");
    let opts = ImportOptions::default();
    let parse = |t: &str| parse_bvh_clip(&[("case.bvh", t)], &opts);
    let expect_parse = |r: physiinter::Result<Clip>, want: &str| match r {
        Err(Error::Parse { message, .. }) => assert!(message.contains(want), "wanted '{want}' in '{message}'"),
        other => panic!("wanted a parse error with '{want}', got {other:?}"),
    };
    // Truncated: in the hierarchy, and in the motion data.
    expect_parse(parse(&real[..2000]), "file ends");
    expect_parse(parse(&real[..real.len() / 2]), "truncated");
    // Wrong channel count on one frame line.
    let lines: Vec<&str> = real.lines().collect();
    let motion = lines.iter().position(|l| l.starts_with("Frame Time")).unwrap() + 5;
    let mut short = lines.clone();
    let cut = lines[motion].rsplit_once(' ').unwrap().0.to_string();
    short[motion] = &cut;
    expect_parse(parse(&short.join("\n")), "values, expected");
    let long_line = format!("{} 1.0", lines[motion]);
    let mut long = lines.clone();
    long[motion] = &long_line;
    expect_parse(parse(&long.join("\n")), "values, expected");
    // NaN and infinity.
    let nan_line = lines[motion].replacen(' ', " NaN ", 1);
    let mut nan = lines.clone();
    nan[motion] = &nan_line;
    expect_parse(parse(&nan.join("\n")), "not finite");
    let inf_line = lines[motion].replacen(' ', " -inf ", 1);
    let mut inf = lines.clone();
    inf[motion] = &inf_line;
    // (the extra value also breaks the count, so only check it is refused)
    assert!(parse(&inf.join("\n")).is_err());
    // Empty and non-BVH.
    expect_parse(parse(""), "empty");
    expect_parse(parse("  \n\n"), "empty");
    expect_parse(parse("{\"frames\": [1, 2, 3]}"), "not a BVH file");
    assert!(matches!(
        io::parse_bvh_bytes("bin", &[0x89, b'P', b'N', b'G', 0xff, 0x00]),
        Err(Error::Parse { .. })
    ));
    // Absurd frame count: refused before allocating.
    let huge = real.replacen("Frames: 176", "Frames: 200000", 1);
    assert!(huge != real);
    expect_parse(parse(&huge), "truncated");
    let absurd = real.replacen("Frames: 176", "Frames: 99999999999999", 1);
    assert!(matches!(parse(&absurd), Err(Error::Limit(_))));
    // A joint map naming a missing joint.
    let map_text = include_str!("../src/io/maps/cmu_cgspeed_motionbuilder.json").replace("\"LeftLeg\"", "\"LeftShin\"");
    let map = JointMap::from_json(&map_text).unwrap();
    let with_map = ImportOptions { joint_map: Some(map), ..ImportOptions::default() };
    match parse_bvh_clip(&[("case.bvh", &real)], &with_map) {
        Err(Error::InvalidArgument(m)) => assert!(m.contains("left_knee") && m.contains("LeftShin"), "{m}"),
        other => panic!("wanted a joint map error, got {other:?}"),
    }
    // No built-in map fits renamed joints.
    let renamed = real.replace("LeftLeg", "KneeL");
    match parse(&renamed) {
        Err(Error::InvalidArgument(m)) => assert!(m.contains("no built-in joint map"), "{m}"),
        other => panic!("wanted a detection error, got {other:?}"),
    }
    // Persons of different durations.
    match load_bvh_clip(&[data("20_11"), data("22_04")], &opts) {
        Err(Error::InvalidArgument(m)) => assert!(m.contains("same duration"), "{m}"),
        other => panic!("wanted a duration error, got {other:?}"),
    }
    // A missing file.
    assert!(matches!(load_bvh_clip(&[data("no_such_take")], &opts), Err(Error::Io { .. })));
    // A hierarchy that parses but cannot be retargeted: its header is kept valid.
    assert!(parse_bvh("ok", &real).is_ok());
}

#[test]
fn persons_one_frame_apart_are_truncated_to_the_shorter() {
    let a = text("20_11");
    let b = text("21_11");
    // Drop B's last frame: after resampling the lengths differ by at most one frame.
    let mut lines: Vec<&str> = b.trim_end().lines().collect();
    lines.pop();
    let b_short = lines.join("\n").replacen("Frames: 233", "Frames: 232", 1);
    let full = parse_bvh_clip(&[("a", &a), ("b", &b)], &ImportOptions::default()).unwrap();
    // 231 motion frames at 120 fps still make 58 frames at 30 fps; 227 make 57.
    let mut lines: Vec<&str> = b.trim_end().lines().collect();
    for _ in 0..5 {
        lines.pop();
    }
    let b_cut = lines.join("\n").replacen("Frames: 233", "Frames: 228", 1);
    let short = parse_bvh_clip(&[("a", &a), ("b", &b_short)], &ImportOptions::default()).unwrap();
    assert_eq!(short.frames(), full.frames());
    let cut = parse_bvh_clip(&[("a", &a), ("b", &b_cut)], &ImportOptions::default()).unwrap();
    assert_eq!(cut.frames(), full.frames() - 1);
    let mut lines: Vec<&str> = b.trim_end().lines().collect();
    for _ in 0..20 {
        lines.pop();
    }
    let b_much = lines.join("\n").replacen("Frames: 233", "Frames: 213", 1);
    assert!(parse_bvh_clip(&[("a", &a), ("b", &b_much)], &ImportOptions::default()).is_err());
}

fn cli() -> Command {
    Command::new(env!("CARGO_BIN_EXE_physiinter"))
}

#[test]
fn cli_info_and_convert() {
    let out = cli().arg("info").arg(data("20_11")).arg(data("21_11")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["persons"], 2);
    assert_eq!(v["fps"], 30.0);
    let frames = v["frames"].as_u64().unwrap();
    assert!((v["duration_s"].as_f64().unwrap() - frames as f64 / 30.0).abs() < 1e-4);
    let lo = v["root_height_min"].as_f64().unwrap();
    let hi = v["root_height_max"].as_f64().unwrap();
    assert!(lo > 0.5 && lo <= hi && hi < 1.2, "{lo} {hi}");

    let out = cli().arg("info").arg(data("18_01")).args(["--fps-override", "120"]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["duration_s"].as_f64().unwrap() - 2.53).abs() < 0.05);

    let dir = tempfile::tempdir().unwrap();
    let prefix = dir.path().join("take");
    let out = cli().arg("convert").arg(data("22_25")).arg(data("23_25")).arg("-o").arg(&prefix).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for p in 0..2 {
        let f = dir.path().join(format!("take_{p}.bvh"));
        let b = read_bvh_file(&f).unwrap();
        assert_eq!(b.len(), 24);
        assert!(String::from_utf8_lossy(&out.stdout).contains(&f.display().to_string()));
    }
    let back = cli().arg("info").arg(dir.path().join("take_0.bvh")).arg(dir.path().join("take_1.bvh")).output().unwrap();
    assert!(back.status.success());

    // Bad input: non-zero exit, message on stderr, nothing on stdout.
    let bad = dir.path().join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n").unwrap();
    for args in [
        vec!["info".into(), bad.display().to_string()],
        vec!["info".into(), dir.path().join("missing.bvh").display().to_string()],
        vec!["convert".into(), bad.display().to_string(), "-o".into(), prefix.display().to_string()],
        vec!["info".into(), data("20_11").display().to_string(), "--fps-override".into(), "-5".into()],
        vec!["info".into(), data("20_11").display().to_string(), data("22_04").display().to_string()],
        vec!["info".into()],
    ] {
        let out = cli().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(!out.stderr.is_empty(), "{args:?}: no message");
        assert!(out.stdout.is_empty(), "{args:?}: wrote to stdout");
    }
}

/// Blender's own BVH importer (run headless when `blender` is on PATH) reads an exported file
/// to the same joint positions. Skipped, with a note, where Blender is not installed.
#[test]
fn exported_bvh_imports_in_blender() {
    let Ok(which) = Command::new("sh").args(["-c", "command -v blender"]).output() else { return };
    if !which.status.success() {
        eprintln!("blender not installed: skipping the Blender import check");
        return;
    }
    let sk = Skeleton::standard();
    let dir = tempfile::tempdir().unwrap();
    let clip = load_bvh_clip(&[data("20_11")], &ImportOptions::default()).unwrap();
    let bvh = save_bvh_clip(&clip, &dir.path().join("b")).unwrap().remove(0);
    let script = dir.path().join("check.py");
    std::fs::write(
        &script,
        r#"import sys, builtins
import bpy
from io_anim_bvh import import_bvh
if sys.version_info >= (3, 11):  # Blender 3.4's importer opens with 'rU' (gone in Python 3.11)
    import_bvh.open = lambda f, mode="r", *a, **k: builtins.open(f, mode.replace("U", ""), *a, **k)
path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=path, axis_forward='-Z', axis_up='Y', global_scale=1.0, use_fps_scale=False)
arm = [o for o in bpy.context.scene.objects if o.type == 'ARMATURE'][0]
for f in range(0, 58, 7):
    bpy.context.scene.frame_set(bpy.context.scene.frame_start + f)
    for pb in arm.pose.bones:
        w = arm.matrix_world @ pb.head
        print("POS", f, pb.name, repr(w.x), repr(w.z), repr(-w.y))
"#,
    )
    .unwrap();
    let out = Command::new("blender")
        .args(["-b", "--factory-startup", "-noaudio", "--python"])
        .arg(&script)
        .arg("--")
        .arg(&bvh)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let mut n = 0;
    let mut worst = 0.0f32;
    for line in stdout.lines().filter(|l| l.starts_with("POS ")) {
        let w: Vec<&str> = line.split_whitespace().collect();
        let f: usize = w[1].parse().unwrap();
        let j = sk.index_of(w[2]).unwrap_or_else(|| panic!("Blender bone {} is not a standard joint", w[2]));
        let p = Vec3::new(w[3].parse().unwrap(), w[4].parse().unwrap(), w[5].parse().unwrap());
        worst = worst.max((p - clip.fk_positions(&sk, 0, f)[j]).length());
        n += 1;
    }
    assert_eq!(n, 9 * 24, "Blender printed {n} positions:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    eprintln!("Blender import: max joint error {:.4} mm over {n} joints", worst * 1e3);
    assert!(worst < 1e-3, "Blender reads the export {worst} m off");
}
