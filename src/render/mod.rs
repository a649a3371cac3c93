//! Pictures of motion: a filmstrip PNG of a clip (evenly spaced frames side by side, each person
//! as shaded capsules in its own colour over a ground grid, frames with ground penetration or
//! interpenetration marked in red), rasterized with `tiny-skia`.
//!
//! Camera: a perspective view, slightly from above, whose orientation and zoom are fixed for the
//! whole strip (chosen from the persons' layout: looking across the line between two persons, or
//! at a three-quarter view of one); its aim follows the persons' horizontal centroid from panel
//! to panel, and the ground grid is fixed in the world, so travel shows as the grid sliding by.

use std::path::Path;

use glam::Vec3;
use tiny_skia::{
    Color, FillRule, LineCap, Paint, PathBuilder, Pixmap, PixmapPaint, Rect, Stroke, Transform,
};

use crate::error::{Error, Result};
use crate::metrics::series::{series_of_bodies, Bodies, MetricsOptions};
use crate::motion::ops::facing;
use crate::motion::Clip;
use crate::skeleton::{joint, NUM_JOINTS, PARENTS};

/// Options for [`filmstrip`].
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Number of panels (evenly spaced frames, first and last included), 1..=64.
    pub frames: usize,
    /// Width of one panel, pixels (32..=2048).
    pub panel_width: u32,
    /// Height of one panel, pixels (32..=2048).
    pub panel_height: u32,
    /// Background colour, RGBA.
    pub background: [u8; 4],
    /// Colour of each person, RGB; persons beyond the list reuse it cyclically.
    pub person_colors: Vec<[u8; 3]>,
    /// A panel is marked when a person's lowest sphere surface is deeper than this below the
    /// ground, metres.
    pub penetration_mark_m: f32,
    /// A panel is marked when the persons' spheres overlap by more than this, cm³.
    pub interpenetration_mark_cm3: f32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            frames: 6,
            panel_width: 300,
            panel_height: 380,
            background: [244, 243, 238, 255],
            person_colors: vec![[52, 120, 220], [235, 125, 40], [60, 170, 90], [150, 90, 200]],
            penetration_mark_m: 0.01,
            interpenetration_mark_cm3: 1.0,
        }
    }
}

/// Radius of the capsule drawn for the bone ending at each joint, metres (close to the metric
/// sphere body's radii).
const BONE_RADIUS: [f32; NUM_JOINTS] = [
    0.0, 0.075, 0.075, 0.085, 0.062, 0.062, 0.09, 0.05, 0.05, 0.1, 0.035, 0.035, 0.055, 0.065,
    0.065, 0.055, 0.055, 0.055, 0.048, 0.048, 0.038, 0.038, 0.034, 0.034,
];
/// Radius of the head, metres.
const HEAD_RADIUS: f32 = 0.101;

fn is_left(j: usize) -> bool {
    matches!(j, 1 | 4 | 7 | 10 | 13 | 16 | 18 | 20 | 22)
}
fn is_right(j: usize) -> bool {
    matches!(j, 2 | 5 | 8 | 11 | 14 | 17 | 19 | 21 | 23)
}

/// A fixed-orientation perspective camera.
#[derive(Clone, Copy, Debug)]
struct Camera {
    fwd: Vec3,
    right: Vec3,
    up: Vec3,
    dist: f32,
    focal: f32,
    cx: f32,
    cy: f32,
}

impl Camera {
    fn new(yaw_dir: Vec3, pitch: f32, dist: f32) -> Camera {
        let h = Vec3::new(yaw_dir.x, 0.0, yaw_dir.z).normalize_or(Vec3::Z);
        let fwd = (h * pitch.cos() - Vec3::Y * pitch.sin()).normalize();
        let right = fwd.cross(Vec3::Y).normalize();
        let up = right.cross(fwd);
        Camera { fwd, right, up, dist, focal: 1.0, cx: 0.0, cy: 0.0 }
    }

