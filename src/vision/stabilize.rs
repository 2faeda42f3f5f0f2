//! Image stabilisation: Harris corners, descriptors and matches between a frame and the
//! reference, an affine camera motion by RANSAC (moving objects are its outliers), and the
//! frame warped back onto the reference (motion compensation, bilinear).

use super::GrayImage;
use super::features::{Descriptor, describe, match_ratio};
use super::geometry::{Point, Ransac, ransac_affine};
use super::harris::{Corner, Detector, Params};
use nalgebra::Matrix3;

/// The motion of `frame` relative to `reference`: maps reference pixels to frame pixels.
pub fn estimate(reference: &GrayImage, frame: &GrayImage, seed: u64) -> Option<(Matrix3<f64>, usize)> {
    Stabilizer::new(reference).estimate(frame, seed)
}

/// A reference frame's features and a detector, kept across the frames of a sequence.
pub struct Stabilizer {
    detector: Detector,
    reference: Vec<(Corner, Descriptor)>,
}

impl Stabilizer {
    /// Describes the reference frame once.
    pub fn new(reference: &GrayImage) -> Stabilizer {
        let mut detector = Detector::new(reference.width() as usize, reference.height() as usize, Params::default());
        let reference = describe(reference, &detector.corners(reference));
        Stabilizer { detector, reference }
    }

    /// The motion of `frame` (of the reference's size) relative to the reference, with its
    /// inlier count; `None` when too few features match.
    pub fn estimate(&mut self, frame: &GrayImage, seed: u64) -> Option<(Matrix3<f64>, usize)> {
        let (a, b) = (&self.reference, describe(frame, &self.detector.corners(frame)));
        let m = match_ratio(a, &b, 0.8);
        let src: Vec<Point> = m.iter().map(|&(i, _)| (a[i].0.x as f64, a[i].0.y as f64)).collect();
        let dst: Vec<Point> = m.iter().map(|&(_, j)| (b[j].0.x as f64, b[j].0.y as f64)).collect();
        let fit = ransac_affine(&src, &dst, &Ransac { iterations: 500, threshold: 1.5, seed })?;
        Some((fit.model, fit.inliers.len()))
    }
}

/// Warps `frame` so that it lines up with the reference: output(x) = frame(H x), where
/// `h` maps reference pixels to frame pixels; bilinear, borders replicated.
pub fn compensate(frame: &GrayImage, h: &Matrix3<f64>) -> GrayImage {
    warp(frame, h, frame.width(), frame.height())
}

/// `compensate` onto a view of `width` x `height` pixels (output(x) = frame(H x)).
pub fn warp(frame: &GrayImage, h: &Matrix3<f64>, width: u32, height: u32) -> GrayImage {
    let (w, hgt) = (frame.width() as usize, frame.height() as usize);
    let (ow, oh) = (width as usize, height as usize);
    if w == 0 || hgt == 0 {
        return GrayImage::new(width, height);
    }
    let src = frame.as_raw();
    let mut out = vec![0u8; ow * oh];
    let px = |x: usize, y: usize| src[y * w + x] as f32;
    let affine = h[(2, 0)] == 0.0 && h[(2, 1)] == 0.0 && h[(2, 2)] == 1.0;
    let (maxx, maxy) = ((w - 1) as f32, (hgt - 1) as f32);
    if affine {
        // No perspective division: step the source position in f32 along each row.
        let (a, b, c, d) = (h[(0, 0)] as f32, h[(0, 1)] as f32, h[(1, 0)] as f32, h[(1, 1)] as f32);
        let (tx, ty) = (h[(0, 2)] as f32, h[(1, 2)] as f32);
        // Interior pixels in 16.16 fixed point with 8-bit weights (no float-to-int
        // conversion per pixel); the border, where a neighbour is missing, in f32.
        let fixed = |x: f32| (x as f64 * 65536.0).round() as i64;
        let (da, dc) = (fixed(a), fixed(c));
        for (y, row) in out.chunks_exact_mut(ow).enumerate() {
            let (mut u, mut v) = (b * y as f32 + tx, d * y as f32 + ty);
            let (mut fu_fixed, mut fv_fixed) = (fixed(u), fixed(v));
            for o in row.iter_mut() {
                let (x0, y0) = (fu_fixed >> 16, fv_fixed >> 16);
                if x0 >= 0 && y0 >= 0 && (x0 as usize) + 1 < w && (y0 as usize) + 1 < hgt {
                    let (x0, y0) = (x0 as usize, y0 as usize);
                    let (ax, ay) = (((fu_fixed >> 8) & 0xff) as u32, ((fv_fixed >> 8) & 0xff) as u32);
                    let (r0, r1) = (&src[y0 * w + x0..y0 * w + x0 + 2], &src[(y0 + 1) * w + x0..(y0 + 1) * w + x0 + 2]);
                    let top = r0[0] as u32 * (256 - ax) + r0[1] as u32 * ax;
                    let bottom = r1[0] as u32 * (256 - ax) + r1[1] as u32 * ax;
                    *o = ((top * (256 - ay) + bottom * ay + (1 << 15)) >> 16) as u8;
                    u += a;
                    v += c;
                    fu_fixed = fu_fixed.saturating_add(da);
                    fv_fixed = fv_fixed.saturating_add(dc);
                    continue;
                }
                let (fu, fv) = (u.clamp(0.0, maxx), v.clamp(0.0, maxy));
                let (x0, y0) = (fu as usize, fv as usize);
                let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(hgt - 1));
                let (ax, ay) = (fu - x0 as f32, fv - y0 as f32);
                let (r0, r1) = (&src[y0 * w..], &src[y1 * w..]);
                let top = r0[x0] as f32 + ax * (r0[x1] as f32 - r0[x0] as f32);
                let bottom = r1[x0] as f32 + ax * (r1[x1] as f32 - r1[x0] as f32);
                *o = (top + ay * (bottom - top) + 0.5) as u8;
                u += a;
                v += c;
                fu_fixed = fu_fixed.saturating_add(da);
                fv_fixed = fv_fixed.saturating_add(dc);
            }
        }
        return GrayImage::from_raw(width, height, out).expect("sizes");
    }
    for (y, row) in out.chunks_exact_mut(ow).enumerate() {
        // Walk the row incrementally: H (x + 1, y, 1) = H (x, y, 1) + H's first column.
        let (mut u, mut v, mut z) =
            (h[(0, 1)] * y as f64 + h[(0, 2)], h[(1, 1)] * y as f64 + h[(1, 2)], h[(2, 1)] * y as f64 + h[(2, 2)]);
        for o in row.iter_mut() {
            let (fu, fv) = ((u / z) as f32, (v / z) as f32);
            let fu = fu.clamp(0.0, maxx);
            let fv = fv.clamp(0.0, maxy);
            let (x0, y0) = (fu as usize, fv as usize);
            let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(hgt - 1));
            let (ax, ay) = (fu - x0 as f32, fv - y0 as f32);
            let top = px(x0, y0) + ax * (px(x1, y0) - px(x0, y0));
            let bottom = px(x0, y1) + ax * (px(x1, y1) - px(x0, y1));
            *o = (top + ay * (bottom - top) + 0.5) as u8;
            u += h[(0, 0)];
            v += h[(1, 0)];
            z += h[(2, 0)];
        }
    }
    GrayImage::from_raw(width, height, out).expect("sizes")
}
