//! Joint maps: data (JSON) that says which source BVH joints give each standard joint's
//! position, plus the source's unit scale and axes; the built-in maps, loading a user map, and
//! picking the map that fits a file's joint names.
//!
//! Format (see `src/io/maps/*.json`):
//! ```json
//! {
//!   "name": "cmu_cgspeed_motionbuilder",
//!   "description": "free text",
//!   "scale": 0.056444,
//!   "basis": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
//!   "joints": {
//!     "left_knee": ["LeftLeg"],
//!     "pelvis": { "between": [["LeftUpLeg"], ["RightUpLeg"]], "t": 0.5 }
//!   }
//! }
//! ```
//! - `scale`: metres per file unit. `basis` (optional, row-major, default identity): the
//!   rotation taking source axes to ours (Y up, facing +Z, +X = the body's left).
//! - `joints`: standard joint name → a list of source-name aliases (the first present in the
//!   file is used; a single string is accepted too), or `{"between": [A, B], "t": t}` for the
//!   point `A + t (B − A)` between two source joints (each an alias list). All 22 body joints
//!   are required; the hands (`left_hand`, `right_hand`) are optional, both or neither.
//! - Names match exactly; failing that, a unique case-insensitive match ignoring a namespace
//!   prefix (`mixamorig:Hips` matches `Hips`).

use std::path::Path;

use glam::{Mat3, Vec3};
use serde_json::Value;

use super::bvh::Bvh;
use crate::error::{Error, Result};
use crate::skeleton::{joint, JOINT_NAMES, NUM_BODY_JOINTS, NUM_JOINTS};

/// The built-in maps, in detection priority order: (file name, JSON text).
const BUILTIN: [(&str, &str); 4] = [
    ("standard.json", include_str!("maps/standard.json")),
    ("cmu_cgspeed_motionbuilder.json", include_str!("maps/cmu_cgspeed_motionbuilder.json")),
    ("cmu_cgspeed_3dsmax.json", include_str!("maps/cmu_cgspeed_3dsmax.json")),
    ("cmu_amc2bvh.json", include_str!("maps/cmu_amc2bvh.json")),
];

/// Where one standard joint's position comes from in the source skeleton.
#[derive(Clone, Debug, PartialEq)]
pub enum JointSource {
    /// The first of these source joint names present in the file.
    Joint(Vec<String>),
    /// The point `a + t (b − a)` between two source joints (each given by aliases).
    Between {
        /// Aliases of the first joint.
        a: Vec<String>,
        /// Aliases of the second joint.
        b: Vec<String>,
        /// Interpolation parameter in `[0, 1]`.
        t: f32,
    },
}

/// A joint map: standard joints ← source joints, with the source's unit scale and axes.
#[derive(Clone, Debug, PartialEq)]
pub struct JointMap {
    /// Short identifier (`"cmu_amc2bvh"`).
    pub name: String,
    /// Free-text description.
    pub description: String,
    /// Metres per source file unit.
    pub scale: f32,
    /// Rotation from source axes to the library's (Y up, facing +Z).
    pub basis: Mat3,
    /// Source per standard joint (index = standard joint id, 24 entries; `None` only for the
    /// hands).
    pub joints: Vec<Option<JointSource>>,
}

/// A source point of a map resolved against one file's joint indices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResolvedPoint {
    /// The position of source joint `i`.
    Joint(usize),
    /// `p[a] + t (p[b] − p[a])`.
    Between(usize, usize, f32),
}

impl ResolvedPoint {
    /// Evaluate on source joint positions.
    pub fn eval(&self, p: &[Vec3]) -> Vec3 {
        match *self {
            ResolvedPoint::Joint(i) => p[i],
            ResolvedPoint::Between(a, b, t) => p[a].lerp(p[b], t),
        }
    }
}

/// A joint map resolved against one file: one point per standard joint (22, or 24 with hands).
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedMap {
    /// Name of the map.
    pub map_name: String,
    /// Metres per source unit.
    pub scale: f32,
    /// Source axes → ours.
    pub basis: Mat3,
    /// Source point per standard joint, in standard joint order (22 or 24 entries).
    pub points: Vec<ResolvedPoint>,
}

impl ResolvedMap {
    /// Number of standard joints the map provides (22 or 24).
    pub fn n_joints(&self) -> usize {
        self.points.len()
    }