    /// Camera-space (x right, y up, z depth) of `p` for a camera aimed at `target`.
    fn view(&self, target: Vec3, p: Vec3) -> Vec3 {
        let eye = target - self.fwd * self.dist;
        let v = p - eye;
        Vec3::new(v.dot(self.right), v.dot(self.up), v.dot(self.fwd))
    }

    /// Screen position and depth (None when behind the camera).
    fn project(&self, target: Vec3, p: Vec3) -> Option<(f32, f32, f32)> {
        let v = self.view(target, p);
        (v.z > 0.1).then(|| (self.cx + self.focal * v.x / v.z, self.cy - self.focal * v.y / v.z, v.z))
    }
}

fn paint(rgb: [u8; 3], alpha: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(rgb[0], rgb[1], rgb[2], alpha);
    p.anti_alias = true;
    p
}

fn shade(rgb: [u8; 3], f: f32) -> [u8; 3] {
    rgb.map(|c| {
        let c = c as f32;
        let v = if f >= 0.0 { c + (255.0 - c) * f } else { c * (1.0 + f) };
        v.round().clamp(0.0, 255.0) as u8
    })
}

fn line(pm: &mut Pixmap, a: (f32, f32), b: (f32, f32), width: f32, p: &Paint) {
    let mut pb = PathBuilder::new();
    pb.move_to(a.0, a.1);
    pb.line_to(b.0, b.1);
    if let Some(path) = pb.finish() {
        let stroke = Stroke { width: width.max(0.5), line_cap: LineCap::Round, ..Stroke::default() };
        pm.stroke_path(&path, p, &stroke, Transform::identity(), None);
    }
}

fn disc(pm: &mut Pixmap, c: (f32, f32), r: f32, p: &Paint) {
    if let Some(path) = PathBuilder::from_circle(c.0, c.1, r.max(0.5)) {
        pm.fill_path(&path, p, FillRule::Winding, Transform::identity(), None);
    }
}

fn frame_indices(n_frames: usize, panels: usize) -> Vec<usize> {
    if panels == 1 || n_frames == 1 {
        return vec![0; panels];
    }
    (0..panels)
        .map(|i| ((i as f64 * (n_frames - 1) as f64 / (panels - 1) as f64).round()) as usize)
        .collect()
}

