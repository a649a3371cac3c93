//! The BVH parser: a general Biovision hierarchy reader (any joint names, any channel order,
//! End Sites, CRLF or LF) that refuses bad input with a clear [`Error`] instead of panicking,
//! plus forward kinematics of the parsed source skeleton.
//!
//! Semantics fixed here:
//! - Channels of a joint apply in the order listed: `Zrotation Xrotation Yrotation` means the
//!   local rotation `Rz · Rx · Ry` (column vectors), angles in degrees (any finite value,
//!   including beyond ±180°).
//! - A joint's local translation is its `OFFSET`; position channels, where present, replace
//!   the matching offset component (Blender's reading; for a root with a zero offset, as in
//!   nearly every file, this equals the Biovision "offset + channel" rule).
//! - Limits are checked before allocating: at most [`MAX_BVH_JOINTS`] joints,
//!   [`MAX_BVH_FRAMES`] frames and [`MAX_BVH_VALUES`] motion values, and the declared
//!   `Frames × channels` must fit in the bytes that remain in the file.

use glam::{Quat, Vec3};

use crate::error::{Error, Result};

/// Most joints a BVH file may declare.
pub const MAX_BVH_JOINTS: usize = 1024;
/// Most frames a BVH file may declare (about 5.5 hours at 120 fps).
pub const MAX_BVH_FRAMES: usize = 2_400_000;
/// Most motion values (frames × channels) a BVH file may hold (400 MB as `f32`).
pub const MAX_BVH_VALUES: usize = 100_000_000;

/// One BVH channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along X (file units).
    Xposition,
    /// Translation along Y (file units).
    Yposition,
    /// Translation along Z (file units).
    Zposition,
    /// Rotation about X (degrees).
    Xrotation,
    /// Rotation about Y (degrees).
    Yrotation,
    /// Rotation about Z (degrees).
    Zrotation,
}

impl Channel {
    /// The channel named `s` (case-insensitive, as tools disagree on case).
    pub fn from_name(s: &str) -> Option<Channel> {
        Some(match s.to_ascii_lowercase().as_str() {
            "xposition" => Channel::Xposition,
            "yposition" => Channel::Yposition,
            "zposition" => Channel::Zposition,
            "xrotation" => Channel::Xrotation,
            "yrotation" => Channel::Yrotation,
            "zrotation" => Channel::Zrotation,
            _ => return None,
        })
    }

    /// The canonical BVH name (`Xposition`, …, `Zrotation`).
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// True for the three rotation channels.
    pub fn is_rotation(self) -> bool {
        matches!(self, Channel::Xrotation | Channel::Yrotation | Channel::Zrotation)
    }

    /// Axis index: 0 = X, 1 = Y, 2 = Z.
    pub fn axis(self) -> usize {
        match self {
            Channel::Xposition | Channel::Xrotation => 0,
            Channel::Yposition | Channel::Yrotation => 1,
            Channel::Zposition | Channel::Zrotation => 2,
        }
    }
}

/// One joint of a parsed BVH hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhJoint {
    /// Joint name as written after `ROOT` / `JOINT`.
    pub name: String,
    /// Parent joint index (`None` for the root). Parents precede their children.
    pub parent: Option<usize>,
    /// Rest offset from the parent, file units.
    pub offset: Vec3,
    /// Channels in file order.
    pub channels: Vec<Channel>,
    /// Index of this joint's first channel within a frame's values.
    pub first_channel: usize,
    /// Offset of the joint's `End Site`, if it has one (file units).
    pub end_site: Option<Vec3>,
}

/// A parsed BVH file: hierarchy plus motion values (`frames × channels`, frame-major).
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// Name of the source (file name), used in error messages.
    pub source_name: String,
    /// Joints in file order (depth first; parents precede children).
    pub joints: Vec<BvhJoint>,
    /// `Frame Time` from the header, seconds (finite, > 0).
    pub frame_time: f64,
    frames: usize,
    channels: usize,
    data: Vec<f32>,
}

fn parse_err(source: &str, line: usize, message: impl Into<String>) -> Error {
    Error::Parse { source_name: source.to_string(), line, message: message.into() }
}

