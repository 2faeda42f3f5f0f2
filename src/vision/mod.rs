//! The vision pipeline: the paper's tasks on 8-bit grayscale frames (720x480 on the UAV),
//! each returning a typed result and the measure its sensor variable reads.
//!
//! Frames are `image::GrayImage`; float maps (gradients, responses, fields) are `Map`.
//! Every algorithm is deterministic; those that sample (RANSAC) take a seed.

pub mod distance;
pub mod dnf;
pub mod evidence;
pub mod features;
pub mod frames;
pub mod geometry;
pub mod harris;
pub mod labeling;
pub mod motion;
pub mod orb;
pub mod path;
pub mod register;
pub mod saliency;
pub mod stabilize;
pub mod synth;
pub mod tasks;

pub use image::GrayImage;

/// A float image, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Map {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` values.
    pub data: Vec<f32>,
}

impl Map {
    /// A map of zeros.
    pub fn new(width: usize, height: usize) -> Map {
        Map { width, height, data: vec![0.0; width * height] }
    }

    /// The frame's pixels as floats.
    pub fn from_gray(img: &GrayImage) -> Map {
        Map {
            width: img.width() as usize,
            height: img.height() as usize,
            data: img.as_raw().iter().map(|&p| p as f32).collect(),
        }
    }

    /// The value at (x, y).
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// Bilinear sample at a real position (clamped to the border).
    pub fn sample(&self, x: f32, y: f32) -> f32 {
        if self.data.is_empty() {
            return 0.0;
        }
        let x = x.clamp(0.0, (self.width - 1) as f32);
        let y = y.clamp(0.0, (self.height - 1) as f32);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let top = self.at(x0, y0) * (1.0 - fx) + self.at(x1, y0) * fx;
        let bottom = self.at(x0, y1) * (1.0 - fx) + self.at(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Rounds and clamps into a frame.
    pub fn to_gray(&self) -> GrayImage {
        let px = self.data.iter().map(|v| v.round().clamp(0.0, 255.0) as u8).collect();
        GrayImage::from_raw(self.width as u32, self.height as u32, px).expect("sizes match")
    }

    /// Position and value of the maximum; (0, 0, 0) for an empty map.
    pub fn argmax(&self) -> (usize, usize, f32) {
        if self.data.is_empty() {
            return (0, 0, 0.0);
        }
        let (k, v) = self.data.iter().enumerate().fold((0, f32::MIN), |a, (k, &v)| if v > a.1 { (k, v) } else { a });
        (k % self.width, k / self.width, v)
    }
}

/// Separable blur with the binomial kernel [1 4 6 4 1] / 16 (a Gaussian of sigma 1),
/// borders replicated.
pub fn blur5(m: &Map) -> Map {
    let (mut tmp, mut out) = (Map::new(m.width, m.height), Map::new(m.width, m.height));
    blur5_into(m, &mut tmp, &mut out);
    out
}

/// `blur5` into caller storage (`tmp` and `out` of `m`'s size), for loops that must not
/// allocate per frame.
pub fn blur5_into(m: &Map, tmp: &mut Map, out: &mut Map) {
    let (w, h) = (m.width, m.height);
    if w == 0 || h == 0 {
        return;
    }
    for (src, dst) in m.data.chunks_exact(w).zip(tmp.data.chunks_exact_mut(w)) {
        blur_row(src, dst);
    }
    let row = |y: isize| {
        let y = y.clamp(0, h as isize - 1) as usize;
        &tmp.data[y * w..(y + 1) * w]
    };
    for (y, dst) in out.data.chunks_exact_mut(w).enumerate() {
        let y = y as isize;
        let (a, b, c, d, e) = (row(y - 2), row(y - 1), row(y), row(y + 1), row(y + 2));
        for x in 0..w {
            dst[x] = (a[x] + e[x] + 4.0 * (b[x] + d[x]) + 6.0 * c[x]) * (1.0 / 16.0);
        }
    }
}

/// One row of `blur5`: the interior without index clamping, the borders with it.
fn blur_row(src: &[f32], dst: &mut [f32]) {
    let w = src.len();
    let at = |x: isize| src[x.clamp(0, w as isize - 1) as usize];
    let edge = |x: usize| {
        let x = x as isize;
        (at(x - 2) + at(x + 2) + 4.0 * (at(x - 1) + at(x + 1)) + 6.0 * at(x)) * (1.0 / 16.0)
    };
    if w < 5 {
        for (x, d) in dst.iter_mut().enumerate() {
            *d = edge(x);
        }
        return;
    }
    for x in [0, 1, w - 2, w - 1] {
        dst[x] = edge(x);
    }
    for (d, win) in dst[2..w - 2].iter_mut().zip(src.windows(5)) {
        *d = (win[0] + win[4] + 4.0 * (win[1] + win[3]) + 6.0 * win[2]) * (1.0 / 16.0);
    }
}
