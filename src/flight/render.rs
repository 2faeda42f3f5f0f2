//! A timeline rendered into what the loop reads: each camera's frames (`DIR/CAMERA/`,
//! numbered PNGs at the camera's rate), the non-vision sources (`DIR/sources.csv`, a trace
//! of the `observe` events) and the ground truth per slice (`DIR/truth.json`). Each camera
//! sees a fixed seeded scene with sensor noise; objects move on known paths. Frames are
//! written as they are drawn, so an hour of video needs one frame of memory.

use super::timeline::{Event, Timeline};
use crate::model::num::to_f64;
use crate::model::{CameraId, Model};
use crate::vision::synth::texture;
use crate::vision::{GrayImage, Map};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What to render.
#[derive(Clone, Debug)]
pub struct Options {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// The scenes' and the noise's seed.
    pub seed: u64,
}

/// Why rendering stopped.
#[derive(Debug)]
pub enum RenderError {
    /// A file could not be written.
    Io(PathBuf, std::io::Error),
    /// A frame could not be encoded.
    Image(PathBuf, image::ImageError),
    /// The frame size is outside 32x32 to 4096x4096.
    Size(u32, u32),
    /// The frames would hold more than `MAX_RENDERED_PIXELS` pixels in all.
    TooMuch {
        /// Frames over every camera.
        frames: u64,
        /// Pixels in all.
        pixels: u64,
    },
}

/// The most pixels one render writes (about 4.3 x 10^9: an hour of 720x480 frames at one
/// per second on each of three cameras); a timeline of a day at 20 frames a second would
/// write terabytes of PNG.
pub const MAX_RENDERED_PIXELS: u64 = 1 << 32;

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::Io(p, e) => write!(f, "cannot write {}: {e}", p.display()),
            RenderError::Image(p, e) => write!(f, "cannot write {}: {e}", p.display()),
            RenderError::Size(w, h) => write!(f, "{w}x{h}: frames are 32x32 to 4096x4096"),
            RenderError::TooMuch { frames, pixels } => write!(
                f,
                "the timeline needs {frames} frames ({pixels} pixels), more than the limit of {MAX_RENDERED_PIXELS} \
                 pixels; shorten it, or lower --width/--height or the cameras' rates"
            ),
        }
    }
}

impl std::error::Error for RenderError {}

/// An object's path: where it is at `age` frames after its event started.
struct Mover {
    radius: f32,
    shade: f32,
    start: (f32, f32),
    velocity: (f32, f32),
}

impl Mover {
    fn of(event: &Event, scale: f32, w: f32, h: f32) -> Option<Mover> {
        match event {
            // An obstacle is large, bright and fast: it crosses the forward view.
            Event::Obstacle(_) => Some(Mover {
                radius: 42.0 * scale,
                shade: 235.0,
                start: (0.25 * w, 0.4 * h),
                velocity: (6.0 * scale, 1.0 * scale),
            }),
            // A ground target is small, dark and slow.
            Event::Target(_) => Some(Mover {
                radius: 18.0 * scale,
                shade: 20.0,
                start: (0.6 * w, 0.6 * h),
                velocity: (-2.0 * scale, 1.5 * scale),
            }),
            _ => None,
        }
    }

    /// The centre `age` frames in, bouncing off the frame's edges.
    fn centre(&self, age: f32, w: f32, h: f32) -> (f32, f32) {
        let bounce = |p0: f32, v: f32, lo: f32, hi: f32| {
            let span = (hi - lo).max(1.0);
            let p = (p0 - lo + v * age).rem_euclid(2.0 * span);
            lo + if p > span { 2.0 * span - p } else { p }
        };
        (
            bounce(self.start.0, self.velocity.0, self.radius, w - self.radius),
            bounce(self.start.1, self.velocity.1, self.radius, h - self.radius),
        )
    }
}

/// One object in a camera at a slice's start, for the truth file.
#[derive(Serialize)]
struct Seen {
    event: &'static str,
    centre: [f32; 2],
    radius: f32,
}

#[derive(Serialize)]
struct CameraTruth<'a> {
    camera: &'a str,
    frames: bool,
    objects: Vec<Seen>,
}

#[derive(Serialize)]
struct SliceTruth<'a> {
    t: u64,
    time_s: f64,
    cameras: Vec<CameraTruth<'a>>,
    sources: std::collections::BTreeMap<&'a str, &'a str>,
}

/// What was written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rendered {
    /// Slices.
    pub slices: u64,
    /// Frames written, per camera.
    pub frames: Vec<u64>,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> RenderError + '_ {
    move |e| RenderError::Io(path.to_path_buf(), e)
}