    /// Standard-skeleton joint positions in metres, in our axes, from source positions in file
    /// units. Writes `n_joints()` values into `out`.
    pub fn map_positions(&self, src: &[Vec3], out: &mut [Vec3]) {
        let m = self.basis * self.scale;
        for (o, pt) in out.iter_mut().zip(&self.points) {
            *o = m * pt.eval(src);
        }
    }
}

fn invalid(map: &str, msg: impl std::fmt::Display) -> Error {
    Error::invalid(format!("joint map '{map}': {msg}"))
}

fn aliases(map: &str, std_name: &str, v: &Value) -> Result<Vec<String>> {
    let list = match v {
        Value::String(s) => vec![s.clone()],
        Value::Array(a) => a
            .iter()
            .map(|x| {
                x.as_str()
                    .map(str::to_string)
                    .ok_or_else(|| invalid(map, format!("'{std_name}': aliases must be strings")))
            })
            .collect::<Result<Vec<_>>>()?,
        _ => return Err(invalid(map, format!("'{std_name}': expected a name or a list of names"))),
    };
    if list.is_empty() || list.iter().any(|s| s.trim().is_empty()) {
        return Err(invalid(map, format!("'{std_name}': empty alias list or empty name")));
    }
    Ok(list)
}

impl JointMap {
    /// Parse a map from its JSON text.
    pub fn from_json(text: &str) -> Result<JointMap> {
        let v: Value = serde_json::from_str(text)
            .map_err(|e| Error::invalid(format!("joint map is not valid JSON: {e}")))?;
        let obj = v.as_object().ok_or_else(|| Error::invalid("joint map: expected a JSON object"))?;
        let name = obj
            .get("name")
            .and_then(Value::as_str)
            .ok_or_else(|| Error::invalid("joint map: missing string field 'name'"))?
            .to_string();
        let description = obj.get("description").and_then(Value::as_str).unwrap_or("").to_string();
        let scale = obj
            .get("scale")
            .and_then(Value::as_f64)
            .ok_or_else(|| invalid(&name, "missing number field 'scale' (metres per file unit)"))?
            as f32;
        if !(scale.is_finite() && scale > 0.0) {
            return Err(invalid(&name, format!("scale must be positive, got {scale}")));
        }
        let basis = match obj.get("basis") {
            None | Some(Value::Null) => Mat3::IDENTITY,
            Some(b) => {
                let rows: Vec<Vec<f64>> = serde_json::from_value(b.clone())
                    .map_err(|_| invalid(&name, "'basis' must be a 3×3 array of numbers"))?;
                if rows.len() != 3 || rows.iter().any(|r| r.len() != 3) {
                    return Err(invalid(&name, "'basis' must be a 3×3 array of numbers"));
                }
                let r = |i: usize| Vec3::new(rows[0][i] as f32, rows[1][i] as f32, rows[2][i] as f32);
                let m = Mat3::from_cols(r(0), r(1), r(2));
                let ortho = (m.transpose() * m - Mat3::IDENTITY).abs().to_cols_array().iter().all(|e| *e < 1e-4);
                if !ortho || (m.determinant() - 1.0).abs() > 1e-4 {
                    return Err(invalid(&name, "'basis' must be a rotation matrix (orthonormal, determinant 1)"));
                }
                m
            }
        };
        let joints_obj = obj
            .get("joints")
            .and_then(Value::as_object)
            .ok_or_else(|| invalid(&name, "missing object field 'joints'"))?;
        let mut joints: Vec<Option<JointSource>> = vec![None; NUM_JOINTS];
        for (k, v) in joints_obj {
            let j = JOINT_NAMES
                .iter()
                .position(|n| n == k)
                .ok_or_else(|| invalid(&name, format!("'{k}' is not a standard joint name (see skeleton::JOINT_NAMES)")))?;
            let src = match v {
                Value::Object(o) => {
                    let pair = o
                        .get("between")
                        .and_then(Value::as_array)
                        .filter(|a| a.len() == 2)
                        .ok_or_else(|| invalid(&name, format!("'{k}': expected {{\"between\": [A, B], \"t\": t}}")))?;
                    let t = match o.get("t") {
                        None => 0.5,
                        Some(t) => t.as_f64().ok_or_else(|| invalid(&name, format!("'{k}': 't' must be a number")))? as f32,
                    };
                    if !(0.0..=1.0).contains(&t) {
                        return Err(invalid(&name, format!("'{k}': 't' must be in [0, 1], got {t}")));
                    }
                    JointSource::Between { a: aliases(&name, k, &pair[0])?, b: aliases(&name, k, &pair[1])?, t }
                }
                other => JointSource::Joint(aliases(&name, k, other)?),
            };
            joints[j] = Some(src);
        }
        if let Some(j) = (0..NUM_BODY_JOINTS).find(|&j| joints[j].is_none()) {
            return Err(invalid(&name, format!("the body joint '{}' is not mapped (all 22 are required)", JOINT_NAMES[j])));
        }
        if joints[joint::LEFT_HAND].is_some() != joints[joint::RIGHT_HAND].is_some() {
            return Err(invalid(&name, "map both hands or neither"));
        }
        Ok(JointMap { name, description, scale, basis, joints })
    }

