//! A seeded synthetic camera with ground truth: a textured background seen through camera
//! jitter, targets of known shape moving on known paths, sensor noise, a gradual global
//! illumination change and an occluder. Tests and benchmarks measure the vision tasks
//! against its truth; `sortie vision synth` writes it as PGM/PNG frames.

use super::{GrayImage, Map};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// What to generate.
#[derive(Clone, Debug)]
pub struct Config {
    /// Frame width.
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// Number of frames.
    pub frames: usize,
    /// Random seed.
    pub seed: u64,
    /// Number of moving targets (discs).
    pub targets: usize,
    /// Target radius in pixels.
    pub radius: f32,
    /// Target speed in pixels per frame.
    pub speed: f32,
    /// Largest camera jitter (each axis, pixels; 0 for a still camera).
    pub jitter: f32,
    /// Standard deviation of the sensor noise (gray levels).
    pub noise: f32,
    /// Illumination: `(first frame, frames, gray levels)`: the brightness rises linearly by
    /// the given amount over the given frames.
    pub illumination: Option<(usize, usize, f32)>,
    /// Occlusion of the first target: `(first frame, frames)`; a bar covers it.
    pub occlusion: Option<(usize, usize)>,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            width: 720,
            height: 480,
            frames: 60,
            seed: 0,
            targets: 2,
            radius: 18.0,
            speed: 3.0,
            jitter: 0.0,
            noise: 3.0,
            illumination: None,
            occlusion: None,
        }
    }
}

/// One generated frame with its truth.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The camera image.
    pub image: GrayImage,
    /// 255 where a visible target is, else 0.
    pub mask: GrayImage,
    /// Target centres in image coordinates.
    pub targets: Vec<(f32, f32)>,
    /// The camera offset of this frame: the scene point at image (x, y) is at
    /// (x + jitter.0, y + jitter.1) in the scene.
    pub jitter: (f32, f32),
    /// Whether the first target is hidden by the occluder.
    pub occluded: bool,
}

/// Value noise: a smooth random texture with detail at several scales.
pub fn texture(w: usize, h: usize, rng: &mut StdRng) -> Map {
    let mut out = Map::new(w, h);
    for (cell, amp) in [(64usize, 60.0f32), (16, 35.0), (4, 20.0)] {
        let (gw, gh) = (w / cell + 2, h / cell + 2);
        let grid: Vec<f32> = (0..gw * gh).map(|_| rng.random::<f32>() * amp).collect();
        let grid = Map { width: gw, height: gh, data: grid };
        for y in 0..h {
            for x in 0..w {
                out.data[y * w + x] += grid.sample(x as f32 / cell as f32, y as f32 / cell as f32);
            }
        }
    }
    // Sharp-edged patches (stones, markings): the corners a real ground image has.
    for _ in 0..(w * h / 900) {
        let (pw, ph) = (rng.random_range(4..18), rng.random_range(4..18));
        let (px, py) =
            (rng.random_range(0..w.saturating_sub(pw).max(1)), rng.random_range(0..h.saturating_sub(ph).max(1)));
        let shade = rng.random_range(-45.0f32..45.0);
        for y in py..(py + ph).min(h) {
            for x in px..(px + pw).min(w) {
                out.data[y * w + x] += shade;
            }
        }
    }
    // The background stays within [60, 190], so targets at 15 and 235 contrast with it.
    out.data.iter_mut().for_each(|v| *v = (*v + 60.0).clamp(60.0, 190.0));
    out
}

