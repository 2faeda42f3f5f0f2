//! Harris corners: Sobel gradients, the structure tensor smoothed by a Gaussian window,
//! response R = det(M) - k trace(M)^2, non-maximum suppression in a square window, and the
//! strongest N.

use super::{GrayImage, Map, blur5_into};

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
        Params { k: 0.04, radius: 4, max_corners: 500, min_fraction: 0.001, border: 16 }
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

/// A detector with its buffers, for frames of one size: `corners` allocates nothing but
/// its result.
pub struct Detector {
    p: Params,
    products: [Map; 3],
    smooth: [Map; 3],
    tmp: Map,
    r: Map,
}

impl Detector {
    /// A detector for `width` x `height` frames.
    pub fn new(width: usize, height: usize, p: Params) -> Detector {
        let m = || Map::new(width, height);
        Detector { p, products: [m(), m(), m()], smooth: [m(), m(), m()], tmp: m(), r: m() }
    }

    /// The Harris response of every pixel of `img`.
    pub fn response(&mut self, img: &GrayImage) -> &Map {
        let (w, h) = (img.width() as usize, img.height() as usize);
        if w < 3 || h < 3 {
            // Too small for a 3x3 gradient: no response.
            self.r = Map::new(w, h);
            return &self.r;
        }
        if (w, h) != (self.r.width, self.r.height) {
            // A frame of another size: new buffers (this allocates, once per size change).
            *self = Detector::new(w, h, self.p);
        }
        let px = img.as_raw();
        let [ixx, iyy, ixy] = &mut self.products;
        for y in 1..h.saturating_sub(1) {
            let (up, mid, down) = (&px[(y - 1) * w..y * w], &px[y * w..(y + 1) * w], &px[(y + 1) * w..(y + 2) * w]);
            let (rxx, ryy, rxy) = (
                &mut ixx.data[y * w..(y + 1) * w],
                &mut iyy.data[y * w..(y + 1) * w],
                &mut ixy.data[y * w..(y + 1) * w],
            );
            for x in 1..w - 1 {
                let f = |r: &[u8], k: usize| r[k] as f32;
                let gx = (f(up, x + 1) + 2.0 * f(mid, x + 1) + f(down, x + 1))
                    - (f(up, x - 1) + 2.0 * f(mid, x - 1) + f(down, x - 1));
                let gy = (f(down, x - 1) + 2.0 * f(down, x) + f(down, x + 1))
                    - (f(up, x - 1) + 2.0 * f(up, x) + f(up, x + 1));
                rxx[x] = gx * gx;
                ryy[x] = gy * gy;
                rxy[x] = gx * gy;
            }
        }
        for (src, dst) in self.products.iter().zip(self.smooth.iter_mut()) {
            blur5_into(src, &mut self.tmp, dst);
        }
        let k = self.p.k;
        let [sxx, syy, sxy] = &self.smooth;
        for (((r, a), b), c) in self.r.data.iter_mut().zip(&sxx.data).zip(&syy.data).zip(&sxy.data) {
            *r = a * b - c * c - k * (a + b) * (a + b);
        }
        &self.r
    }

    /// The strongest corners of `img` after non-maximum suppression.
    pub fn corners(&mut self, img: &GrayImage) -> Vec<Corner> {
        let p = self.p;
        let r = self.response(img);
        strongest(r, &p)
    }
}

/// The Harris response of every pixel.
pub fn response(img: &GrayImage, k: f32) -> Map {
    let mut d = Detector::new(img.width() as usize, img.height() as usize, Params { k, ..Params::default() });
    d.response(img).clone()
}

/// The strongest corners after non-maximum suppression.
pub fn corners(img: &GrayImage, p: &Params) -> Vec<Corner> {
    Detector::new(img.width() as usize, img.height() as usize, *p).corners(img)
}

fn strongest(r: &Map, p: &Params) -> Vec<Corner> {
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
            // Cheap rejection first: most candidates lose to a direct neighbour.
            if r.at(x + 1, y) > v || r.at(x - 1, y) > v || r.at(x, y + 1) > v || r.at(x, y - 1) > v {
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
