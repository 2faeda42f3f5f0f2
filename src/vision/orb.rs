//! Oriented, multi-scale binary features in the way ORB does it (Rublee et al., 2011): an
//! image pyramid (8 levels, 1.2 apart, so scale changes of 0.5 to 2 meet a level), FAST-9
//! corners on every level ranked by their Harris response, an orientation from the patch's
//! intensity centroid, and a BRIEF descriptor whose 256 comparisons are rotated by that
//! orientation ("steered"), so a rotated view gives the same bits. Matching is by Hamming
//! distance with the ratio test and a mutual check; `homography` fits the matches by RANSAC
//! and refines on the inliers.

use super::GrayImage;
use super::features::{Descriptor, nearest_two};
use super::geometry::{Fit, Point, Ransac, ransac_homography, refine_homography, reprojection_error};
use super::{Map, blur5};
use nalgebra::Matrix3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Detector settings.
#[derive(Clone, Copy, Debug)]
pub struct Params {
    /// Pyramid levels.
    pub levels: usize,
    /// Scale between two levels.
    pub scale: f32,
    /// Features kept over all levels, spread in proportion to each level's area.
    pub features: usize,
    /// FAST threshold, gray levels.
    pub fast_threshold: i16,
}

impl Default for Params {
    fn default() -> Params {
        Params { levels: 8, scale: 1.2, features: 1500, fast_threshold: 20 }
    }
}

/// A feature, in the full image's pixel coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Keypoint {
    /// Column (sub-pixel at coarse levels).
    pub x: f32,
    /// Row.
    pub y: f32,
    /// Pyramid level it was found on.
    pub level: u8,
    /// Orientation, radians.
    pub angle: f32,
    /// Harris response on its level.
    pub score: f32,
}

/// The radius of the oriented patch (a 31-pixel disc, as ORB's).
const RADIUS: i32 = 15;
/// Pixels from a level's border where no feature is kept: the patch and FAST's circle fit.
const BORDER: i32 = RADIUS + 1;

/// The Bresenham circle of radius 3 FAST tests, in order around it.
const CIRCLE: [(i32, i32); 16] = [
    (0, -3),
    (1, -3),
    (2, -2),
    (3, -1),
    (3, 0),
    (3, 1),
    (2, 2),
    (1, 3),
    (0, 3),
    (-1, 3),
    (-2, 2),
    (-3, 1),
    (-3, 0),
    (-3, -1),
    (-2, -2),
    (-1, -3),
];

/// 256 point pairs in the patch disc, drawn once from a fixed seed (BRIEF's isotropic
/// Gaussian, sigma = patch / 5), so descriptors compare across runs and machines.
fn pairs() -> &'static [[(f32, f32); 2]; 256] {
    static PAIRS: std::sync::OnceLock<[[(f32, f32); 2]; 256]> = std::sync::OnceLock::new();
    PAIRS.get_or_init(|| {
        let mut rng = StdRng::seed_from_u64(0x005e_ed0b);
        let sigma = 31.0 / 5.0;
        let mut point = || loop {
            // Box-Muller, kept inside the disc so a rotated point stays in it.
            let (u1, u2): (f32, f32) = (rng.random::<f32>().max(1e-7), rng.random());
            let r = sigma * (-2.0 * u1.ln()).sqrt();
            let (x, y) = (r * (std::f32::consts::TAU * u2).cos(), r * (std::f32::consts::TAU * u2).sin());
            if x * x + y * y <= (RADIUS as f32 - 1.0).powi(2) {
                return (x, y);
            }
        };
        std::array::from_fn(|_| [point(), point()])
    })
}

/// Whether the pixel at `at` (its circle's offsets `ring`) has 9 contiguous circle pixels
/// all brighter than it by more than `t` or all darker by more than `t`; the score is the
/// least margin over the best such arc.
fn fast9(px: &[u8], at: usize, ring: &[isize; 16], t: i16) -> Option<i16> {
    let c = px[at] as i16;
    let p = |k: usize| px[(at as isize + ring[k]) as usize] as i16;
    // A 9-pixel arc holds pixel 0 or 8, and pixel 4 or 12: test those first.
    let (p0, p8) = (p(0), p(8));
    let (hi, lo) = (c + t, c - t);
    let bright_a = p0 > hi || p8 > hi;
    let dark_a = p0 < lo || p8 < lo;
    if !bright_a && !dark_a {
        return None;
    }
    let (p4, p12) = (p(4), p(12));
    let bright = bright_a && (p4 > hi || p12 > hi);
    let dark = dark_a && (p4 < lo || p12 < lo);
    if !bright && !dark {
        return None;
    }
    let diff: [i16; 16] = std::array::from_fn(|k| p(k) - c);
    let mut best: Option<i16> = None;
    for (sign, wanted) in [(1i16, bright), (-1, dark)] {
        if !wanted {
            continue;
        }
        // Every 9-pixel window round the circle (wrapping); its margin is its least.
        for k in 0..16 {
            let margin = (0..9).map(|j| sign * diff[(k + j) % 16]).min().unwrap_or(0);
            if margin > t {
                best = Some(best.map_or(margin, |b| b.max(margin)));
            }
        }
    }
    best
}