/// Render a filmstrip of `clip`: `opts.frames` evenly spaced frames side by side.
pub fn filmstrip(clip: &Clip, opts: &RenderOptions) -> Result<Pixmap> {
    if opts.frames == 0 || opts.frames > 64 {
        return Err(Error::invalid(format!("filmstrip frames must be in 1..=64, got {}", opts.frames)));
    }
    for (name, v) in [("panel_width", opts.panel_width), ("panel_height", opts.panel_height)] {
        if !(32..=2048).contains(&v) {
            return Err(Error::invalid(format!("{name} must be in 32..=2048, got {v}")));
        }
    }
    if opts.person_colors.is_empty() {
        return Err(Error::invalid("person_colors must hold at least one colour"));
    }
    if !(opts.penetration_mark_m.is_finite() && opts.interpenetration_mark_cm3.is_finite()) {
        return Err(Error::invalid("mark thresholds must be finite"));
    }
    let bodies = Bodies::of_clip(clip)?;
    let series = series_of_bodies(clip, &bodies, &MetricsOptions::default());
    let np = clip.persons();
    let idx = frame_indices(clip.frames(), opts.frames);
    let (w, h) = (opts.panel_width, opts.panel_height);

    // Orientation: look across the line joining persons 0 and 1 (mean roots), from the side most
    // persons face; one person: a three-quarter view of its mean facing.
    let mean_root = |p: usize| -> Vec3 {
        idx.iter().map(|&f| bodies.joints(p, f)[joint::PELVIS]).sum::<Vec3>() / idx.len() as f32
    };
    let mut face = Vec3::ZERO;
    for p in 0..np {
        for &f in &idx {
            face += facing(&bodies.joints(p, f)[..]);
        }
    }
    let look = if np >= 2 {
        let axis = mean_root(1) - mean_root(0);
        let axis = Vec3::new(axis.x, 0.0, axis.z).normalize_or(Vec3::X);
        let side = axis.cross(Vec3::Y); // perpendicular, horizontal
        // The camera looks along `look`; persons should face the camera (−look) where possible.
        if side.dot(face) > 0.0 { -side } else { side }
    } else {
        let f = Vec3::new(face.x, 0.0, face.z).normalize_or(Vec3::Z);
        let q = glam::Quat::from_rotation_y(0.6);
        -(q * f)
    };
    let mut cam = Camera::new(look, 0.3, 6.0);

    // Aim per panel: the persons' horizontal centroid, at 0.9 m.
    let targets: Vec<Vec3> = idx
        .iter()
        .map(|&f| {
            let c = (0..np).map(|p| bodies.joints(p, f)[joint::PELVIS]).sum::<Vec3>() / np as f32;
            Vec3::new(c.x, 0.85, c.z)
        })
        .collect();
    // Zoom: fit every panel's bodies (and their shadows) with a margin.
    let (mut max_x, mut max_y) = (0.02f32, 0.02f32);
    for (k, &f) in idx.iter().enumerate() {
        for p in 0..np {
            for s in bodies.spheres(p, f) {
                for q in [s.center, Vec3::new(s.center.x, 0.0, s.center.z)] {
                    let v = cam.view(targets[k], q);
                    let z = v.z.max(0.5);
                    max_x = max_x.max((v.x.abs() + s.radius) / z);
                    max_y = max_y.max((v.y.abs() + s.radius) / z);
                }
            }
        }
    }
    cam.focal = (0.44 * w as f32 / max_x).min(0.42 * h as f32 / max_y);
    cam.cx = w as f32 * 0.5;
    cam.cy = h as f32 * 0.5;

    let gap = 4u32;
    let total_w = w * opts.frames as u32 + gap * (opts.frames as u32 - 1);
    let mut strip = Pixmap::new(total_w, h).ok_or_else(|| Error::invalid("image too large"))?;
    strip.fill(Color::from_rgba8(255, 255, 255, 255));
    let bg = opts.background;
    for (k, &f) in idx.iter().enumerate() {
        let mut pm = Pixmap::new(w, h).ok_or_else(|| Error::invalid("panel too large"))?;
        pm.fill(Color::from_rgba8(bg[0], bg[1], bg[2], bg[3]));
        let t = targets[k];
        draw_grid(&mut pm, &cam, t);
        // Shadows first, then persons far to near, each as an outline pass and a fill pass.
        // Shadows: drawn opaque into a layer, composited translucent (no blotches where
        // strokes overlap).
        let mut shadow = Pixmap::new(w, h).ok_or_else(|| Error::invalid("panel too large"))?;
        for p in 0..np {
            draw_shadow(&mut shadow, &cam, t, bodies.joints(p, f));
        }
        let sp = PixmapPaint { opacity: 0.22, ..PixmapPaint::default() };
        pm.draw_pixmap(0, 0, shadow.as_ref(), &sp, Transform::identity(), None);
        let mut order: Vec<(usize, f32)> = (0..np)
            .map(|p| (p, cam.view(t, bodies.joints(p, f)[joint::PELVIS]).z))
            .collect();
        order.sort_by(|a, b| b.1.total_cmp(&a.1));
        for &(p, _) in &order {
            let rgb = opts.person_colors[p % opts.person_colors.len()];
            draw_person(&mut pm, &cam, t, bodies.joints(p, f), rgb);
        }
        // Marks: a red bar under a penetrating person, red rings where bodies overlap, and a red
        // border around the panel.
        let mut marked = false;
        for p in 0..np {
            if series.lowest_surface_m[series.index(p, f)] < -opts.penetration_mark_m {
                marked = true;
                let r = bodies.joints(p, f)[joint::PELVIS];
                let a = cam.project(t, Vec3::new(r.x, 0.0, r.z) - cam.right * 0.35);
                let b = cam.project(t, Vec3::new(r.x, 0.0, r.z) + cam.right * 0.35);
                if let (Some(a), Some(b)) = (a, b) {
                    line(&mut pm, (a.0, a.1), (b.0, b.1), 5.0, &paint([220, 30, 30], 230));
                }
            }
        }
        if series.interpenetration_cm3[f] > opts.interpenetration_mark_cm3 {
            marked = true;
            for pa in 0..np {
                for pb in pa + 1..np {
                    for sa in bodies.spheres(pa, f) {
                        for sb in bodies.spheres(pb, f) {
                            if sa.gap(sb) < -0.01 {
                                if let Some(c) = cam.project(t, (sa.center + sb.center) * 0.5) {
                                    ring(&mut pm, (c.0, c.1), 5.0);
                                }
                            }
                        }
                    }
                }
            }
        }
        // Time bar.
        let frac = if clip.frames() > 1 { f as f32 / (clip.frames() - 1) as f32 } else { 0.0 };
        if let Some(r) = Rect::from_xywh(8.0, h as f32 - 10.0, (w as f32 - 16.0) * frac.max(0.01), 4.0) {
            pm.fill_rect(r, &paint([120, 120, 120], 200), Transform::identity(), None);
        }
        if marked {
            let b = 3.0;
            if let Some(r) = Rect::from_xywh(b / 2.0, b / 2.0, w as f32 - b, h as f32 - b) {
                let path = PathBuilder::from_rect(r);
                let stroke = Stroke { width: b, ..Stroke::default() };
                pm.stroke_path(&path, &paint([220, 30, 30], 255), &stroke, Transform::identity(), None);
            }
        }
        strip.draw_pixmap(
            (k as u32 * (w + gap)) as i32,
            0,
            pm.as_ref(),
            &PixmapPaint::default(),
            Transform::identity(),
            None,
        );
    }
    Ok(strip)
}

