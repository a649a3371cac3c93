//! Fuzz target: the model-bundle manifest loader (`Manifest::parse`, the same code
//! `Manifest::load` runs) on arbitrary text, and on the real manifest with one field replaced
//! by a fuzzer-chosen value (enormous shapes, negative or fractional numbers, wrong types).
//!
//! Shared by the cargo-fuzz target `fuzz/fuzz_targets/manifest.rs` and the CI replay
//! `tests/reliability_fuzz.rs`.
use physiinter::generator::Manifest;
use serde_json::{json, Value};

/// The shipped random-weight bundle's manifest, as checked in with the corpus
/// (`fuzz/corpus/manifest/real` = a mode byte, then the manifest).
fn real() -> &'static str {
    static REAL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    REAL.get_or_init(|| {
        let d = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let root = if d.ends_with("fuzz") { d.parent().unwrap() } else { d };
        let b = std::fs::read(root.join("fuzz/corpus/manifest/real")).expect("fuzz/corpus/manifest/real");
        String::from_utf8(b[1..].to_vec()).unwrap()
    })
}

const FIELDS: &[&str] = &[
    "format_version", "fps", "max_frames", "min_frames", "persons", "joints", "feature_dim",
    "frames_per_token", "mean", "std", "diffusion/train_steps", "diffusion/alphas_cumprod",
    "diffusion/prediction", "sampler/steps", "sampler/guidance_scale", "sampler/eta",
    "text_encoder/max_tokens", "text_encoder/dim", "text_encoder/inputs", "denoiser/inputs/x",
    "denoiser/output", "name",
];

fn value(b: &[u8]) -> Value {
    let n = |i: usize| b.get(i).copied().unwrap_or(0);
    let u64v = u64::from_le_bytes(std::array::from_fn(|i| n(2 + i)));
    match n(1) % 10 {
        0 => json!(u64v),
        1 => json!(-(u64v as i64 >> 1)),
        2 => json!(f64::from_bits(u64v)), // NaN/Inf become null
        3 => json!(u64v as f64 * 1e-3),
        4 => Value::Array((0..(u64v % 3000) as usize).map(|i| json!((i as f64) * 1e-3)).collect()),
        5 => json!(String::from_utf8_lossy(&b[b.len().min(10)..])),
        6 => Value::Null,
        7 => json!({ "x": u64v }),
        8 => Value::Array(vec![json!("a"); (u64v % 4) as usize]),
        _ => json!(1e300),
    }
}

/// Run one fuzz input (panics on a finding).
pub fn run(data: &[u8]) {
    let Some((&mode, rest)) = data.split_first() else { return };
    let result = if mode < 128 {
        Manifest::parse(&String::from_utf8_lossy(rest))
    } else {
        let mut m: Value = serde_json::from_str(real()).expect("the shipped manifest parses");
        let path = FIELDS[rest.first().copied().unwrap_or(0) as usize % FIELDS.len()];
        let mut slot = &mut m;
        for key in path.split('/') {
            slot = slot.get_mut(key).expect("field exists");
        }
        *slot = value(rest);
        Manifest::parse(&m.to_string())
    };
    if let Ok(m) = result {
        // Whatever is accepted respects the format's bounds (docs/bundle-format.md).
        assert_eq!(m.mean.len(), 264);
        assert_eq!(m.std.len(), 264);
        assert!(m.max_frames <= 100_000 && m.min_frames >= 1);
        assert!(m.fps.is_finite() && m.fps > 0.0);
        assert!(m.persons >= 1 && m.persons <= 16);
    }
}