    /// Load a map from a JSON file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<JointMap> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        JointMap::from_json(&text)
            .map_err(|e| Error::invalid(format!("{}: {}", path.display(), e.to_string().trim_start_matches("invalid argument: "))))
    }

    /// The built-in maps, in detection priority order: `standard` (the library's own joint
    /// names, metres — what [`super::clip_to_bvh_string`] writes), then the three CMU
    /// conventions (`cmu_cgspeed_motionbuilder`, `cmu_cgspeed_3dsmax`, `cmu_amc2bvh`).
    pub fn builtins() -> Vec<JointMap> {
        BUILTIN.iter().filter_map(|(_, t)| JointMap::from_json(t).ok()).collect()
    }

    /// The built-in map called `name`.
    pub fn builtin(name: &str) -> Option<JointMap> {
        JointMap::builtins().into_iter().find(|m| m.name == name)
    }

    /// Number of standard joints the map provides (22, or 24 with the hands).
    pub fn n_joints(&self) -> usize {
        if self.joints[joint::LEFT_HAND].is_some() {
            NUM_JOINTS
        } else {
            NUM_BODY_JOINTS
        }
    }

    /// Resolve against a parsed file. Fails with [`Error::InvalidArgument`] naming the first
    /// standard joint none of whose source aliases is in the file.
    pub fn resolve(&self, bvh: &Bvh) -> Result<ResolvedMap> {
        let mut points = Vec::with_capacity(self.n_joints());
        for (j, std_name) in JOINT_NAMES.iter().enumerate().take(self.n_joints()) {
            let src = self.joints[j].as_ref().ok_or_else(|| invalid(&self.name, "hand joints incomplete"))?;
            let find = |names: &[String]| -> Result<usize> {
                names.iter().find_map(|n| find_joint(bvh, n)).ok_or_else(|| {
                    invalid(
                        &self.name,
                        format!(
                            "standard joint '{}' maps to {:?}, none of which is a joint of {} (its joints: {})",
                            std_name,
                            names,
                            bvh.source_name,
                            joint_list(bvh)
                        ),
                    )
                })
            };
            points.push(match src {
                JointSource::Joint(n) => ResolvedPoint::Joint(find(n)?),
                JointSource::Between { a, b, t } => ResolvedPoint::Between(find(a)?, find(b)?, *t),
            });
        }
        Ok(ResolvedMap { map_name: self.name.clone(), scale: self.scale, basis: self.basis, points })
    }

    /// How many of the map's entries resolve in `bvh` (for detection).
    fn resolved_count(&self, bvh: &Bvh) -> usize {
        let ok = |names: &[String]| names.iter().any(|n| find_joint(bvh, n).is_some());
        self.joints
            .iter()
            .flatten()
            .filter(|s| match s {
                JointSource::Joint(n) => ok(n),
                JointSource::Between { a, b, .. } => ok(a) && ok(b),
            })
            .count()
    }
}

fn joint_list(bvh: &Bvh) -> String {
    let names: Vec<&str> = bvh.joints.iter().map(|j| j.name.as_str()).take(64).collect();
    let mut s = names.join(", ");
    if bvh.joints.len() > 64 {
        s.push_str(", …");
    }
    s
}

fn strip_namespace(s: &str) -> &str {
    s.rsplit([':', '|']).next().unwrap_or(s)
}