/// A whitespace tokenizer that knows line numbers and can hand over the remaining lines.
struct Tokens<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    current: std::str::SplitAsciiWhitespace<'a>,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Tokens<'a> {
        Tokens { lines: text.lines().enumerate(), current: "".split_ascii_whitespace(), line: 0 }
    }

    fn next(&mut self) -> Option<&'a str> {
        loop {
            if let Some(t) = self.current.next() {
                return Some(t);
            }
            let (i, l) = self.lines.next()?;
            self.line = i + 1;
            self.current = l.split_ascii_whitespace();
        }
    }

    /// The tokens left on the current line (consumed).
    fn rest_of_line(&mut self) -> Vec<&'a str> {
        self.current.by_ref().collect()
    }
}

/// Parse one number token of the hierarchy or header.
fn number(src: &str, line: usize, tok: Option<&str>, what: &str) -> Result<f32> {
    let tok = tok.ok_or_else(|| parse_err(src, line, format!("file ends while reading {what}")))?;
    let v: f32 = tok
        .parse()
        .map_err(|_| parse_err(src, line, format!("expected a number for {what}, found '{}'", clip_tok(tok))))?;
    if !v.is_finite() {
        return Err(parse_err(src, line, format!("{what} is not finite ('{}')", clip_tok(tok))));
    }
    Ok(v)
}

/// Shorten a token for an error message (never split a UTF-8 character).
fn clip_tok(t: &str) -> String {
    if t.chars().count() <= 40 {
        t.to_string()
    } else {
        format!("{}…", t.chars().take(40).collect::<String>())
    }
}

enum Open {
    Joint(usize),
    EndSite(usize),
}

impl Bvh {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Channels per frame (sum over joints).
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// True when there are no joints (never the case for a parsed file).
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Frames per second from the header (`1 / Frame Time`).
    pub fn header_fps(&self) -> f64 {
        1.0 / self.frame_time
    }

    /// Index of the joint named `name` (exact match).
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The channel values of frame `f` (panics if `f >= frames()`, like slice indexing).
    pub fn frame(&self, f: usize) -> &[f32] {
        &self.data[f * self.channels..(f + 1) * self.channels]
    }

    /// All motion values, frame-major.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Joint positions of the rest pose (all channels zero, offsets as translations), with the
    /// root at the origin, file units.
    pub fn rest_positions(&self) -> Vec<Vec3> {
        let mut p = vec![Vec3::ZERO; self.joints.len()];
        for (j, jt) in self.joints.iter().enumerate() {
            p[j] = match jt.parent {
                None => Vec3::ZERO,
                Some(par) => p[par] + jt.offset,
            };
        }
        p
    }

    /// Local rotation and translation of joint `j` in frame `f`.
    pub fn local_transform(&self, f: usize, j: usize) -> (Quat, Vec3) {
        let jt = &self.joints[j];
        let vals = &self.frame(f)[jt.first_channel..jt.first_channel + jt.channels.len()];
        let mut q = Quat::IDENTITY;
        let mut t = jt.offset;
        for (c, &v) in jt.channels.iter().zip(vals) {
            if c.is_rotation() {
                // Reduce in f64 first so huge-but-finite angles keep their precision.
                let a = ((v as f64).rem_euclid(360.0)).to_radians() as f32;
                let r = match c.axis() {
                    0 => Quat::from_rotation_x(a),
                    1 => Quat::from_rotation_y(a),
                    _ => Quat::from_rotation_z(a),
                };
                q *= r;
            } else {
                t[c.axis()] = v;
            }
        }
        (q.normalize(), t)
    }

    /// Forward kinematics of frame `f`: global positions (file units) and global rotations of
    /// every joint. Both outputs must hold at least [`Bvh::len`] elements.
    pub fn forward(&self, f: usize, out_pos: &mut [Vec3], out_rot: &mut [Quat]) {
        for j in 0..self.joints.len() {
            let (q, t) = self.local_transform(f, j);
            match self.joints[j].parent {
                None => {
                    out_pos[j] = t;
                    out_rot[j] = q;
                }
                Some(p) => {
                    out_pos[j] = out_pos[p] + out_rot[p] * t;
                    out_rot[j] = (out_rot[p] * q).normalize();
                }
            }
        }
    }
}

