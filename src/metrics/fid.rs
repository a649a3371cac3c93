//! FID*: the Fréchet distance between Gaussian fits of per-frame pose features of two sets of
//! clips (DESIGN.md §5), with the matrix square root by symmetric eigendecomposition.
//!
//! Feature of one person-frame: the 22 body joints of the position block, made root-relative in
//! the ground plane (the pelvis's x and z subtracted; heights kept, so crouching and jumping
//! still show) and facing-canonical (rotated about Y so that the pose faces +Z, facing as in
//! [`crate::motion::ops::facing`]) — 66 numbers, metres. Every person-frame of every clip in a
//! set is one sample.

use rapier3d::na::{DMatrix, DVector};

use super::series::validate;
use crate::error::{Error, Result};
use crate::motion::ops::{facing, yaw_to_face_z};
use crate::motion::Clip;
use crate::skeleton::NUM_BODY_JOINTS;

/// Length of the FID* feature vector.
pub const FEATURE_LEN: usize = NUM_BODY_JOINTS * 3;

/// The FID* feature of every person-frame of `clips` (rows = samples, 66 columns).
pub fn fid_star_features(clips: &[Clip]) -> Result<DMatrix<f64>> {
    let n: usize = clips.iter().map(|c| c.persons() * c.frames()).sum();
    let mut m = DMatrix::<f64>::zeros(n, FEATURE_LEN);
    let mut row = 0;
    for c in clips {
        validate(c)?;
        for p in 0..c.persons() {
            for f in 0..c.frames() {
                let pos = c.positions(p, f);
                let rot = yaw_to_face_z(facing(&pos));
                let root = pos[0];
                for (j, q) in pos.iter().enumerate() {
                    let mut d = *q - root;
                    d.y = q.y;
                    let v = rot * d;
                    m[(row, 3 * j)] = v.x as f64;
                    m[(row, 3 * j + 1)] = v.y as f64;
                    m[(row, 3 * j + 2)] = v.z as f64;
                }
                row += 1;
            }
        }
    }
    Ok(m)
}

fn gaussian(x: &DMatrix<f64>) -> (DVector<f64>, DMatrix<f64>) {
    let n = x.nrows() as f64;
    let mean = x.row_mean().transpose();
    let mut c = x.clone();
    for mut r in c.row_iter_mut() {
        r -= mean.transpose();
    }
    let cov = c.transpose() * &c / (n - 1.0);
    (mean, cov)
}

/// Square root of a symmetric positive semi-definite matrix (negative eigenvalues from round-off
/// clamped to 0).
fn sqrt_psd(m: &DMatrix<f64>) -> DMatrix<f64> {
    let sym = (m + m.transpose()) * 0.5;
    let e = sym.symmetric_eigen();
    let d = DMatrix::from_diagonal(&e.eigenvalues.map(|l| l.max(0.0).sqrt()));
    &e.eigenvectors * d * e.eigenvectors.transpose()
}

/// Fréchet distance between two Gaussians:
/// `|μa − μb|² + tr(Σa + Σb − 2 (Σa^½ Σb Σa^½)^½)` (the symmetric form of `tr (Σa Σb)^½`).
pub fn frechet_distance(
    mu_a: &DVector<f64>,
    cov_a: &DMatrix<f64>,
    mu_b: &DVector<f64>,
    cov_b: &DMatrix<f64>,
) -> f64 {
    let diff = mu_a - mu_b;
    let sa = sqrt_psd(cov_a);
    let inner = &sa * cov_b * &sa;
    let e = ((&inner + inner.transpose()) * 0.5).symmetric_eigen();
    let tr_sqrt: f64 = e.eigenvalues.iter().map(|&l| l.max(0.0).sqrt()).sum();
    (diff.dot(&diff) + cov_a.trace() + cov_b.trace() - 2.0 * tr_sqrt).max(0.0)
}

/// FID* between two sets of clips (m²). Every clip of both sets must have the same number of
/// persons, and each set at least two person-frames. Errors on empty sets, mismatched person
/// counts, or clips with no frames or non-finite values.
pub fn fid_star(a: &[Clip], b: &[Clip]) -> Result<f64> {
    if a.is_empty() || b.is_empty() {
        return Err(Error::invalid(format!(
            "FID* needs two non-empty sets of clips, got {} and {} clips",
            a.len(),
            b.len()
        )));
    }
    let persons = a[0].persons();
    if let Some(c) = a.iter().chain(b).find(|c| c.persons() != persons) {
        return Err(Error::invalid(format!(
            "FID* needs every clip to have the same number of persons: {} and {}",
            persons,
            c.persons()
        )));
    }
    let xa = fid_star_features(a)?;
    let xb = fid_star_features(b)?;
    if xa.nrows() < 2 || xb.nrows() < 2 {
        return Err(Error::invalid(format!(
            "FID* needs at least 2 person-frames per set, got {} and {}",
            xa.nrows(),
            xb.nrows()
        )));
    }
    let (ma, ca) = gaussian(&xa);
    let (mb, cb) = gaussian(&xb);
    Ok(frechet_distance(&ma, &ca, &mb, &cb))
}
