//! Harris corners: Sobel gradients, the structure tensor smoothed by a Gaussian window,
//! response R = det(M) - k trace(M)^2, non-maximum suppression in a square window, and the
//! strongest N.

use super::{GrayImage, Map, blur5};

/// Detector parameters.
#[derive(Clone, Copy, Debug)]
pub struct Params {
    /// The Harris constant (0.04 to 0.06).
    pub k: f32,
    /// Half-size of the non-maximum suppression window.
    pub radius: usize,
    /// Keep at most this many corners, strongest first.
    pub max_corners: usize,
    /// Ignore responses below this fraction of the strongest.
    pub min_fraction: f32,
    /// Pixels from the border where no corner is reported (descriptors need room).
    pub border: usize,
}

impl Default for Params {
    fn default() -> Params {
        Params { k: 0.04, radius: 4, max_corners: 500, min_fraction: 0.01, border: 16 }
    }
}

/// A corner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Corner {
    /// Column.
    pub x: usize,
    /// Row.
    pub y: usize,
    /// Harris response.
    pub response: f32,
}

/// The Harris response of every pixel.
pub fn response(img: &GrayImage, k: f32) -> Map {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let px = img.as_raw();
    let mut ixx = Map::new(w, h);
    let mut iyy = Map::new(w, h);
    let mut ixy = Map::new(w, h);
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let p = |dx: usize, dy: usize| px[(y + dy - 1) * w + x + dx - 1] as f32;
            let gx = (p(2, 0) + 2.0 * p(2, 1) + p(2, 2)) - (p(0, 0) + 2.0 * p(0, 1) + p(0, 2));
            let gy = (p(0, 2) + 2.0 * p(1, 2) + p(2, 2)) - (p(0, 0) + 2.0 * p(1, 0) + p(2, 0));
            let i = y * w + x;
            ixx.data[i] = gx * gx;
            iyy.data[i] = gy * gy;
            ixy.data[i] = gx * gy;
        }
    }
    let (sxx, syy, sxy) = (blur5(&ixx), blur5(&iyy), blur5(&ixy));
    let mut r = Map::new(w, h);
    for i in 0..w * h {
        let (a, b, c) = (sxx.data[i], syy.data[i], sxy.data[i]);
        r.data[i] = a * b - c * c - k * (a + b) * (a + b);
    }
    r
}

/// The strongest corners after non-maximum suppression.
pub fn corners(img: &GrayImage, p: &Params) -> Vec<Corner> {
    let r = response(img, p.k);
    let (w, h) = (r.width, r.height);
    let max = r.data.iter().copied().fold(0.0f32, f32::max);
    let floor = max * p.min_fraction;
    let mut out = Vec::new();
    let b = p.border.max(p.radius);
    for y in b..h.saturating_sub(b) {
        for x in b..w.saturating_sub(b) {
            let v = r.at(x, y);
            if v <= floor || v <= 0.0 {
                continue;
            }
            // A strict maximum against earlier pixels and a weak one against later pixels,
            // so plateaus keep exactly one corner.
            let mut is_max = true;
            'win: for yy in y - p.radius..=y + p.radius {
                for xx in x - p.radius..=x + p.radius {
                    let u = r.at(xx, yy);
                    let earlier = (yy, xx) < (y, x);
                    if u > v || (earlier && u == v) {
                        is_max = false;
                        break 'win;
                    }
                }
            }
            if is_max {
                out.push(Corner { x, y, response: v });
            }
        }
    }
    out.sort_by(|a, b| b.response.total_cmp(&a.response).then((a.y, a.x).cmp(&(b.y, b.x))));
    out.truncate(p.max_corners);
    out
}
