//! Geometric models from point matches, robust to outliers by seeded RANSAC: a 2D
//! homography or affine map (image stabilisation, `sortie vision homography`), and the
//! essential matrix with the camera motion it implies (pose estimation).
//!
//! Camera model for pose: a pinhole camera with intrinsics K = [[f, 0, cx], [0, f, cy],
//! [0, 0, 1]] (square pixels, no skew, no distortion); image points are normalised by
//! K^-1 before estimation. The recovered translation has unit length: a single camera sees
//! motion only up to scale.

use nalgebra::{DMatrix, Matrix3, SVD, Vector3};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::index::sample;

/// A 2D point.
pub type Point = (f64, f64);

/// RANSAC settings.
#[derive(Clone, Copy, Debug)]
pub struct Ransac {
    /// Most iterations. Fewer run once the best model so far has, with 99.9% confidence,
    /// been found (the standard adaptive bound N = log(0.001) / log(1 - w^s) for inlier
    /// ratio w and sample size s).
    pub iterations: usize,
    /// Inlier threshold (pixels for 2D models; Sampson distance in normalised units for E).
    pub threshold: f64,
    /// Seed: the same input and seed give the same model.
    pub seed: u64,
}

impl Default for Ransac {
    fn default() -> Ransac {
        Ransac { iterations: 1000, threshold: 2.0, seed: 0 }
    }
}

/// A fitted model with its inliers.
#[derive(Clone, Debug)]
pub struct Fit<M> {
    /// The model, refitted on all inliers.
    pub model: M,
    /// Indices of the inlier matches.
    pub inliers: Vec<usize>,
}

/// Applies a homography to a point.
pub fn apply(h: &Matrix3<f64>, p: Point) -> Point {
    let v = h * Vector3::new(p.0, p.1, 1.0);
    (v.x / v.z, v.y / v.z)
}

/// Hartley normalisation: translate to the centroid, scale to mean distance sqrt(2).
fn normaliser(pts: &[Point]) -> Matrix3<f64> {
    let n = pts.len().max(1) as f64;
    let (cx, cy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let d = pts.iter().map(|p| ((p.0 - cx).powi(2) + (p.1 - cy).powi(2)).sqrt()).sum::<f64>() / n;
    let s = if d > 1e-12 { std::f64::consts::SQRT_2 / d } else { 1.0 };
    Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0)
}

/// The null vector of `a` (right singular vector of the smallest singular value).
fn null_vector(a: DMatrix<f64>) -> Option<Vec<f64>> {
    // A^T A is small (9x9) whatever the number of points; its smallest eigenvector is the
    // least-squares solution.
    let ata = a.transpose() * &a;
    let svd = SVD::new(ata, false, true);
    let v_t = svd.v_t?;
    let (k, _) =
        svd.singular_values.iter().enumerate().fold((0, f64::MAX), |m, (k, &s)| if s < m.1 { (k, s) } else { m });
    Some(v_t.row(k).iter().copied().collect())
}

/// The homography mapping `src[i]` to `dst[i]` (least squares for more than 4 points).
pub fn homography(src: &[Point], dst: &[Point]) -> Option<Matrix3<f64>> {
    if src.len() < 4 || src.len() != dst.len() {
        return None;
    }
    let (ts, td) = (normaliser(src), normaliser(dst));
    let mut a = DMatrix::zeros(2 * src.len(), 9);
    for (i, (s, d)) in src.iter().zip(dst).enumerate() {
        let (x, y) = apply(&ts, *s);
        let (u, v) = apply(&td, *d);
        let rows = [[-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u], [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v]];
        for (r, row) in rows.iter().enumerate() {
            for (c, &val) in row.iter().enumerate() {
                a[(2 * i + r, c)] = val;
            }
        }
    }
    let h = null_vector(a)?;
    let hn = Matrix3::from_row_slice(&h);
    let h = td.try_inverse()? * hn * ts;
    (h[(2, 2)].abs() > 1e-12).then(|| h / h[(2, 2)])
}

