//! Registering two views: which features to match, and the homography between them.
//! Consecutive frames differ by a small motion, which single-scale Harris corners with
//! unrotated descriptors match fastest; a UAV that yaws, climbs or rolls turns and scales
//! the scene, which only the oriented multi-scale features (`orb`) survive. `homography`
//! tries the fast path first and falls back when its fit is weak; the fallback's map then
//! warps A onto B, where the fast path matches again over the whole overlap and refines it.

use super::GrayImage;
use super::features::{describe, match_ratio};
use super::geometry::{Point, Ransac, apply, lo_ransac_homography, ransac_homography, refine_homography};
use super::harris::{Detector, Params as HarrisParams};
use super::orb;
use super::stabilize::warp;
use nalgebra::Matrix3;

/// Which features a registration matched.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Features {
    /// Harris corners, unrotated 256-bit descriptors (small motions).
    Harris,
    /// Oriented FAST on an 8-level pyramid, steered descriptors (`orb`).
    Orb,
    /// `Orb`'s map refined on Harris corners of A warped onto B by it (`warped_matches`).
    Warped,
}

impl Features {
    /// The name reports use.
    pub fn name(self) -> &'static str {
        match self {
            Features::Harris => "harris",
            Features::Orb => "orb",
            Features::Warped => "orb+warped",
        }
    }
}

/// A homography between two views.
#[derive(Clone, Debug)]
pub struct Registration {
    /// Maps view A's pixels to view B's.
    pub h: Matrix3<f64>,
    /// Matches consistent with it.
    pub inliers: usize,
    /// Matches found.
    pub matches: usize,
    /// The features matched.
    pub features: Features,
}

/// The fast path's fit is kept when at least this many matches, and half of them, agree.
pub const FAST_PATH_INLIERS: usize = 30;

/// Matched positions in A and B by single-scale Harris corners.
pub fn harris_matches(a: &GrayImage, b: &GrayImage) -> (Vec<Point>, Vec<Point>) {
    let mut det = Detector::new(a.width() as usize, a.height() as usize, HarrisParams::default());
    let da = describe(a, &det.corners(a));
    let db = describe(b, &det.corners(b));
    let m = match_ratio(&da, &db, 0.8);
    m.iter().map(|&(i, j)| ((da[i].0.x as f64, da[i].0.y as f64), (db[j].0.x as f64, db[j].0.y as f64))).unzip()
}

/// Matched positions in A and B by the oriented multi-scale features.
pub fn orb_matches(a: &GrayImage, b: &GrayImage) -> (Vec<Point>, Vec<Point>) {
    let p = orb::Params::default();
    let (fa, fb) = (orb::detect(a, &p), orb::detect(b, &p));
    let m = orb::match_features(&fa, &fb, 0.8);
    m.iter().map(|&(i, j)| ((fa[i].0.x as f64, fa[i].0.y as f64), (fb[j].0.x as f64, fb[j].0.y as f64))).unzip()
}

/// The homography from A to B: the fast path when at least `FAST_PATH_INLIERS` of its
/// matches, and half of them, agree; else the oriented multi-scale features, refined on
/// the view they warp A to (`refined_on_warped`) where that holds. `None` when neither
/// finds one.
pub fn homography(a: &GrayImage, b: &GrayImage, seed: u64) -> Option<Registration> {
    let (src, dst) = harris_matches(a, b);
    let cfg = Ransac { iterations: 1000, threshold: 2.0, seed };
    if let Some(fit) = ransac_homography(&src, &dst, &cfg)
        && fit.inliers.len() >= FAST_PATH_INLIERS
        && 2 * fit.inliers.len() >= src.len()
    {
        return Some(Registration {
            h: fit.model,
            inliers: fit.inliers.len(),
            matches: src.len(),
            features: Features::Harris,
        });
    }
    let (fit, matches) = orb::homography(a, b, &orb::Params::default(), seed)?;
    let orb = Registration { h: fit.model, inliers: fit.inliers.len(), matches, features: Features::Orb };
    Some(refined_on_warped(a, b, &orb.h, seed).unwrap_or(orb))
}

/// Matches between A and B through A warped onto B by `h`: single-scale Harris corners
/// of the warped view against B's (what is left between them is a small motion, which
/// those match best), their positions in A mapped back through `h`. Corners whose position
/// in A falls near or past A's border are dropped (the warp replicates the border there).
pub fn warped_matches(a: &GrayImage, b: &GrayImage, h: &Matrix3<f64>) -> Option<(Vec<Point>, Vec<Point>)> {
    let inv = h.try_inverse()?;
    let warped = warp(a, &inv, b.width(), b.height());
    let (src, dst) = harris_matches(&warped, b);
    let (w, hgt) = (a.width() as f64, a.height() as f64);
    let inside = |(x, y): Point| x >= WARP_MARGIN && y >= WARP_MARGIN && x < w - WARP_MARGIN && y < hgt - WARP_MARGIN;
    Some(
        src.iter()
            .zip(&dst)
            .map(|(&s, &d)| (apply(&inv, s), d))
            .filter(|&(s, _)| s.0.is_finite() && s.1.is_finite() && inside(s))
            .unzip(),
    )
}

/// Pixels from A's border where a corner of the warped view is not trusted.
const WARP_MARGIN: f64 = 8.0;

/// The second pass after the oriented features: `h` refined on `warped_matches`, by
/// LO-RANSAC at 2 px in B (every iteration run: a wrong map can explain nine tenths of
/// the right one's inliers), then Gauss-Newton on the transfer error from its fit. On the
/// Oxford graffiti pair (a 40-degree change of viewpoint) the oriented features' matches
/// gather where the views differ least, and the map extrapolated to the image corners is
/// off by 8 px; the warped view matches corners over the whole overlap. Kept when the fast
/// path's test holds on the warped view (`FAST_PATH_INLIERS`, and half the matches).
fn refined_on_warped(a: &GrayImage, b: &GrayImage, h: &Matrix3<f64>, seed: u64) -> Option<Registration> {
    let (src, dst) = warped_matches(a, b, h)?;
    let fit = lo_ransac_homography(&src, &dst, &Ransac { iterations: 1000, threshold: 2.0, seed })?;
    if fit.inliers.len() < FAST_PATH_INLIERS || 2 * fit.inliers.len() < src.len() {
        return None;
    }
    let (s, d): (Vec<Point>, Vec<Point>) = fit.inliers.iter().map(|&i| (src[i], dst[i])).unzip();
    let model = refine_homography(&fit.model, &s, &d, &vec![1.0; s.len()]);
    Some(Registration { h: model, inliers: s.len(), matches: src.len(), features: Features::Warped })
}
