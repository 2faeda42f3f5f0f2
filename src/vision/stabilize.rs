//! Image stabilisation: Harris corners, descriptors and matches between a frame and the
//! reference, an affine camera motion by RANSAC (moving objects are its outliers), and the
//! frame warped back onto the reference (motion compensation, bilinear).

use super::features::{describe, match_ratio};
use super::geometry::{Point, Ransac, apply, ransac_affine};
use super::harris::{Params, corners};
use super::{GrayImage, Map};
use nalgebra::Matrix3;

/// The motion of `frame` relative to `reference`: maps reference pixels to frame pixels.
pub fn estimate(reference: &GrayImage, frame: &GrayImage, seed: u64) -> Option<(Matrix3<f64>, usize)> {
    let p = Params::default();
    let (a, b) = (describe(reference, &corners(reference, &p)), describe(frame, &corners(frame, &p)));
    let m = match_ratio(&a, &b, 0.8);
    let src: Vec<Point> = m.iter().map(|&(i, _)| (a[i].0.x as f64, a[i].0.y as f64)).collect();
    let dst: Vec<Point> = m.iter().map(|&(_, j)| (b[j].0.x as f64, b[j].0.y as f64)).collect();
    let fit = ransac_affine(&src, &dst, &Ransac { iterations: 500, threshold: 1.5, seed })?;
    Some((fit.model, fit.inliers.len()))
}

/// Warps `frame` so that it lines up with the reference: output(x) = frame(H x), where
/// `h` maps reference pixels to frame pixels.
pub fn compensate(frame: &GrayImage, h: &Matrix3<f64>) -> GrayImage {
    let src = Map::from_gray(frame);
    let (w, hgt) = (frame.width(), frame.height());
    let mut out = Map::new(w as usize, hgt as usize);
    for y in 0..hgt as usize {
        for x in 0..w as usize {
            let (u, v) = apply(h, (x as f64, y as f64));
            out.data[y * w as usize + x] = src.sample(u as f32, v as f32);
        }
    }
    out.to_gray()
}