/// Parse BVH bytes; non-UTF-8 input is refused with a parse error.
pub fn parse_bvh_bytes(source_name: &str, bytes: &[u8]) -> Result<Bvh> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        parse_err(source_name, 0, format!("not a text file (invalid UTF-8 at byte {})", e.valid_up_to()))
    })?;
    parse_bvh(source_name, text)
}

/// Parse a BVH text. `source_name` names it in error messages.
pub fn parse_bvh(source_name: &str, text: &str) -> Result<Bvh> {
    let src = source_name;
    if text.trim().is_empty() {
        return Err(parse_err(src, 0, "the file is empty"));
    }
    let mut tk = Tokens::new(text.strip_prefix('\u{feff}').unwrap_or(text));
    match tk.next() {
        Some("HIERARCHY") => {}
        Some(t) => {
            return Err(parse_err(
                src,
                tk.line,
                format!("not a BVH file: expected 'HIERARCHY', found '{}'", clip_tok(t)),
            ))
        }
        None => return Err(parse_err(src, 0, "the file is empty")),
    }
    match tk.next() {
        Some("ROOT") => {}
        Some(t) => return Err(parse_err(src, tk.line, format!("expected 'ROOT', found '{}'", clip_tok(t)))),
        None => return Err(parse_err(src, tk.line, "file ends after 'HIERARCHY'")),
    }

    let mut joints: Vec<BvhJoint> = Vec::new();
    let mut stack: Vec<Open> = Vec::new();
    let mut channels_total = 0usize;

    // Reads a joint name (rest of the line; an opening brace may end it) and opens the joint.
    let open_joint = |tk: &mut Tokens, joints: &mut Vec<BvhJoint>, stack: &mut Vec<Open>, parent: Option<usize>| -> Result<()> {
        let line = tk.line;
        let mut words = tk.rest_of_line();
        let brace_on_line = words.last() == Some(&"{");
        if brace_on_line {
            words.pop();
        }
        if words.is_empty() {
            return Err(parse_err(src, line, "a joint has no name"));
        }
        let name = words.join(" ");
        if joints.len() >= MAX_BVH_JOINTS {
            return Err(Error::Limit(format!("{src}: more than {MAX_BVH_JOINTS} joints")));
        }
        if joints.iter().any(|j| j.name == name) {
            return Err(parse_err(src, line, format!("duplicate joint name '{}'", clip_tok(&name))));
        }
        if !brace_on_line {
            match tk.next() {
                Some("{") => {}
                Some(t) => {
                    return Err(parse_err(src, tk.line, format!("expected '{{' after joint '{}', found '{}'", clip_tok(&name), clip_tok(t))))
                }
                None => return Err(parse_err(src, tk.line, "file ends inside HIERARCHY")),
            }
        }
        joints.push(BvhJoint {
            name,
            parent,
            offset: Vec3::ZERO,
            channels: Vec::new(),
            first_channel: 0,
            end_site: None,
        });
        stack.push(Open::Joint(joints.len() - 1));
        Ok(())
    };

    open_joint(&mut tk, &mut joints, &mut stack, None)?;
    let mut has_offset = vec![false];

    while let Some(top) = stack.last() {
        let tok = tk
            .next()
            .ok_or_else(|| parse_err(src, tk.line, "file ends inside HIERARCHY (unclosed '{')"))?;
        match *top {
            Open::Joint(j) => match tok {
                "OFFSET" => {
                    let l = tk.line;
                    let x = number(src, l, tk.next(), "OFFSET")?;
                    let y = number(src, tk.line, tk.next(), "OFFSET")?;
                    let z = number(src, tk.line, tk.next(), "OFFSET")?;
                    joints[j].offset = Vec3::new(x, y, z);
                    has_offset[j] = true;
                }
                "CHANNELS" => {
                    let l = tk.line;
                    if !joints[j].channels.is_empty() {
                        return Err(parse_err(src, l, format!("joint '{}' has two CHANNELS lines", clip_tok(&joints[j].name))));
                    }
                    let n_tok = tk.next().ok_or_else(|| parse_err(src, l, "file ends in CHANNELS"))?;
                    let n: usize = n_tok
                        .parse()
                        .ok()
                        .filter(|n| *n <= 6)
                        .ok_or_else(|| parse_err(src, l, format!("channel count must be 0..=6, found '{}'", clip_tok(n_tok))))?;
                    let mut ch = Vec::with_capacity(n);
                    for _ in 0..n {
                        let t = tk.next().ok_or_else(|| parse_err(src, l, "file ends in CHANNELS"))?;
                        let c = Channel::from_name(t).ok_or_else(|| {
                            parse_err(src, tk.line, format!("unknown channel '{}' (expected Xposition..Zrotation)", clip_tok(t)))
                        })?;
                        if ch.contains(&c) {
                            return Err(parse_err(src, tk.line, format!("channel {} listed twice", c.name())));
                        }
                        ch.push(c);
                    }
                    joints[j].first_channel = channels_total;
                    channels_total += n;
                    joints[j].channels = ch;
                }
                "JOINT" => {
                    open_joint(&mut tk, &mut joints, &mut stack, Some(j))?;
                    has_offset.push(false);
                }
                "End" => {
                    let l = tk.line;
                    match tk.next() {
                        Some(s) if s.eq_ignore_ascii_case("site") => {}
                        _ => return Err(parse_err(src, l, "expected 'End Site'")),
                    }
                    match tk.next() {
                        Some("{") => {}
                        _ => return Err(parse_err(src, tk.line, "expected '{' after 'End Site'")),
                    }
                    stack.push(Open::EndSite(j));
                }
                "}" => {
                    if !has_offset[j] {
                        return Err(parse_err(src, tk.line, format!("joint '{}' has no OFFSET", clip_tok(&joints[j].name))));
                    }
                    stack.pop();
                }
                "ROOT" => return Err(parse_err(src, tk.line, "only one ROOT per file is supported")),
                t => {
                    return Err(parse_err(
                        src,
                        tk.line,
                        format!("unexpected '{}' in joint '{}'", clip_tok(t), clip_tok(&joints[j].name)),
                    ))
                }
            },
            Open::EndSite(j) => match tok {
                "OFFSET" => {
                    let x = number(src, tk.line, tk.next(), "End Site OFFSET")?;
                    let y = number(src, tk.line, tk.next(), "End Site OFFSET")?;
                    let z = number(src, tk.line, tk.next(), "End Site OFFSET")?;
                    joints[j].end_site = Some(Vec3::new(x, y, z));
                }
                "}" => {
                    stack.pop();
                }
                t => return Err(parse_err(src, tk.line, format!("unexpected '{}' in End Site", clip_tok(t)))),
            },
        }
    }
    if channels_total == 0 {
        return Err(parse_err(src, tk.line, "the hierarchy declares no channels"));
    }

    // MOTION header.
    match tk.next() {
        Some("MOTION") => {}
        Some("ROOT") => return Err(parse_err(src, tk.line, "only one ROOT per file is supported")),
        Some(t) => return Err(parse_err(src, tk.line, format!("expected 'MOTION', found '{}'", clip_tok(t)))),
        None => return Err(parse_err(src, tk.line, "file ends before MOTION (truncated?)")),
    }
    let frames_tok = match tk.next() {
        Some("Frames:") => tk.next(),
        Some(t) if t.starts_with("Frames:") => Some(&t["Frames:".len()..]),
        Some(t) => return Err(parse_err(src, tk.line, format!("expected 'Frames:', found '{}'", clip_tok(t)))),
        None => return Err(parse_err(src, tk.line, "file ends after MOTION (truncated?)")),
    };
    let frames_line = tk.line;
    let frames_tok = frames_tok.ok_or_else(|| parse_err(src, frames_line, "file ends after 'Frames:'"))?;
    let frames: u64 = frames_tok.parse().map_err(|_| {
        parse_err(src, frames_line, format!("frame count must be a whole number, found '{}'", clip_tok(frames_tok)))
    })?;
    if frames > MAX_BVH_FRAMES as u64 {
        return Err(Error::Limit(format!("{src}: {frames} frames exceed the limit of {MAX_BVH_FRAMES}")));
    }
    let frames = frames as usize;
    match (tk.next(), tk.next()) {
        (Some("Frame"), Some("Time:")) => {}
        _ => return Err(parse_err(src, tk.line, "expected 'Frame Time:'")),
    }
    let ft_line = tk.line;
    let ft_tok = tk.next().ok_or_else(|| parse_err(src, ft_line, "file ends after 'Frame Time:'"))?;
    let frame_time: f64 = ft_tok
        .parse()
        .map_err(|_| parse_err(src, ft_line, format!("Frame Time must be a number, found '{}'", clip_tok(ft_tok))))?;
    if !(frame_time.is_finite() && frame_time > 0.0) {
        return Err(parse_err(src, ft_line, format!("Frame Time must be a positive number of seconds, found {frame_time}")));
    }
    if let Some(t) = tk.rest_of_line().first() {
        return Err(parse_err(src, ft_line, format!("unexpected '{}' after Frame Time", clip_tok(t))));
    }

    // Refuse absurd sizes before allocating.
    let values = frames
        .checked_mul(channels_total)
        .filter(|v| *v <= MAX_BVH_VALUES)
        .ok_or_else(|| {
            Error::Limit(format!(
                "{src}: {frames} frames × {channels_total} channels exceed the limit of {MAX_BVH_VALUES} values"
            ))
        })?;
    let remaining: usize = {
        // Bytes after the Frame Time line: every value needs at least one digit and a separator.
        let consumed = text.lines().take(ft_line).map(|l| l.len() + 1).sum::<usize>();
        text.len().saturating_sub(consumed)
    };
    if values > remaining / 2 + 1 {
        return Err(parse_err(
            src,
            frames_line,
            format!(
                "the header declares {frames} frames × {channels_total} channels, but only {remaining} bytes of \
                 motion data follow (truncated file or wrong frame count?)"
            ),
        ));
    }

    let mut data = Vec::with_capacity(values);
    let mut lines = tk.lines;
    for f in 0..frames {
        let (i, line) = loop {
            match lines.next() {
                Some((i, l)) if l.trim().is_empty() => {
                    let _ = i;
                }
                Some(x) => break x,
                None => {
                    return Err(parse_err(
                        src,
                        0,
                        format!("file ends after {f} of {frames} frames (truncated?)"),
                    ))
                }
            }
        };
        let start = data.len();
        for tok in line.split_ascii_whitespace() {
            if data.len() - start == channels_total {
                let n = line.split_ascii_whitespace().count();
                return Err(parse_err(
                    src,
                    i + 1,
                    format!("frame {f} has {n} values, expected {channels_total} (one per channel)"),
                ));
            }
            let v: f32 = match tok.parse() {
                Ok(v) => v,
                Err(_) => {
                    return Err(parse_err(src, i + 1, format!("frame {f}: '{}' is not a number", clip_tok(tok))))
                }
            };
            if !v.is_finite() {
                return Err(parse_err(src, i + 1, format!("frame {f}: value '{}' is not finite", clip_tok(tok))));
            }
            data.push(v);
        }
        let n = data.len() - start;
        if n < channels_total && lines.clone().all(|(_, l)| l.trim().is_empty()) {
            return Err(parse_err(
                src,
                i + 1,
                format!(
                    "the file ends inside frame {f} of {frames} ({n} of {channels_total} values; truncated?)"
                ),
            ));
        }
        if n != channels_total {
            return Err(parse_err(
                src,
                i + 1,
                format!("frame {f} has {n} values, expected {channels_total} (one per channel)"),
            ));
        }
    }
    for (i, l) in lines {
        if !l.trim().is_empty() {
            return Err(parse_err(src, i + 1, format!("unexpected data after the {frames} frames the header declares")));
        }
    }
    Ok(Bvh { source_name: src.to_string(), joints, frame_time, frames, channels: channels_total, data })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TINY: &str = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Leg\n {\n  OFFSET 0 -2 0\n  CHANNELS 3 Yrotation Xrotation Zrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3 0 0 0 0 0 0\n1 2 3 90 0 0 0 450 0\n";

    #[test]
    fn parses_a_tiny_file_and_does_fk() {
        let b = parse_bvh("tiny", TINY).unwrap();
        assert_eq!(b.len(), 2);
        assert_eq!(b.frames(), 2);
        assert_eq!(b.channels(), 9);
        assert_eq!(b.header_fps(), 2.0);
        assert_eq!(b.joints[1].end_site, Some(Vec3::new(0.0, -1.0, 0.0)));
        let mut p = vec![Vec3::ZERO; 2];
        let mut q = vec![Quat::IDENTITY; 2];
        b.forward(0, &mut p, &mut q);
        assert!((p[1] - Vec3::new(1.0, 0.0, 3.0)).length() < 1e-6);
        // Root turned 90° about Z: the leg (0,-2,0) points along +X; 450° is 90° about X locally.
        b.forward(1, &mut p, &mut q);
        assert!((p[1] - Vec3::new(3.0, 2.0, 3.0)).length() < 1e-5, "{:?}", p[1]);
        let want = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2) * Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
        assert!(q[1].dot(want).abs() > 1.0 - 1e-6);
    }

    #[test]
    fn channel_order_is_respected() {
        let t = TINY.replace("1 2 3 90 0 0 0 450 0", "0 0 0 0 0 0 30 40 50");
        let b = parse_bvh("t", &t).unwrap();
        let (q, _) = b.local_transform(1, 1);
        let want = Quat::from_rotation_y(30f32.to_radians())
            * Quat::from_rotation_x(40f32.to_radians())
            * Quat::from_rotation_z(50f32.to_radians());
        assert!(q.dot(want).abs() > 1.0 - 1e-6);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let cases: Vec<(String, &str)> = vec![
            (String::new(), "empty"),
            ("hello world\n".into(), "not a BVH"),
            (TINY[..TINY.len() - 12].into(), "frames"),
            (TINY.replace("1 2 3 0 0 0 0 0 0", "1 2 3 0 0 0 0 0"), "expected 9"),
            (TINY.replace("1 2 3 0 0 0 0 0 0", "1 2 3 0 0 0 0 0 0 0"), "expected 9"),
            (TINY.replace("1 2 3 0 0 0 0 0 0", "1 2 NaN 0 0 0 0 0 0"), "not finite"),
            (TINY.replace("1 2 3 0 0 0 0 0 0", "1 2 inf 0 0 0 0 0 0"), "not finite"),
            (TINY.replace("Frames: 2", "Frames: 99999999999"), "limit"),
            (TINY.replace("Frames: 2", "Frames: 2000"), "truncated"),
            (TINY.replace("Frames: 2", "Frames: -1"), "whole number"),
            (TINY.replace("Frame Time: 0.5", "Frame Time: 0"), "positive"),
            (TINY.replace("CHANNELS 3 Yrotation", "CHANNELS 3 Wrotation"), "unknown channel"),
            (TINY.replace("CHANNELS 3 Yrotation Xrotation Zrotation", "CHANNELS 3 Yrotation Xrotation"), "unknown channel 'End'"),
            (TINY.replace("CHANNELS 6", "CHANNELS 9"), "channel count"),
            (TINY.replace("OFFSET 0 -2 0", "OFFSET 0 nan 0"), "not finite"),
            (TINY.replace("JOINT Leg", "JOINT Hips"), "duplicate"),
            (TINY[..36].into(), "ends"),
        ];
        for (text, want) in cases {
            let e = parse_bvh("case", &text).expect_err(want).to_string();
            assert!(e.to_lowercase().contains(&want.to_lowercase()), "wanted '{want}', got '{e}'");
        }
        assert!(parse_bvh_bytes("bin", &[0xff, 0xfe, 0x00, 0x41]).is_err());
    }

    #[test]
    fn crlf_and_brace_on_the_name_line_are_accepted() {
        let t = TINY.replace("ROOT Hips\n{", "ROOT Hips {").replace('\n', "\r\n");
        let b = parse_bvh("crlf", &t).unwrap();
        assert_eq!(b.frames(), 2);
        assert_eq!(b.joints[0].name, "Hips");
    }
}