/// The Harris response over a 7x7 window at (x, y), from central differences.
fn harris(img: &GrayImage, x: i32, y: i32) -> f32 {
    let w = img.width() as i32;
    let px = img.as_raw();
    let at = |x: i32, y: i32| px[(y * w + x) as usize] as f32;
    let (mut a, mut b, mut c) = (0.0f32, 0.0f32, 0.0f32);
    for dy in -3..=3 {
        for dx in -3..=3 {
            let (u, v) = (x + dx, y + dy);
            let gx = at(u + 1, v) - at(u - 1, v);
            let gy = at(u, v + 1) - at(u, v - 1);
            a += gx * gx;
            b += gy * gy;
            c += gx * gy;
        }
    }
    a * b - c * c - 0.04 * (a + b).powi(2)
}

/// The orientation of the disc patch at (x, y): the angle of its intensity centroid.
fn orientation(img: &GrayImage, x: i32, y: i32) -> f32 {
    let w = img.width() as i32;
    let px = img.as_raw();
    let (mut m10, mut m01) = (0.0f32, 0.0f32);
    for dy in -RADIUS..=RADIUS {
        let span = ((RADIUS * RADIUS - dy * dy) as f32).sqrt() as i32;
        let row = ((y + dy) * w) as usize;
        for dx in -span..=span {
            let v = px[row + (x + dx) as usize] as f32;
            m10 += dx as f32 * v;
            m01 += dy as f32 * v;
        }
    }
    m01.atan2(m10)
}

/// Orientation bins of the steered patterns, 4 degrees apart (ORB uses 12; finer bins keep more matches at large scale changes).
const BINS: usize = 90;

/// The 256 pairs turned to one orientation, as pixel offsets.
type Pattern = [[(i8, i8); 2]; 256];

/// The 256 pairs rotated to each orientation bin.
fn steered_pairs() -> &'static [Pattern; BINS] {
    static TABLE: std::sync::OnceLock<Box<[Pattern; BINS]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        Box::new(std::array::from_fn(|bin| {
            let (s, c) = (bin as f32 * std::f32::consts::TAU / BINS as f32).sin_cos();
            let turn = |(x, y): (f32, f32)| ((c * x - s * y).round() as i8, (s * x + c * y).round() as i8);
            std::array::from_fn(|k| pairs()[k].map(turn))
        }))
    })
}

/// The steered descriptor at (x, y) of the smoothed level: the pairs of the nearest
/// orientation bin.
fn steered(smooth: &Map, x: i32, y: i32, angle: f32) -> Descriptor {
    let bin = ((angle / std::f32::consts::TAU * BINS as f32).round() as i32).rem_euclid(BINS as i32) as usize;
    let w = smooth.width as isize;
    let centre = y as isize * w + x as isize;
    let at = |(dx, dy): (i8, i8)| smooth.data[(centre + dy as isize * w + dx as isize) as usize];
    let mut d = [0u64; 4];
    for (bit, [p, q]) in steered_pairs()[bin].iter().enumerate() {
        d[bit / 64] |= ((at(*p) < at(*q)) as u64) << (bit % 64);
    }
    d
}