fn ring(pm: &mut Pixmap, c: (f32, f32), r: f32) {
    if let Some(path) = PathBuilder::from_circle(c.0, c.1, r) {
        let stroke = Stroke { width: 2.0, ..Stroke::default() };
        pm.stroke_path(&path, &paint([220, 30, 30], 255), &stroke, Transform::identity(), None);
    }
}

fn draw_grid(pm: &mut Pixmap, cam: &Camera, t: Vec3) {
    let step = 0.5f32;
    let n = 10i32;
    let (gx, gz) = ((t.x / step).round() * step, (t.z / step).round() * step);
    for i in -n..=n {
        let major = ((gx / step).round() as i32 + i) % 2 == 0;
        let o = i as f32 * step;
        let span = n as f32 * step;
        for (a, b) in [
            (Vec3::new(gx + o, 0.0, gz - span), Vec3::new(gx + o, 0.0, gz + span)),
            (Vec3::new(gx - span, 0.0, gz + o), Vec3::new(gx + span, 0.0, gz + o)),
        ] {
            // Split into short pieces so that pieces behind the camera are dropped cleanly.
            let pieces = 20;
            for s in 0..pieces {
                let p0 = a.lerp(b, s as f32 / pieces as f32);
                let p1 = a.lerp(b, (s + 1) as f32 / pieces as f32);
                let d = ((p0 + p1) * 0.5 - Vec3::new(t.x, 0.0, t.z)).length();
                let alpha = (1.0 - d / (span * 1.05)).clamp(0.0, 1.0);
                if alpha <= 0.0 {
                    continue;
                }
                if let (Some(q0), Some(q1)) = (cam.project(t, p0), cam.project(t, p1)) {
                    let a8 = (alpha * if major { 150.0 } else { 90.0 }) as u8;
                    line(pm, (q0.0, q0.1), (q1.0, q1.1), 1.0, &paint([150, 150, 145], a8));
                }
            }
        }
    }
}

