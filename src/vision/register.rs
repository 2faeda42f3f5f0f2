//! Registering two views: which features to match, and the homography between them.
//! Consecutive frames differ by a small motion, which single-scale Harris corners with
//! unrotated descriptors match fastest; a UAV that yaws, climbs or rolls turns and scales
//! the scene, which only the oriented multi-scale features (`orb`) survive. `homography`
//! tries the fast path first and falls back when its fit is weak.

use super::GrayImage;
use super::features::{describe, match_ratio};
use super::geometry::{Point, Ransac, ransac_homography};
use super::harris::{Detector, Params as HarrisParams};
use super::orb;
use nalgebra::Matrix3;

/// Which features a registration matched.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Features {
    /// Harris corners, unrotated 256-bit descriptors (small motions).
    Harris,
    /// Oriented FAST on an 8-level pyramid, steered descriptors (`orb`).
    Orb,
}

impl Features {
    /// The name reports use.
    pub fn name(self) -> &'static str {
        match self {
            Features::Harris => "harris",
            Features::Orb => "orb",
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
/// matches, and half of them, agree; else the oriented multi-scale features. `None` when
/// neither finds one.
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
    Some(Registration { h: fit.model, inliers: fit.inliers.len(), matches, features: Features::Orb })
}