/// Index of the joint `name`: exact match, else a unique case-insensitive match ignoring
/// namespace prefixes.
fn find_joint(bvh: &Bvh, name: &str) -> Option<usize> {
    if let Some(i) = bvh.index_of(name) {
        return Some(i);
    }
    let want = strip_namespace(name);
    let mut hits = bvh
        .joints
        .iter()
        .enumerate()
        .filter(|(_, j)| strip_namespace(&j.name).eq_ignore_ascii_case(want))
        .map(|(i, _)| i);
    let first = hits.next()?;
    hits.next().is_none().then_some(first)
}

/// Pick the built-in map that fits the joint names of `bvh`: every entry must resolve; among
/// those, the one resolving most entries (hands included) wins, ties going to the earlier map.
pub fn detect_joint_map(bvh: &Bvh) -> Result<JointMap> {
    let maps = JointMap::builtins();
    let mut best: Option<(usize, &JointMap)> = None;
    let mut closest: Option<(usize, &JointMap)> = None;
    for m in &maps {
        let n = m.resolved_count(bvh);
        let total = m.joints.iter().flatten().count();
        if n == total && best.is_none_or(|(b, _)| n > b) {
            best = Some((n, m));
        }
        if closest.is_none_or(|(b, _)| n > b) {
            closest = Some((n, m));
        }
    }
    if let Some((_, m)) = best {
        return Ok(m.clone());
    }
    let hint = match closest {
        Some((_, m)) => match m.resolve(bvh) {
            Err(e) => format!("; closest built-in map: {}", e.to_string().trim_start_matches("invalid argument: ")),
            Ok(_) => String::new(),
        },
        None => String::new(),
    };
    Err(Error::invalid(format!(
        "no built-in joint map fits the joint names of {} (tried {}){hint}; pass a joint map \
         (ImportOptions::joint_map or --joint-map FILE)",
        bvh.source_name,
        maps.iter().map(|m| m.name.as_str()).collect::<Vec<_>>().join(", "),
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_maps_parse_and_are_complete() {
        assert_eq!(JointMap::builtins().len(), BUILTIN.len());
        for (file, text) in BUILTIN {
            let m = JointMap::from_json(text).unwrap_or_else(|e| panic!("{file}: {e}"));
            assert_eq!(format!("{}.json", m.name), file);
            assert_eq!(m.n_joints(), NUM_JOINTS, "{file} maps the hands");
        }
        let s = JointMap::builtin("standard").unwrap();
        assert_eq!(s.scale, 1.0);
        for (j, src) in s.joints.iter().enumerate() {
            assert_eq!(src, &Some(JointSource::Joint(vec![JOINT_NAMES[j].to_string()])));
        }
    }

    #[test]
    fn bad_maps_are_clear_errors() {
        let good = BUILTIN[0].1;
        let cases = [
            ("{", "not valid JSON"),
            ("[]", "JSON object"),
            (r#"{"name": "x", "joints": {}}"#, "scale"),
            (r#"{"name": "x", "scale": -1, "joints": {}}"#, "positive"),
            (r#"{"name": "x", "scale": 1, "joints": {"pelvis": ["a"]}}"#, "not mapped"),
            (r#"{"name": "x", "scale": 1, "joints": {"tail": ["a"]}}"#, "not a standard joint"),
            (r#"{"name": "x", "scale": 1, "joints": {"pelvis": 3}}"#, "list of names"),
            (r#"{"name": "x", "scale": 1, "joints": {"pelvis": {"between": [["a"]]}}}"#, "between"),
        ];
        for (text, want) in cases {
            let e = JointMap::from_json(text).unwrap_err().to_string();
            assert!(e.contains(want), "wanted '{want}' in '{e}'");
        }
        let no_right_hand = good.replace(r#""right_hand": ["right_hand"],"#, "");
        assert!(no_right_hand != good);
        assert!(JointMap::from_json(&no_right_hand).unwrap_err().to_string().contains("both hands"));
        let bad_basis = good.replace(r#""scale": 1.0,"#, r#""scale": 1.0, "basis": [[2,0,0],[0,1,0],[0,0,1]],"#);
        assert!(JointMap::from_json(&bad_basis).unwrap_err().to_string().contains("rotation"));
    }
}