/// Generates the sequence.
pub fn generate(cfg: &Config) -> Vec<Frame> {
    let mut rng = StdRng::seed_from_u64(cfg.seed);
    let margin = cfg.jitter.ceil() as usize + 2;
    let (sw, sh) = (cfg.width + 2 * margin, cfg.height + 2 * margin);
    let scene = texture(sw, sh, &mut rng);
    let (w, h) = (cfg.width as f32, cfg.height as f32);
    // Targets start inside the frame and bounce off its edges.
    let mut pos: Vec<(f32, f32)> = (0..cfg.targets)
        .map(|_| {
            (
                cfg.radius + rng.random::<f32>() * (w - 2.0 * cfg.radius),
                cfg.radius + rng.random::<f32>() * (h - 2.0 * cfg.radius),
            )
        })
        .collect();
    let mut vel: Vec<(f32, f32)> = (0..cfg.targets)
        .map(|_| {
            let a = rng.random::<f32>() * std::f32::consts::TAU;
            (cfg.speed * a.cos(), cfg.speed * a.sin())
        })
        .collect();
    let shade: Vec<f32> = (0..cfg.targets).map(|k| if k % 2 == 0 { 235.0 } else { 15.0 }).collect();
    let mut frames = Vec::with_capacity(cfg.frames);
    for f in 0..cfg.frames {
        let jitter = if cfg.jitter > 0.0 {
            ((rng.random::<f32>() * 2.0 - 1.0) * cfg.jitter, (rng.random::<f32>() * 2.0 - 1.0) * cfg.jitter)
        } else {
            (0.0, 0.0)
        };
        let gain = match cfg.illumination {
            Some((start, len, delta)) if f >= start => delta * ((f - start) as f32 / len.max(1) as f32).min(1.0),
            _ => 0.0,
        };
        let occluded = cfg.occlusion.is_some_and(|(start, len)| f >= start && f < start + len);
        // The occluder: a vertical bar over the first target's position while it is hidden.
        let bar = occluded.then(|| pos[0].0);
        let mut img = vec![0u8; cfg.width * cfg.height];
        let mut mask = vec![0u8; cfg.width * cfg.height];
        for y in 0..cfg.height {
            for x in 0..cfg.width {
                let (sx, sy) = (x as f32 + jitter.0 + margin as f32, y as f32 + jitter.1 + margin as f32);
                let mut v = scene.sample(sx, sy);
                // Targets live in scene coordinates, so the jitter moves them with the scene.
                let (px, py) = (x as f32 + jitter.0, y as f32 + jitter.1);
                for (k, &(tx, ty)) in pos.iter().enumerate() {
                    let d2 = (px - tx).powi(2) + (py - ty).powi(2);
                    if d2 <= cfg.radius * cfg.radius {
                        v = shade[k] + 8.0 * ((px - tx) * 0.3).sin();
                        mask[y * cfg.width + x] = 255;
                    }
                }
                if bar.is_some_and(|bx| (px - bx).abs() <= cfg.radius * 2.5) {
                    v = 128.0;
                    mask[y * cfg.width + x] = 0;
                }
                let noise = if cfg.noise > 0.0 { gaussian(&mut rng) * cfg.noise } else { 0.0 };
                img[y * cfg.width + x] = (v + gain + noise).round().clamp(0.0, 255.0) as u8;
            }
        }
        frames.push(Frame {
            image: GrayImage::from_raw(cfg.width as u32, cfg.height as u32, img).expect("sizes"),
            mask: GrayImage::from_raw(cfg.width as u32, cfg.height as u32, mask).expect("sizes"),
            targets: pos.iter().map(|&(x, y)| (x - jitter.0, y - jitter.1)).collect(),
            jitter,
            occluded,
        });
        bounce(&mut pos, &mut vel, cfg.radius, (w, h));
    }
    frames
}

/// Moves each target by its velocity, reflecting it off the frame's edges (`size`).
fn bounce(pos: &mut [(f32, f32)], vel: &mut [(f32, f32)], radius: f32, (w, h): (f32, f32)) {
    for (p, v) in pos.iter_mut().zip(vel.iter_mut()) {
        p.0 += v.0;
        p.1 += v.1;
        if p.0 < radius || p.0 > w - radius {
            v.0 = -v.0;
            p.0 = p.0.clamp(radius, w - radius);
        }
        if p.1 < radius || p.1 > h - radius {
            v.1 = -v.1;
            p.1 = p.1.clamp(radius, h - radius);
        }
    }
}

/// A standard normal sample (Box-Muller).
fn gaussian(rng: &mut StdRng) -> f32 {
    let u1 = rng.random::<f32>().max(1e-7);
    let u2 = rng.random::<f32>();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}
