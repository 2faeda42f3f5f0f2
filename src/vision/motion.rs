//! Motion detection by per-pixel mixture-of-Gaussians background subtraction (after
//! Stauffer and Grimson, with Zivkovic's weight update), shadow-free.
//!
//! Each pixel keeps K Gaussians (weight, mean, variance), sorted by weight. A new value
//! matches the first component within `var_threshold` squared standard deviations; the
//! components whose cumulative weight stays under `background_ratio` model the background.
//! A pixel is foreground when it matches no background component. The matched component
//! learns at rate `alpha / weight`; with no match, the weakest component is replaced.
//! Two departures from OpenCV's MOG2, both measured by `tests/vision.rs`: a global
//! illumination offset is removed before matching, and the background ratio is 0.7.

use super::GrayImage;
use super::labeling::{Region, label};

/// The model's parameters.
#[derive(Clone, Copy, Debug)]
pub struct Params {
    /// Gaussians per pixel (1..=8).
    pub components: usize,
    /// Learning rate: the weight of the newest frame.
    pub alpha: f32,
    /// Match when (x - mean)^2 < var_threshold * variance.
    pub var_threshold: f32,
    /// Cumulative weight of the components that model the background.
    pub background_ratio: f32,
    /// Variance of a new component.
    pub initial_variance: f32,
    /// Smallest variance a component may shrink to (keeps sensor noise in the background).
    pub min_variance: f32,
    /// Remove a global brightness change before matching: the median, over a sparse grid
    /// of pixels, of the difference to the strongest component's mean. The model then
    /// stays in the first frame's illumination, so a cloud or an exposure change does not
    /// flood the mask.
    pub compensate_illumination: bool,
}

impl Default for Params {
    fn default() -> Params {
        Params {
            components: 3,
            alpha: 0.01,
            var_threshold: 16.0,
            // Lower than OpenCV's 0.9: a target that lingers (or turns back over its own
            // trail) must not become background within a dozen frames.
            background_ratio: 0.7,
            initial_variance: 36.0,
            min_variance: 16.0,
            compensate_illumination: true,
        }
    }
}

/// The background model of a frame size.
pub struct Mog {
    params: Params,
    width: u32,
    height: u32,
    /// Per pixel, `components` records of (weight, mean, variance).
    model: Vec<[f32; 3]>,
    frames: u64,
    samples: Vec<f32>,
}

/// What one frame produced.
#[derive(Clone, Debug)]
pub struct Detection {
    /// 255 = foreground, 0 = background.
    pub mask: GrayImage,
    /// Connected foreground regions of at least `min_area` pixels, largest first.
    pub blobs: Vec<Region>,
}

impl Mog {
    /// A model for `width` x `height` frames; it learns from the first frame on.
    pub fn new(width: u32, height: u32, params: Params) -> Mog {
        let k = params.components.clamp(1, 8);
        Mog {
            params: Params { components: k, ..params },
            width,
            height,
            model: vec![[0.0; 3]; (width * height) as usize * k],
            frames: 0,
            samples: Vec::new(),
        }
    }