/// Features of one pyramid level (`want` at most), in level coordinates: FAST-9 with 3x3
/// non-maximum suppression, the best `2 * want` by FAST score ranked again by Harris (as
/// ORB does), each refined to sub-pixel by a parabola through its Harris responses.
fn level_features(img: &GrayImage, p: &Params, want: usize) -> Vec<(f32, f32, i32, i32, f32)> {
    let (w, h) = (img.width() as i32, img.height() as i32);
    if w <= 2 * BORDER || h <= 2 * BORDER || want == 0 {
        return Vec::new();
    }
    let px = img.as_raw();
    let ring: [isize; 16] = CIRCLE.map(|(dx, dy)| dy as isize * w as isize + dx as isize);
    let (iw, ih) = ((w - 2 * BORDER) as usize, (h - 2 * BORDER) as usize);
    let mut score = vec![0i16; iw * ih];
    for y in 0..ih {
        let row = (y + BORDER as usize) * w as usize + BORDER as usize;
        for (x, s) in score[y * iw..(y + 1) * iw].iter_mut().enumerate() {
            if let Some(v) = fast9(px, row + x, &ring, p.fast_threshold) {
                *s = v;
            }
        }
    }
    let mut found: Vec<(i32, i32, i16)> = Vec::new();
    for y in 1..ih.saturating_sub(1) {
        for x in 1..iw - 1 {
            let s = score[y * iw + x];
            if s == 0 {
                continue;
            }
            // Ties go to the first in scan order.
            let above = &score[(y - 1) * iw + x - 1..(y - 1) * iw + x + 2];
            let below = &score[(y + 1) * iw + x - 1..(y + 1) * iw + x + 2];
            if above.iter().all(|&o| o < s)
                && below.iter().all(|&o| o <= s)
                && score[y * iw + x - 1] < s
                && score[y * iw + x + 1] <= s
            {
                found.push((x as i32 + BORDER, y as i32 + BORDER, s));
            }
        }
    }
    found.sort_by(|a, b| b.2.cmp(&a.2).then((a.1, a.0).cmp(&(b.1, b.0))));
    found.truncate(2 * want);
    let mut ranked: Vec<(i32, i32, f32)> = found.into_iter().map(|(x, y, _)| (x, y, harris(img, x, y))).collect();
    ranked.sort_by(|a, b| b.2.total_cmp(&a.2).then((a.1, a.0).cmp(&(b.1, b.0))));
    ranked.truncate(want);
    ranked
        .into_iter()
        .map(|(x, y, r)| {
            let offset = |lo: f32, hi: f32| {
                let curve = lo - 2.0 * r + hi;
                if curve < 0.0 { (0.5 * (lo - hi) / curve).clamp(-0.5, 0.5) } else { 0.0 }
            };
            let dx = offset(harris(img, x - 1, y), harris(img, x + 1, y));
            let dy = offset(harris(img, x, y - 1), harris(img, x, y + 1));
            (x as f32 + dx, y as f32 + dy, x, y, r)
        })
        .collect()
}

/// The next pyramid level: `img` resampled to `w` x `h`, bilinear at pixel centres.
fn downscale(img: &GrayImage, w: u32, h: u32) -> GrayImage {
    let (sw, sh) = (img.width() as usize, img.height() as usize);
    let (rx, ry) = (sw as f32 / w as f32, sh as f32 / h as f32);
    let px = img.as_raw();
    let mut out = vec![0u8; (w * h) as usize];
    let xs: Vec<(usize, usize, f32)> = (0..w as usize)
        .map(|x| {
            let u = ((x as f32 + 0.5) * rx - 0.5).clamp(0.0, (sw - 1) as f32);
            let u0 = u.floor() as usize;
            (u0, (u0 + 1).min(sw - 1), u - u0 as f32)
        })
        .collect();
    for (y, row) in out.chunks_exact_mut(w as usize).enumerate() {
        let v = ((y as f32 + 0.5) * ry - 0.5).clamp(0.0, (sh - 1) as f32);
        let v0 = v.floor() as usize;
        let (a, b, fy) = (&px[v0 * sw..(v0 + 1) * sw], &px[(v0 + 1).min(sh - 1) * sw..][..sw], v - v0 as f32);
        for (o, &(u0, u1, fx)) in row.iter_mut().zip(&xs) {
            let top = a[u0] as f32 * (1.0 - fx) + a[u1] as f32 * fx;
            let bottom = b[u0] as f32 * (1.0 - fx) + b[u1] as f32 * fx;
            *o = (top * (1.0 - fy) + bottom * fy + 0.5) as u8;
        }
    }
    GrayImage::from_raw(w, h, out).expect("sizes match")
}