/// Refines homography `h` (normalised to h33 = 1) by Gauss-Newton on the weighted squared
/// transfer error sum_i w_i |h(src_i) - dst_i|^2, which the DLT's algebraic error only
/// approximates; `weights[i]` is the inverse variance of match i. Stops when a step no
/// longer lowers the error; returns `h` unchanged if the normal equations are singular.
pub fn refine_homography(h: &Matrix3<f64>, src: &[Point], dst: &[Point], weights: &[f64]) -> Matrix3<f64> {
    let cost = |h: &Matrix3<f64>| -> f64 {
        src.iter().zip(dst).zip(weights).map(|((&s, &d), &w)| w * reprojection_error(h, s, d).powi(2)).sum()
    };
    let mut h = *h / h[(2, 2)];
    let mut best = cost(&h);
    // Gauss-Newton converges in a few steps from a DLT or RANSAC start.
    for _ in 0..6 {
        let (mut jtj, mut jtr) = (nalgebra::SMatrix::<f64, 8, 8>::zeros(), nalgebra::SVector::<f64, 8>::zeros());
        for ((&(x, y), &(u, v)), &w) in src.iter().zip(dst).zip(weights) {
            let zx = h[(0, 0)] * x + h[(0, 1)] * y + h[(0, 2)];
            let zy = h[(1, 0)] * x + h[(1, 1)] * y + h[(1, 2)];
            let z = h[(2, 0)] * x + h[(2, 1)] * y + 1.0;
            let (px, py) = (zx / z, zy / z);
            // d(px, py) / d(h11 .. h32), row-major without h33.
            let jx = nalgebra::SVector::<f64, 8>::from_row_slice(&[
                x / z,
                y / z,
                1.0 / z,
                0.0,
                0.0,
                0.0,
                -px * x / z,
                -px * y / z,
            ]);
            let jy = nalgebra::SVector::<f64, 8>::from_row_slice(&[
                0.0,
                0.0,
                0.0,
                x / z,
                y / z,
                1.0 / z,
                -py * x / z,
                -py * y / z,
            ]);
            jtj += w * (jx * jx.transpose() + jy * jy.transpose());
            jtr += w * (jx * (u - px) + jy * (v - py));
        }
        let Some(step) = jtj.cholesky().map(|c| c.solve(&jtr)) else { break };
        let mut next = h;
        for k in 0..8 {
            next[(k / 3, k % 3)] += step[k];
        }
        let c = cost(&next);
        // A step that does not lower the error (or is not a number) ends the descent.
        if c.is_nan() || c >= best {
            break;
        }
        let done = best - c <= 1e-12 * best;
        (h, best) = (next, c);
        if done {
            break;
        }
    }
    h
}

/// The affine map (as a homography with last row 0 0 1) from `src` to `dst`, least squares.
pub fn affine(src: &[Point], dst: &[Point]) -> Option<Matrix3<f64>> {
    if src.len() < 3 || src.len() != dst.len() {
        return None;
    }
    let mut a = DMatrix::zeros(src.len(), 3);
    let mut bx = DMatrix::zeros(src.len(), 1);
    let mut by = DMatrix::zeros(src.len(), 1);
    for (i, (s, d)) in src.iter().zip(dst).enumerate() {
        a[(i, 0)] = s.0;
        a[(i, 1)] = s.1;
        a[(i, 2)] = 1.0;
        bx[(i, 0)] = d.0;
        by[(i, 0)] = d.1;
    }
    let svd = SVD::new(a, true, true);
    let rx = svd.solve(&bx, 1e-12).ok()?;
    let ry = svd.solve(&by, 1e-12).ok()?;
    Some(Matrix3::new(rx[0], rx[1], rx[2], ry[0], ry[1], ry[2], 0.0, 0.0, 1.0))
}

/// Reprojection error of a match under `h`, in pixels.
pub fn reprojection_error(h: &Matrix3<f64>, s: Point, d: Point) -> f64 {
    let p = apply(h, s);
    ((p.0 - d.0).powi(2) + (p.1 - d.1).powi(2)).sqrt()
}

/// Iterations needed for 99.9% confidence of one all-inlier sample.
fn needed(inliers: usize, n: usize, sample: usize) -> usize {
    let w = inliers as f64 / n.max(1) as f64;
    let all_in = w.powi(sample as i32);
    if all_in >= 1.0 {
        return 1;
    }
    if all_in <= 0.0 {
        return usize::MAX;
    }
    ((0.001f64).ln() / (1.0 - all_in).ln()).ceil().max(1.0) as usize
}

