//! Object tracking with a dynamic neural field (Amari): a 2D field u over the image at 1/8
//! resolution, driven by an input map (foreground or saliency), with local excitation and
//! global inhibition:
//!
//!   tau du/dt = -u + h + c_in I(x) + c_exc (G * f(u))(x) - c_inh mean(f(u))
//!
//! with f a steep sigmoid and G a normalised Gaussian. Excitation stronger than the resting
//! level |h| lets an activity peak sustain itself when its input disappears (an occlusion),
//! and the peak follows its input as it moves. The track holds while the peak is above 0.

use super::{GrayImage, Map};

/// Field parameters.
#[derive(Clone, Copy, Debug)]
pub struct Params {
    /// Field cell size in pixels.
    pub cell: u32,
    /// Resting level h (negative).
    pub rest: f32,
    /// Input gain.
    pub input: f32,
    /// Local excitation gain.
    pub excitation: f32,
    /// Width of the excitation kernel, in cells.
    pub sigma: f32,
    /// Global inhibition gain.
    pub inhibition: f32,
    /// Euler steps per frame, each dt / tau.
    pub steps: usize,
    /// dt / tau.
    pub rate: f32,
}

impl Default for Params {
    fn default() -> Params {
        Params { cell: 8, rest: -0.5, input: 2.0, excitation: 1.5, sigma: 1.5, inhibition: 12.0, steps: 5, rate: 0.3 }
    }
}

/// What the tracker reports per frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Track {
    /// The field's peak, in frame pixels (cell centre).
    pub peak: (f32, f32),
    /// The peak activation.
    pub activation: f32,
    /// Whether a target is held (activation above 0).
    pub holds: bool,
}

/// A field sized for frames of `width` x `height`.
pub struct Tracker {
    p: Params,
    u: Map,
    kernel: Vec<f32>,
    scratch: Map,
    act: Map,
    input: Map,
    last: Option<(usize, usize)>,
}

fn sigmoid(u: f32) -> f32 {
    1.0 / (1.0 + (-8.0 * u).exp())
}

/// One pass of a separable convolution of a `w` x `h` field: along rows or along columns.
fn convolve_axis(src: &[f32], dst: &mut [f32], w: usize, h: usize, kernel: &[f32], rows: bool) {
    let r = (kernel.len() / 2) as isize;
    let (along, len) = if rows { (1, w) } else { (w, h) };
    for (k, d) in dst.iter_mut().enumerate() {
        let pos = if rows { k % w } else { k / w } as isize;
        let mut s = 0.0;
        for (j, c) in kernel.iter().enumerate() {
            let p = pos + j as isize - r;
            if p >= 0 && (p as usize) < len {
                s += c * src[(k as isize + (j as isize - r) * along as isize) as usize];
            }
        }
        *d = s;
    }
}

impl Tracker {
    /// A resting field.
    pub fn new(width: u32, height: u32, p: Params) -> Tracker {
        let (w, h) = (width.div_ceil(p.cell) as usize, height.div_ceil(p.cell) as usize);
        let r = (3.0 * p.sigma).ceil() as i32;
        let mut kernel: Vec<f32> = (-r..=r).map(|k| (-(k * k) as f32 / (2.0 * p.sigma * p.sigma)).exp()).collect();
        let total: f32 = kernel.iter().sum();
        kernel.iter_mut().for_each(|k| *k /= total);
        let mut u = Map::new(w, h);
        u.data.iter_mut().for_each(|v| *v = p.rest);
        Tracker { p, u, kernel, scratch: Map::new(w, h), act: Map::new(w, h), input: Map::new(w, h), last: None }
    }

    /// The field activation (for pictures).
    pub fn field(&self) -> &Map {
        &self.u
    }

    /// Separable Gaussian of `act` into `act` (through `scratch`), zero outside the field.
    fn convolve(&mut self) {
        let (w, h) = (self.u.width, self.u.height);
        convolve_axis(&self.act.data, &mut self.scratch.data, w, h, &self.kernel, true);
        convolve_axis(&self.scratch.data, &mut self.act.data, w, h, &self.kernel, false);
    }

    /// The strongest cell within `r` cells of `at`.
    fn local_max(&self, at: (usize, usize), r: usize) -> Option<(usize, usize, f32)> {
        let (w, h) = (self.u.width, self.u.height);
        let mut best: Option<(usize, usize, f32)> = None;
        for y in at.1.saturating_sub(r)..(at.1 + r + 1).min(h) {
            for x in at.0.saturating_sub(r)..(at.0 + r + 1).min(w) {
                let v = self.u.at(x, y);
                if best.is_none_or(|b| v > b.2) {
                    best = Some((x, y, v));
                }
            }
        }
        best
    }

    /// Feeds one input frame (any 8-bit map: 255 = strongest) and reports the track.
    pub fn step(&mut self, input: &GrayImage) -> Track {
        let (w, h) = (self.u.width, self.u.height);
        if w == 0 || h == 0 || input.width() == 0 {
            return Track { peak: (0.0, 0.0), activation: self.p.rest, holds: false };
        }
        let c = self.p.cell;
        // Mean-pool the input into cells, scaled to [0, 1].
        self.input.data.iter_mut().for_each(|v| *v = 0.0);
        let mut counts = vec![0u32; w * h];
        for (y, row) in input.as_raw().chunks_exact(input.width() as usize).enumerate() {
            let cy = (y as u32 / c) as usize;
            if cy >= h {
                break;
            }
            for (x, &p) in row.iter().enumerate() {
                let i = cy * w + (x as u32 / c) as usize;
                if i < w * h {
                    self.input.data[i] += p as f32 / 255.0;
                    counts[i] += 1;
                }
            }
        }
        self.input.data.iter_mut().zip(&counts).for_each(|(v, &n)| *v /= n.max(1) as f32);
        for _ in 0..self.p.steps {
            for (a, &u) in self.act.data.iter_mut().zip(&self.u.data) {
                *a = sigmoid(u);
            }
            let mean = self.act.data.iter().sum::<f32>() / (w * h) as f32;
            self.convolve();
            let p = self.p;
            for ((u, &l), &i) in self.u.data.iter_mut().zip(&self.act.data).zip(&self.input.data) {
                let du = -*u + p.rest + p.input * i + p.excitation * l - p.inhibition * mean;
                *u += p.rate * du;
            }
        }
        // Continuity: while a track holds, follow the strongest activation near its last
        // peak, so a second target elsewhere in the field does not steal the track.
        let (x, y, a) = match self.last.and_then(|l| self.local_max(l, 6)) {
            Some(m) if m.2 > 0.0 => m,
            _ => self.u.argmax(),
        };
        let holds = a > 0.0;
        self.last = holds.then_some((x, y));
        // The cell centre, inside the frame (a frame smaller than a cell has its last cell
        // cut short).
        let (fw, fh) = (input.width() as f32, input.height() as f32);
        let centre = |k: usize, size: f32| ((k as f32 + 0.5) * c as f32).min((size - 1.0).max(0.0));
        Track { peak: (centre(x, fw), centre(y, fh)), activation: a, holds }
    }
}