/// Features and their descriptors, strongest first within each level.
pub fn detect(img: &GrayImage, p: &Params) -> Vec<(Keypoint, Descriptor)> {
    let (w0, h0) = (img.width(), img.height());
    let levels = p.levels.max(1);
    // Features per level in proportion to its area: level k gets f^k of level 0's share.
    let f = 1.0 / (p.scale * p.scale);
    let first = p.features as f32 * (1.0 - f) / (1.0 - f.powi(levels as i32));
    let mut out = Vec::new();
    let mut level = img.clone();
    for k in 0..levels {
        let s = p.scale.powi(k as i32);
        let (w, h) = (((w0 as f32 / s).round() as u32).max(1), ((h0 as f32 / s).round() as u32).max(1));
        if k > 0 {
            // Each level from the one before: a 1.2 step is bilinear without aliasing.
            level = downscale(&level, w, h);
        }
        let want = (first * f.powi(k as i32)).round() as usize;
        let feats = level_features(&level, p, want);
        if feats.is_empty() {
            continue;
        }
        let smooth = blur5(&Map::from_gray(&level));
        // Pixel centres: level pixel i covers full-image (i + 0.5) * ratio - 0.5.
        let (rx, ry) = (w0 as f32 / w as f32, h0 as f32 / h as f32);
        for (fx, fy, x, y, score) in feats {
            let angle = orientation(&level, x, y);
            let kp = Keypoint { x: (fx + 0.5) * rx - 0.5, y: (fy + 0.5) * ry - 0.5, level: k as u8, angle, score };
            out.push((kp, steered(&smooth, x, y, angle)));
        }
    }
    out
}

/// Matches `a` to `b`: nearest neighbours that pass the ratio test (best < ratio *
/// second) and are each other's nearest. Index pairs.
pub fn match_features(a: &[(Keypoint, Descriptor)], b: &[(Keypoint, Descriptor)], ratio: f32) -> Vec<(usize, usize)> {
    let da: Vec<&Descriptor> = a.iter().map(|(_, d)| d).collect();
    let db: Vec<&Descriptor> = b.iter().map(|(_, d)| d).collect();
    da.iter()
        .enumerate()
        .filter_map(|(i, d)| {
            let (j, best, second) = nearest_two(d, db.iter().copied());
            // The mutual check only for the matches that pass the ratio test.
            let passes = best != u32::MAX && (best as f32) < ratio * second as f32;
            (passes && nearest_two(db[j], da.iter().copied()).0 == i).then_some((i, j))
        })
        .collect()
}

/// A keypoint of level k is located to about `LOCATION * 1.2^k` pixels (one standard
/// deviation): the weights and inlier bounds of the refinement.
const LOCATION: f64 = 0.5;

/// The homography mapping image `a` to image `b`, with its inliers and the number of
/// matches: RANSAC at 4 px, then refitted on the inliers until they settle, a match being
/// an inlier within 3 standard deviations of its transfer error and weighted by the
/// inverse of its variance (`geometry::refine_homography`): its keypoints' location
/// errors, growing with their pyramid level, the first scaled by the map.
pub fn homography(a: &GrayImage, b: &GrayImage, p: &Params, seed: u64) -> Option<(Fit<Matrix3<f64>>, usize)> {
    let (fa, fb) = (detect(a, p), detect(b, p));
    let m = match_features(&fa, &fb, 0.8);
    let src: Vec<Point> = m.iter().map(|&(i, _)| (fa[i].0.x as f64, fa[i].0.y as f64)).collect();
    let dst: Vec<Point> = m.iter().map(|&(_, j)| (fb[j].0.x as f64, fb[j].0.y as f64)).collect();
    let fit = ransac_homography(&src, &dst, &Ransac { iterations: 2000, threshold: 4.0, seed })?;
    let (mut model, mut inliers) = (fit.model, fit.inliers);
    let variance = |level: u8| (LOCATION * (p.scale as f64).powi(level as i32)).powi(2);
    for _ in 0..8 {
        let gain = (model[(0, 0)] * model[(1, 1)] - model[(0, 1)] * model[(1, 0)]).abs();
        let var: Vec<f64> = m.iter().map(|&(i, j)| variance(fb[j].0.level) + gain * variance(fa[i].0.level)).collect();
        let next: Vec<usize> =
            (0..src.len()).filter(|&i| reprojection_error(&model, src[i], dst[i]).powi(2) < 9.0 * var[i]).collect();
        if next.len() < 8 {
            break;
        }
        let weights: Vec<f64> = next.iter().map(|&i| 1.0 / var[i]).collect();
        let (s, d): (Vec<Point>, Vec<Point>) = next.iter().map(|&i| (src[i], dst[i])).unzip();
        model = refine_homography(&model, &s, &d, &weights);
        let settled = next == inliers;
        inliers = next;
        if settled {
            break;
        }
    }
    Some((Fit { model, inliers }, m.len()))
}