/// RANSAC over correspondences `a[i] <-> b[i]`: fit on random minimal samples, keep the
/// model with most matches whose `error` is under the threshold, stop early by the adaptive
/// bound, then refit on those inliers. Returns the refitted model and the best sample's
/// inliers (as refitted-on).
fn ransac<M>(
    a: &[Point],
    b: &[Point],
    cfg: &Ransac,
    (minimal, local): (usize, bool),
    fit: impl Fn(&[Point], &[Point]) -> Option<M>,
    error: impl Fn(&M, Point, Point) -> f64,
) -> Option<(M, Vec<usize>)> {
    let n = a.len();
    if n < minimal || n != b.len() {
        return None;
    }
    let pick = |idx: &mut dyn Iterator<Item = usize>| -> (Vec<Point>, Vec<Point>) { idx.map(|i| (a[i], b[i])).unzip() };
    let mut rng = StdRng::seed_from_u64(cfg.seed);
    let mut best: Vec<usize> = Vec::new();
    let mut limit = cfg.iterations;
    let mut it = 0;
    let inliers_of = |m: &M| -> Vec<usize> { (0..n).filter(|&i| error(m, a[i], b[i]) < cfg.threshold).collect() };
    while it < limit {
        it += 1;
        let (sa, sb) = pick(&mut sample(&mut rng, n, minimal).into_iter());
        let Some(m) = fit(&sa, &sb) else { continue };
        let mut inliers = inliers_of(&m);
        if inliers.len() > best.len() {
            // Local optimisation: a new best is refitted on its inliers while that gains
            // some (a minimal sample's model carries its four points' noise).
            if local {
                loop {
                    let (sa, sb) = pick(&mut inliers.iter().copied());
                    let Some(refit) = fit(&sa, &sb) else { break };
                    let more = inliers_of(&refit);
                    if more.len() <= inliers.len() {
                        break;
                    }
                    inliers = more;
                }
            }
            best = inliers;
            // The adaptive bound assumes one model: where two nearly agree (a strong
            // perspective seen from a small patch) it stops on whichever came first.
            if !local {
                limit = limit.min(needed(best.len(), n, minimal));
            }
        }
    }
    if best.len() < minimal {
        return None;
    }
    let (sa, sb) = pick(&mut best.iter().copied());
    Some((fit(&sa, &sb)?, best))
}

fn ransac_2d(
    src: &[Point],
    dst: &[Point],
    cfg: &Ransac,
    sample: (usize, bool),
    fit: fn(&[Point], &[Point]) -> Option<Matrix3<f64>>,
) -> Option<Fit<Matrix3<f64>>> {
    let (model, _) = ransac(src, dst, cfg, sample, fit, reprojection_error)?;
    // The inliers of the refitted model.
    let inliers = (0..src.len()).filter(|&i| reprojection_error(&model, src[i], dst[i]) < cfg.threshold).collect();
    Some(Fit { model, inliers })
}

/// A homography by RANSAC over 4-point samples.
pub fn ransac_homography(src: &[Point], dst: &[Point], cfg: &Ransac) -> Option<Fit<Matrix3<f64>>> {
    ransac_2d(src, dst, cfg, (4, false), homography)
}

/// `ransac_homography` with local optimisation (LO-RANSAC): each new best model is
/// refitted on its inliers while that gains inliers, so the models compared are least
/// squares fits, not four points' noise.
pub fn lo_ransac_homography(src: &[Point], dst: &[Point], cfg: &Ransac) -> Option<Fit<Matrix3<f64>>> {
    ransac_2d(src, dst, cfg, (4, true), homography)
}

/// An affine map by RANSAC over 3-point samples.
pub fn ransac_affine(src: &[Point], dst: &[Point], cfg: &Ransac) -> Option<Fit<Matrix3<f64>>> {
    ransac_2d(src, dst, cfg, (3, false), affine)
}

/// The essential matrix from normalised correspondences (eight-point algorithm), with
/// the singular values forced to (1, 1, 0).
pub fn essential(a: &[Point], b: &[Point]) -> Option<Matrix3<f64>> {
    if a.len() < 8 || a.len() != b.len() {
        return None;
    }
    let mut m = DMatrix::zeros(a.len(), 9);
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        let row = [q.0 * p.0, q.0 * p.1, q.0, q.1 * p.0, q.1 * p.1, q.1, p.0, p.1, 1.0];
        for (c, &v) in row.iter().enumerate() {
            m[(i, c)] = v;
        }
    }
    let e = Matrix3::from_row_slice(&null_vector(m)?);
    let svd = SVD::new(e, true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    Some(u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0)) * v_t)
}

