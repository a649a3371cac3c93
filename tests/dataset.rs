//! Dataset build: determinism, the InterHuman-layout reader, and rejection of bad inputs.

use std::path::{Path, PathBuf};

use physiinter::dataset::{self, interhuman, BuildOptions};
use physiinter::Skeleton;

fn cmu() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/cmu"))
}

fn fixture(p: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/")).join(p)
}

/// A folder with copies of some CMU files and a caption file listing `listed`.
fn cmu_subset(files: &[&str], captions_json: &str) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    for f in files {
        std::fs::copy(cmu().join(f), d.path().join(f)).unwrap();
    }
    std::fs::write(d.path().join("captions.json"), captions_json).unwrap();
    d
}

const PAIR_CAPTIONS: &str = r#"{"clips": [
  {"files": ["20_11.bvh", "21_11.bvh"], "captions": ["two people high five", "they slap hands"]},
  {"files": ["131_01.bvh"], "captions": ["walks forward and stops"]},
  {"files": ["131_02.bvh"], "captions": ["struts forward"]}]}"#;

fn raw() -> BuildOptions {
    BuildOptions { raw: true, ..Default::default() }
}

#[test]
fn build_is_deterministic_and_writes_consistent_arrays() {
    let d = cmu_subset(&["20_11.bvh", "21_11.bvh", "131_01.bvh", "131_02.bvh"], PAIR_CAPTIONS);
    let srcs = vec![d.path().to_path_buf()];
    let a = dataset::build(&srcs, &raw(), None).unwrap();
    let b = dataset::build(&srcs, &raw(), None).unwrap();
    // 1 real pair + 2 composed (2 singles, each with the other), each mirrored, all swapped
    assert_eq!(a.samples.len(), 12);
    assert_eq!(a.samples.iter().filter(|s| s.composed).count(), 8);
    assert_eq!(a.samples.iter().filter(|s| s.mirrored).count(), 6);
    assert_eq!(a.samples.iter().filter(|s| s.swapped).count(), 6);
    let out = tempfile::tempdir().unwrap();
    let (pa, pb) = (out.path().join("a.npz"), out.path().join("b.npz"));
    a.write_npz(&pa).unwrap();
    b.write_npz(&pb).unwrap();
    assert_eq!(std::fs::read(&pa).unwrap(), std::fs::read(&pb).unwrap(), "npz must be byte-identical");
    for s in &a.samples {
        assert_eq!(s.clip.persons(), 2);
        assert!((s.clip.fps() - 30.0).abs() < 1e-3);
        assert!(s.clip.frames() >= dataset::MIN_FRAMES);
        // canonical: person A's root at x = z = 0 in frame 0
        let r = s.clip.root(0, 0);
        assert!(r.x.abs() < 1e-3 && r.z.abs() < 1e-3, "{} root {r}", s.name);
    }
    // composed pairs carry the relation and a caption naming both persons
    let c = a.samples.iter().find(|s| s.composed).unwrap();
    assert!(!c.relation.is_empty());
    assert!(c.captions[0].contains("the first person") && c.captions[0].contains("the second person"));
    assert!(a.std.iter().all(|&s| s >= 0.01) && a.mean.len() == 264);
    // npz holds the documented arrays
    let z = zip::ZipArchive::new(std::fs::File::open(&pa).unwrap()).unwrap();
    let names: Vec<&str> = z.file_names().collect();
    for k in ["motion.npy", "mask.npy", "captions.npy", "mean.npy", "std.npy", "composed.npy"] {
        assert!(names.contains(&k), "{k} missing from {names:?}");
    }
}

#[test]
fn mapping_is_required_unless_raw_and_failures_are_dropped() {
    let d = cmu_subset(&["20_11.bvh", "21_11.bvh", "131_01.bvh", "131_02.bvh"], PAIR_CAPTIONS);
    let srcs = vec![d.path().to_path_buf()];
    let e = dataset::build(&srcs, &BuildOptions::default(), None).unwrap_err().to_string();
    assert!(e.contains("--raw"), "{e}");
    // a mapping that fails on the first clip: it is dropped and listed
    let map = |clips: &[physiinter::Clip]| {
        clips
            .iter()
            .enumerate()
            .map(|(i, c)| if i == 0 { Err("fell over".to_string()) } else { Ok(c.clone()) })
            .collect::<Vec<_>>()
    };
    let opts = BuildOptions { mirror: false, swap: false, ..Default::default() };
    let ds = dataset::build(&srcs, &opts, Some(&map)).unwrap();
    assert_eq!(ds.dropped.len(), 1);
    assert_eq!(ds.dropped[0].1, "fell over");
    assert_eq!(ds.samples.len(), 2);
    assert!(ds.samples.iter().all(|s| s.mapped));
}

#[test]
fn rejects_captions_that_do_not_match_the_clips() {
    // lists a file that is not there
    let d = cmu_subset(&["131_01.bvh", "131_02.bvh"], r#"{"clips": [
        {"files": ["131_01.bvh"], "captions": ["walks"]},
        {"files": ["131_02.bvh"], "captions": ["walks"]},
        {"files": ["131_03.bvh"], "captions": ["walks"]}]}"#);
    let e = dataset::build(&[d.path().to_path_buf()], &raw(), None).unwrap_err().to_string();
    assert!(e.contains("does not match") && e.contains("131_03.bvh"), "{e}");
    // a file without captions
    let d = cmu_subset(&["131_01.bvh", "131_02.bvh"], r#"{"clips": [
        {"files": ["131_01.bvh"], "captions": ["walks"]}]}"#);
    let e = dataset::build(&[d.path().to_path_buf()], &raw(), None).unwrap_err().to_string();
    assert!(e.contains("131_02.bvh has no captions"), "{e}");
    // empty caption
    let d = cmu_subset(&["131_01.bvh"], r#"{"clips": [{"files": ["131_01.bvh"], "captions": [" "]}]}"#);
    assert!(dataset::build(&[d.path().to_path_buf()], &raw(), None).is_err());
}