    /// The frame size it models.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Frames seen so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Updates the model with `frame` and writes its foreground mask into `mask`; both
    /// must have the model's size (else an error and nothing changes).
    pub fn apply_into(&mut self, frame: &GrayImage, mask: &mut GrayImage) -> Result<(), SizeError> {
        for (what, img) in [("frame", frame), ("mask", &*mask)] {
            if img.dimensions() != (self.width, self.height) {
                return Err(SizeError { what, got: img.dimensions(), model: (self.width, self.height) });
            }
        }
        let p = self.params;
        let k = p.components;
        if self.frames == 0 {
            // The first frame seeds one component per pixel with all the weight.
            for (px, comps) in frame.as_raw().iter().zip(self.model.chunks_exact_mut(k)) {
                comps[0] = [1.0, *px as f32, p.initial_variance];
                comps[1..].iter_mut().for_each(|c| *c = [0.0, 0.0, p.initial_variance]);
            }
            mask.iter_mut().for_each(|m| *m = 0);
            self.frames = 1;
            return Ok(());
        }
        // Zivkovic's start-up: learn at 1/t until that falls below alpha, so the first
        // frame's foreground (a "ghost" where a target stood) fades within a few dozen frames.
        let alpha = p.alpha.max(1.0 / (self.frames as f32 + 1.0));
        let decay = 1.0 - alpha;
        let offset = if p.compensate_illumination { self.global_offset(frame) } else { 0.0 };
        for ((&px, comps), out) in frame.as_raw().iter().zip(self.model.chunks_exact_mut(k)).zip(mask.iter_mut()) {
            let x = px as f32 - offset;
            let mut matched = None;
            let mut before = 0.0f32;
            let mut foreground = true;
            for (j, c) in comps.iter().enumerate() {
                let d = x - c[1];
                if c[0] > 0.0 && d * d < p.var_threshold * c[2] {
                    matched = Some(j);
                    foreground = before > p.background_ratio;
                    break;
                }
                before += c[0];
            }
            for c in comps.iter_mut() {
                c[0] *= decay;
            }
            match matched {
                Some(j) => {
                    let c = &mut comps[j];
                    c[0] += alpha;
                    let rho = (alpha / c[0]).min(1.0);
                    let d = x - c[1];
                    c[1] += rho * d;
                    c[2] = (c[2] + rho * (d * d - c[2])).max(p.min_variance);
                    // Keep the components sorted by weight: the match can only move up.
                    let mut i = j;
                    while i > 0 && comps[i][0] > comps[i - 1][0] {
                        comps.swap(i, i - 1);
                        i -= 1;
                    }
                }
                None => {
                    // Replace the weakest; weights then sum to 1 again.
                    let last = &mut comps[k - 1];
                    let freed = last[0];
                    *last = [alpha + freed, x, p.initial_variance];
                    let total: f32 = comps.iter().map(|c| c[0]).sum();
                    comps.iter_mut().for_each(|c| c[0] /= total);
                    let mut i = k - 1;
                    while i > 0 && comps[i][0] > comps[i - 1][0] {
                        comps.swap(i, i - 1);
                        i -= 1;
                    }
                }
            }
            *out = if foreground { 255 } else { 0 };
        }
        self.frames += 1;
        Ok(())
    }

    /// The median difference between the frame and the background over every 7th pixel.
    fn global_offset(&mut self, frame: &GrayImage) -> f32 {
        let k = self.params.components;
        self.samples.clear();
        let model = &self.model;
        self.samples.extend(frame.as_raw().iter().enumerate().step_by(7).map(|(i, &px)| px as f32 - model[i * k][1]));
        if self.samples.is_empty() {
            return 0.0;
        }
        let mid = self.samples.len() / 2;
        *self.samples.select_nth_unstable_by(mid, f32::total_cmp).1
    }

    /// Updates the model and returns the mask and the blobs of at least `min_area` pixels.
    pub fn apply(&mut self, frame: &GrayImage, min_area: u32) -> Result<Detection, SizeError> {
        let mut mask = GrayImage::new(self.width, self.height);
        self.apply_into(frame, &mut mask)?;
        let mut blobs: Vec<Region> = label(&mask).regions.into_iter().filter(|r| r.area >= min_area).collect();
        blobs.sort_by(|a, b| b.area.cmp(&a.area).then(a.label.cmp(&b.label)));
        Ok(Detection { mask, blobs })
    }
}

/// A frame or mask whose size is not the background model's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SizeError {
    /// `frame` or `mask`.
    pub what: &'static str,
    /// Its width and height.
    pub got: (u32, u32),
    /// The model's.
    pub model: (u32, u32),
}

impl std::fmt::Display for SizeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let SizeError { what, got: (w, h), model: (mw, mh) } = *self;
        write!(f, "the {what} is {w}x{h}, the model is {mw}x{mh}")
    }
}

impl std::error::Error for SizeError {}

/// Precision, recall and F-measure of `mask` against the truth (255 = foreground).
pub fn f_measure(mask: &GrayImage, truth: &GrayImage) -> (f64, f64, f64) {
    let (mut tp, mut fp, mut fneg) = (0u64, 0u64, 0u64);
    for (&m, &t) in mask.as_raw().iter().zip(truth.as_raw()) {
        match (m > 0, t > 0) {
            (true, true) => tp += 1,
            (true, false) => fp += 1,
            (false, true) => fneg += 1,
            _ => {}
        }
    }
    let precision = if tp + fp == 0 { 1.0 } else { tp as f64 / (tp + fp) as f64 };
    let recall = if tp + fneg == 0 { 1.0 } else { tp as f64 / (tp + fneg) as f64 };
    let f = if precision + recall == 0.0 { 0.0 } else { 2.0 * precision * recall / (precision + recall) };
    (precision, recall, f)
}