/// Sampson distance of a normalised correspondence to the epipolar constraint b^T E a = 0.
pub fn sampson(e: &Matrix3<f64>, a: Point, b: Point) -> f64 {
    let (pa, pb) = (Vector3::new(a.0, a.1, 1.0), Vector3::new(b.0, b.1, 1.0));
    let ea = e * pa;
    let etb = e.transpose() * pb;
    let num = pb.dot(&ea).powi(2);
    let den = ea.x.powi(2) + ea.y.powi(2) + etb.x.powi(2) + etb.y.powi(2);
    if den > 0.0 { num / den } else { f64::INFINITY }
}

/// The camera motion between two views: x_b = R x_a + t for scene points in camera a's
/// frame, with |t| = 1.
#[derive(Clone, Debug)]
pub struct Motion {
    /// Rotation.
    pub rotation: Matrix3<f64>,
    /// Unit translation.
    pub translation: Vector3<f64>,
    /// Matches in front of both cameras under this motion.
    pub in_front: usize,
}

/// Depth of a point in both cameras: least squares for za (R xa) + t = zb xb.
fn depths(r: &Matrix3<f64>, t: &Vector3<f64>, a: Point, b: Point) -> (f64, f64) {
    let ra = r * Vector3::new(a.0, a.1, 1.0);
    let xb = Vector3::new(b.0, b.1, 1.0);
    // Unknowns (za, zb) in [ra, -xb] (za, zb)^T = -t; normal equations.
    let (aa, ab, bb) = (ra.dot(&ra), ra.dot(&xb), xb.dot(&xb));
    let (r0, r1) = (-t.dot(&ra), t.dot(&xb));
    let det = aa * bb - ab * ab;
    if det.abs() < 1e-12 {
        return (0.0, 0.0);
    }
    ((r0 * bb + ab * r1) / det, (aa * r1 + ab * r0) / det)
}

/// Decomposes E into the one of its four motions that puts the most points in front of
/// both cameras.
pub fn motion_from_essential(e: &Matrix3<f64>, a: &[Point], b: &[Point]) -> Option<Motion> {
    let svd = SVD::new(*e, true, true);
    let (mut u, mut v_t) = (svd.u?, svd.v_t?);
    if u.determinant() < 0.0 {
        u = -u;
    }
    if v_t.determinant() < 0.0 {
        v_t = -v_t;
    }
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let t = u.column(2).into_owned();
    let mut best: Option<Motion> = None;
    for r in [u * w * v_t, u * w.transpose() * v_t] {
        for t in [t, -t] {
            let in_front = a.iter().zip(b).filter(|(p, q)| {
                let (za, zb) = depths(&r, &t, **p, **q);
                za > 0.0 && zb > 0.0
            });
            let n = in_front.count();
            if best.as_ref().is_none_or(|m| n > m.in_front) {
                best = Some(Motion { rotation: r, translation: t.normalize(), in_front: n });
            }
        }
    }
    best
}

/// Pose estimation: E by RANSAC over 8-point samples on normalised points, then the
/// motion. `focal` and `centre` are the pinhole intrinsics shared by both views.
pub fn ransac_motion(
    a: &[Point],
    b: &[Point],
    focal: f64,
    centre: Point,
    cfg: &Ransac,
) -> Option<(Motion, Vec<usize>)> {
    let norm = |p: &Point| ((p.0 - centre.0) / focal, (p.1 - centre.1) / focal);
    let (na, nb): (Vec<Point>, Vec<Point>) = (a.iter().map(norm).collect(), b.iter().map(norm).collect());
    let (e, best) = ransac(&na, &nb, cfg, (8, false), essential, |e: &Matrix3<f64>, p, q| sampson(e, p, q))?;
    let (sa, sb): (Vec<Point>, Vec<Point>) = best.iter().map(|&i| (na[i], nb[i])).unzip();
    let motion = motion_from_essential(&e, &sa, &sb)?;
    Some((motion, best))
}