/// Renders `timeline` for `model` into `out`.
pub fn render(model: &Model, timeline: &Timeline, opts: &Options, out: &Path) -> Result<Rendered, RenderError> {
    if !(32..=4096).contains(&opts.width) || !(32..=4096).contains(&opts.height) {
        return Err(RenderError::Size(opts.width, opts.height));
    }
    let slice_s = to_f64(&model.mission.slice_ms) / 1000.0;
    let slices = (timeline.length_s / slice_s - 1e-9).ceil().max(1.0) as u64;
    let (w, h) = (opts.width as usize, opts.height as usize);
    let scale = opts.width as f32 / 720.0;
    let total: u64 = model.cameras.iter().map(|c| slices.saturating_mul(c.frames_per_slice as u64)).sum();
    let pixels = total.saturating_mul(opts.width as u64 * opts.height as u64);
    if pixels > MAX_RENDERED_PIXELS {
        return Err(RenderError::TooMuch { frames: total, pixels });
    }
    let mut frames = Vec::new();
    for (c, cam) in model.cameras.iter().enumerate() {
        let dir = out.join(&cam.name);
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let mut rng = StdRng::seed_from_u64(opts.seed ^ (c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let scene = texture(w, h, &mut rng);
        let n = cam.frames_per_slice as u64;
        let rate = to_f64(&cam.rate_hz);
        let mut img = GrayImage::new(opts.width, opts.height);
        let mut written = 0;
        for i in 0..slices * n {
            let s = i as f64 / rate;
            if !timeline.linked(CameraId(c), s) {
                continue;
            }
            draw(&mut img, &scene, timeline, CameraId(c), s, rate, scale, &mut rng);
            let path = dir.join(format!("frame{i:06}.png"));
            img.save(&path).map_err(|e| RenderError::Image(path.clone(), e))?;
            written += 1;
        }
        frames.push(written);
    }
    write_sources(model, timeline, slices, slice_s, out)?;
    write_truth(model, timeline, slices, slice_s, opts, out)?;
    Ok(Rendered { slices, frames })
}

/// One frame at time `s`: the scene, the objects whose events hold, noise.
#[allow(clippy::too_many_arguments)]
fn draw(
    img: &mut GrayImage,
    scene: &Map,
    timeline: &Timeline,
    cam: CameraId,
    s: f64,
    rate: f64,
    scale: f32,
    rng: &mut StdRng,
) {
    let (w, h) = (scene.width as f32, scene.height as f32);
    let built: Vec<(Mover, f32)> = timeline
        .events
        .iter()
        .filter(|e| e.holds(s) && matches!(e.event, Event::Obstacle(c) | Event::Target(c) if c == cam))
        .filter_map(|e| Mover::of(&e.event, scale, w, h).map(|m| (m, ((s - e.start) * rate) as f32)))
        .collect();
    let active: Vec<((f32, f32), &Mover)> = built.iter().map(|(m, age)| (m.centre(*age, w, h), m)).collect();
    for (y, row) in img.as_mut().chunks_exact_mut(scene.width).enumerate() {
        for (x, px) in row.iter_mut().enumerate() {
            let mut v = scene.data[y * scene.width + x];
            for ((cx, cy), m) in &active {
                let (dx, dy) = (x as f32 - cx, y as f32 - cy);
                if dx * dx + dy * dy <= m.radius * m.radius {
                    // A little texture, so the object has corners and a template to match.
                    v = m.shade + 8.0 * (dx * 0.3).sin();
                }
            }
            *px = (v + rng.random_range(-3.0f32..3.0)).round().clamp(0.0, 255.0) as u8;
        }
    }
}

fn write_sources(model: &Model, timeline: &Timeline, slices: u64, slice_s: f64, out: &Path) -> Result<(), RenderError> {
    let net = &model.dbn;
    let vars = timeline.observed();
    let path = out.join("sources.csv");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&path).map_err(io(&path))?);
    let mut text = String::from("t");
    for &v in &vars {
        text.push(',');
        text.push_str(&net.vars[v].name);
    }
    writeln!(f, "{text}").map_err(io(&path))?;
    for t in 0..slices {
        write!(f, "{t}").map_err(io(&path))?;
        for &v in &vars {
            let state = timeline.state_at(v, t as f64 * slice_s);
            write!(f, ",{}", net.vars[v].states[state as usize]).map_err(io(&path))?;
        }
        writeln!(f).map_err(io(&path))?;
    }
    f.flush().map_err(io(&path))
}

fn write_truth(
    model: &Model,
    timeline: &Timeline,
    slices: u64,
    slice_s: f64,
    opts: &Options,
    out: &Path,
) -> Result<(), RenderError> {
    let net = &model.dbn;
    let path = out.join("truth.json");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&path).map_err(io(&path))?);
    let (w, h, scale) = (opts.width as f32, opts.height as f32, opts.width as f32 / 720.0);
    write!(f, "{{\"slices\": [").map_err(io(&path))?;
    for t in 0..slices {
        let s = t as f64 * slice_s;
        let cameras = model
            .cameras
            .iter()
            .enumerate()
            .map(|(c, cam)| {
                let rate = to_f64(&cam.rate_hz);
                let objects = timeline
                    .events
                    .iter()
                    .filter(|e| {
                        e.holds(s) && matches!(e.event, Event::Obstacle(k) | Event::Target(k) if k == CameraId(c))
                    })
                    .filter_map(|e| {
                        let m = Mover::of(&e.event, scale, w, h)?;
                        let (x, y) = m.centre(((s - e.start) * rate) as f32, w, h);
                        let event = if matches!(e.event, Event::Obstacle(_)) { "obstacle" } else { "target" };
                        Some(Seen { event, centre: [x, y], radius: m.radius })
                    })
                    .collect();
                CameraTruth { camera: &cam.name, frames: timeline.linked(CameraId(c), s), objects }
            })
            .collect();
        let sources = timeline
            .observed()
            .into_iter()
            .map(|v| (net.vars[v].name.as_str(), net.vars[v].states[timeline.state_at(v, s) as usize].as_str()))
            .collect();
        let truth = SliceTruth { t, time_s: s, cameras, sources };
        write!(f, "{}\n  ", if t == 0 { "" } else { "," }).map_err(io(&path))?;
        serde_json::to_writer(&mut f, &truth).map_err(|e| RenderError::Io(path.clone(), e.into()))?;
    }
    writeln!(f, "\n]}}").map_err(io(&path))?;
    f.flush().map_err(io(&path))
}