fn deepmimic_file(frames: usize, root_y: &str) -> String {
    let rows: Vec<String> = (0..frames)
        .map(|i| {
            let mut r = vec!["0".to_string(); 44];
            r[0] = "0.0333333".into();
            r[2] = root_y.into();
            r[3] = format!("{}", i as f32 * 0.03);
            for o in [4, 8, 12, 16, 21, 25, 30, 35, 39] {
                r[o] = "1".into();
            }
            format!("[{}]", r.join(","))
        })
        .collect();
    format!("{{\"Loop\": \"none\", \"Frames\": [{}]}}", rows.join(","))
}

fn deepmimic_dir(a_frames: usize, b_frames: usize) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("humanoid3d_a.txt"), deepmimic_file(a_frames, "0.85")).unwrap();
    std::fs::write(d.path().join("humanoid3d_b.txt"), deepmimic_file(b_frames, "0.85")).unwrap();
    std::fs::write(
        d.path().join("captions.json"),
        r#"{"clips": [{"files": ["humanoid3d_a.txt"], "captions": ["walks"]},
                      {"files": ["humanoid3d_b.txt"], "captions": ["glides"]}]}"#,
    )
    .unwrap();
    d
}

#[test]
fn deepmimic_clips_compose_and_short_clips_are_rejected() {
    let ok = deepmimic_dir(40, 30);
    let ds = dataset::build(&[ok.path().to_path_buf()], &raw(), None).unwrap();
    assert_eq!(ds.samples.len(), 8); // a|b and b|a, each mirrored, all swapped
    assert!(ds.samples.iter().all(|s| s.clip.frames() == 30));
    let short = deepmimic_dir(40, 10);
    let e = dataset::build(&[short.path().to_path_buf()], &raw(), None).unwrap_err().to_string();
    assert!(e.contains("10 frames") && e.contains("at least 15"), "{e}");
}

#[test]
fn interhuman_layout_is_read() {
    let sk = Skeleton::standard();
    let root = fixture("interhuman");
    assert!(interhuman::is_interhuman(&root));
    let s = interhuman::read_interhuman(&root, 30.0, &sk).unwrap();
    assert_eq!(s.len(), 2);
    assert_eq!(s[0].id, "1001");
    assert_eq!(s[0].captions.len(), 3);
    let c = &s[0].clip;
    assert_eq!((c.persons(), c.frames()), (2, 40));
    // Z-up source converted to Y-up: the pelvis is ~0.9 m above the floor, the head higher
    for p in 0..2 {
        let pel = c.position(p, 0, 0);
        assert!(pel.y > 0.7 && pel.y < 1.1, "pelvis {pel}");
        assert!(c.position(p, 0, 15).y > pel.y + 0.4);
    }
    // and it builds into samples
    let ds = dataset::build(&[root], &raw(), None).unwrap();
    assert_eq!(ds.samples.len(), 8);
    assert!(ds.samples.iter().all(|s| s.source == "interhuman"));
}

fn copy_dir(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let t = dst.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &t);
        } else {
            std::fs::copy(e.path(), t).unwrap();
        }
    }
}

#[test]
fn interhuman_nan_and_missing_pieces_are_rejected() {
    let d = tempfile::tempdir().unwrap();
    copy_dir(&fixture("interhuman"), d.path());
    let f = d.path().join("motions/person2/1002.npy");
    let mut bytes = std::fs::read(&f).unwrap();
    let n = bytes.len();
    bytes[n - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&f, bytes).unwrap();
    let e = dataset::build(&[d.path().to_path_buf()], &raw(), None).unwrap_err();
    assert!(matches!(e, physiinter::Error::NonFinite(_)), "{e}");
    assert!(e.to_string().contains("1002.npy"), "{e}");
    std::fs::remove_file(d.path().join("annots/1001.txt")).unwrap();
    let e = dataset::build(&[d.path().to_path_buf()], &raw(), None).unwrap_err().to_string();
    assert!(e.contains("1001.txt"), "{e}");
}

#[test]
fn physical_mapping_through_the_tracker_keeps_clips_consistent() {
    let d = cmu_subset(
        &["20_11.bvh", "21_11.bvh"],
        r#"{"clips": [{"files": ["20_11.bvh", "21_11.bvh"], "captions": ["two people high five"]}]}"#,
    );
    let (map, stats) = dataset::tracker_mapping(0.5).unwrap();
    let opts = BuildOptions { swap: false, ..Default::default() };
    let ds = dataset::build(&[d.path().to_path_buf()], &opts, Some(&map)).unwrap();
    let st = stats.lock().clone();
    assert_eq!(st.mapped + st.failed, 1);
    assert_eq!(ds.samples.len(), 2 * st.mapped);
    let sk = Skeleton::standard();
    for s in &ds.samples {
        assert!(s.mapped);
        // the mapped clip is rebuilt from simulated rotations: positions agree with FK
        let (max, _) = s.clip.consistency(&sk);
        assert!(max < 1e-3, "{}: pos vs FK {max} m", s.name);
    }
    assert!(st.penetration_mm[1] <= st.penetration_mm[0] + 1.0, "{st:?}");
}