fn draw_shadow(pm: &mut Pixmap, cam: &Camera, t: Vec3, j: &[Vec3; NUM_JOINTS]) {
    let p = paint([40, 40, 40], 255);
    for c in 1..NUM_JOINTS {
        let par = PARENTS[c] as usize;
        let a = Vec3::new(j[par].x, 0.0, j[par].z);
        let b = Vec3::new(j[c].x, 0.0, j[c].z);
        if let (Some(qa), Some(qb)) = (cam.project(t, a), cam.project(t, b)) {
            let wpx = 2.0 * BONE_RADIUS[c] * cam.focal / (0.5 * (qa.2 + qb.2));
            line(pm, (qa.0, qa.1), (qb.0, qb.1), wpx, &p);
        }
    }
}

fn draw_person(pm: &mut Pixmap, cam: &Camera, t: Vec3, j: &[Vec3; NUM_JOINTS], rgb: [u8; 3]) {
    // Bones sorted far to near; the head is one more "bone" of zero length.
    struct Item {
        a: (f32, f32),
        b: (f32, f32),
        r_px: f32,
        depth: f32,
        rgb: [u8; 3],
    }
    let mut items: Vec<Item> = Vec::with_capacity(NUM_JOINTS + 1);
    for c in 1..NUM_JOINTS {
        let par = PARENTS[c] as usize;
        if let (Some(qa), Some(qb)) = (cam.project(t, j[par]), cam.project(t, j[c])) {
            let depth = 0.5 * (qa.2 + qb.2);
            let col = if is_left(c) {
                shade(rgb, 0.28)
            } else if is_right(c) {
                shade(rgb, -0.12)
            } else {
                rgb
            };
            items.push(Item {
                a: (qa.0, qa.1),
                b: (qb.0, qb.1),
                r_px: BONE_RADIUS[c] * cam.focal / depth,
                depth,
                rgb: col,
            });
        }
    }
    let head = j[joint::HEAD] + (j[joint::HEAD] - j[joint::NECK]).normalize_or_zero() * 0.02;
    if let Some(q) = cam.project(t, head) {
        items.push(Item { a: (q.0, q.1), b: (q.0, q.1), r_px: HEAD_RADIUS * cam.focal / q.2, depth: q.2, rgb });
    }
    items.sort_by(|x, y| y.depth.total_cmp(&x.depth));
    let outline = paint(shade(rgb, -0.55), 255);
    for it in &items {
        line(pm, it.a, it.b, 2.0 * it.r_px + 3.0, &outline);
    }
    for it in &items {
        line(pm, it.a, it.b, 2.0 * it.r_px, &paint(it.rgb, 255));
        // A highlight along the capsule for a little volume.
        let off = -0.35 * it.r_px;
        let hl = paint(shade(it.rgb, 0.35), 150);
        line(pm, (it.a.0 + off * 0.5, it.a.1 + off), (it.b.0 + off * 0.5, it.b.1 + off), 0.6 * it.r_px, &hl);
    }
    // Eyes-forward hint: a small dot on the face side of the head.
    let fwd = facing(&j[..]);
    if let Some(q) = cam.project(t, j[joint::HEAD] + fwd * 0.08 + Vec3::Y * 0.03) {
        if let Some(hq) = cam.project(t, j[joint::HEAD]) {
            if q.2 < hq.2 {
                disc(pm, (q.0, q.1), 0.018 * cam.focal / q.2, &paint(shade(rgb, -0.55), 255));
            }
        }
    }
}

/// Encode a picture as PNG bytes.
pub fn encode_png(pm: &Pixmap) -> Result<Vec<u8>> {
    pm.encode_png().map_err(|e| Error::invalid(format!("PNG encoding failed: {e}")))
}

/// Render a filmstrip and encode it as PNG bytes.
pub fn filmstrip_png(clip: &Clip, opts: &RenderOptions) -> Result<Vec<u8>> {
    encode_png(&filmstrip(clip, opts)?)
}

/// Write a picture to `path` as PNG.
pub fn save_png(pm: &Pixmap, path: &Path) -> Result<()> {
    let bytes = encode_png(pm)?;
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}
