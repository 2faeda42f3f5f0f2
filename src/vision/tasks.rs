//! The tasks as the closed loop runs them: one `Runner` per (task, camera) a scenario
//! schedules, fed that camera's frames of the slice in order, giving its kind's measure
//! at the slice's end (`spec/LANGUAGE.md`, "Task kinds", defines each one).
//!
//! A runner keeps state across slices only while its task keeps running (the background
//! model of motion detection, the tracker's field); the loop drops a runner whose task was
//! not scheduled, so a task that resumes starts afresh rather than from a stale model.

use super::evidence::Measure;
use super::geometry::{Point, Ransac, apply, ransac_affine};
use super::labeling::label;
use super::motion::{Mog, Params as MogParams};
use super::path::{Grid, bfs};
use super::saliency::{match_template, most_salient};
use super::{GrayImage, dnf};
use crate::model::TaskKind;

/// Smallest blob motion detection reports, in pixels (below it is sensor noise).
pub const MIN_BLOB: u32 = 100;
/// Region labeling's foreground: pixels farther than this from the frame's median.
pub const REGION_CONTRAST: u8 = 80;
/// Distance measurement's assumed ground speed, m/s (the distance flown between the
/// slice's first and last frames is this times the time between them).
pub const SPEED_M_PER_S: f64 = 10.0;
/// Object recognition's template side, pixels.
pub const TEMPLATE: u32 = 31;
/// How far from the salient peak object recognition looks for the template, pixels.
pub const SEARCH_RADIUS: u32 = 16;
/// Path planning's occupancy cell, pixels.
pub const CELL: u32 = 8;
/// The seed of every RANSAC the loop runs, so a flight is reproducible.
const SEED: u64 = 0x51_1ce;

/// Why a frame could not be processed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TaskError {
    /// The frame's size differs from the frames the task has seen.
    FrameSize {
        /// The size it has seen.
        want: (u32, u32),
        /// This frame's.
        got: (u32, u32),
    },
}

impl std::fmt::Display for TaskError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TaskError::FrameSize { want, got } => {
                write!(f, "the frame is {}x{}, the task's earlier frames are {}x{}", got.0, got.1, want.0, want.1)
            }
        }
    }
}

impl std::error::Error for TaskError {}

/// One task on one camera, across the slices it keeps running.
pub struct Runner {
    kind: TaskKind,
    /// Seconds between two frames (distance measurement's baseline).
    frame_interval_s: f64,
    state: State,
}

enum State {
    Motion {
        mog: Option<Mog>,
        largest: u32,
    },
    Tracking {
        mog: Option<Mog>,
        tracker: Option<Box<dnf::Tracker>>,
        activation: f32,
    },
    /// The kinds that read the slice's first, last or last two frames only.
    Frames {
        first: Option<GrayImage>,
        previous: Option<GrayImage>,
        last: Option<GrayImage>,
        fed: u32,
    },
    Nothing,
}

impl Runner {
    /// A runner of `kind` on a camera delivering a frame every `frame_interval_s` seconds.
    pub fn new(kind: TaskKind, frame_interval_s: f64) -> Runner {
        let state = match kind {
            TaskKind::MotionDetection => State::Motion { mog: None, largest: 0 },
            TaskKind::VideoTracking => State::Tracking { mog: None, tracker: None, activation: 0.0 },
            TaskKind::EmergencyLanding => State::Nothing,
            _ => State::Frames { first: None, previous: None, last: None, fed: 0 },
        };
        Runner { kind, frame_interval_s, state }
    }

    /// Starts a slice: forgets the last slice's measure, keeps the models.
    pub fn begin_slice(&mut self) {
        match &mut self.state {
            State::Motion { largest, .. } => *largest = 0,
            State::Tracking { activation, .. } => *activation = 0.0,
            State::Frames { first, previous, last, fed } => {
                *first = None;
                *previous = None;
                *last = None;
                *fed = 0;
            }
            State::Nothing => {}
        }
    }

    /// Feeds the slice's next frame. Only what the kind needs is kept: the background
    /// models are updated in place, and at most three frames are held.
    pub fn frame(&mut self, img: &GrayImage) -> Result<(), TaskError> {
        match &mut self.state {
            State::Motion { mog, largest } => {
                let mog = mog.get_or_insert_with(|| Mog::new(img.width(), img.height(), MogParams::default()));
                let d = mog.apply(img, MIN_BLOB).map_err(|_| size_error(mog.size(), img))?;
                *largest = (*largest).max(d.blobs.first().map_or(0, |b| b.area));
            }
            State::Tracking { mog, tracker, activation } => {
                let mog = mog.get_or_insert_with(|| Mog::new(img.width(), img.height(), MogParams::default()));
                let d = mog.apply(img, MIN_BLOB).map_err(|_| size_error(mog.size(), img))?;
                let tracker = tracker
                    .get_or_insert_with(|| Box::new(dnf::Tracker::new(img.width(), img.height(), Default::default())));
                *activation = tracker.step(&d.mask).activation;
            }
            State::Frames { first, previous, last, fed } => {
                *fed += 1;
                if let Some(seen) = first.as_ref().or(last.as_ref())
                    && seen.dimensions() != img.dimensions()
                {
                    return Err(size_error(seen.dimensions(), img));
                }
                if first.is_none() {
                    *first = Some(img.clone());
                } else {
                    // The last two frames rotate through the two slots without reallocating.
                    std::mem::swap(previous, last);
                    match last {
                        Some(buf) => buf.clone_from(img),
                        None => *last = Some(img.clone()),
                    }
                }
            }
            State::Nothing => {}
        }
        Ok(())
    }

    /// The measure of the slice's frames fed so far (`None`: no frame, or a kind with no
    /// measure).
    pub fn measure(&self) -> Option<Measure> {
        match &self.state {
            State::Motion { mog, largest } => mog.as_ref().map(|_| Measure::Motion(*largest as f64)),
            State::Tracking { tracker, activation, .. } => {
                tracker.as_ref().map(|_| Measure::Tracking(*activation as f64))
            }
            State::Frames { first, previous, last, fed } => {
                let first = first.as_ref()?;
                // One frame in the slice: it is both the first and the last.
                let last_frame = last.as_ref().unwrap_or(first);
                let before_last = previous.as_ref().unwrap_or(first);
                Some(self.of_frames(first, before_last, last_frame, *fed))
            }
            State::Nothing => None,
        }
    }

    fn of_frames(&self, first: &GrayImage, before_last: &GrayImage, last: &GrayImage, fed: u32) -> Measure {
        match self.kind {
            TaskKind::RegionLabeling => Measure::Regions(largest_region(last).map_or(0.0, |r| r.2 as f64)),
            TaskKind::ObjectRecognition => Measure::Recognition(recognition(first, last)),
            TaskKind::DistanceMeasurement => Measure::Distance(self.distance(first, last, fed)),
            TaskKind::PoseEstimation => {
                Measure::Pose(super::register::homography(before_last, last, SEED).map_or(0.0, |r| r.inliers as f64))
            }
            TaskKind::Stabilization => Measure::Stabilization(affine(before_last, last).map_or(0.0, |h| {
                let (w, hgt) = (last.width() as f64 - 1.0, last.height() as f64 - 1.0);
                let corners = [(0.0, 0.0), (w, 0.0), (0.0, hgt), (w, hgt)];
                corners.iter().map(|&p| dist(apply(&h, p), p)).sum::<f64>() / 4.0
            })),
            TaskKind::PathPlanning => Measure::Path(path_length(last)),
            TaskKind::MotionDetection | TaskKind::VideoTracking | TaskKind::EmergencyLanding => {
                unreachable!("these kinds keep their own state")
            }
        }
    }

    /// Paper eq. (1) from the largest region's width in the first and last frames, the
    /// baseline flown between them at `SPEED_M_PER_S`; 0 without parallax or a region.
    fn distance(&self, first: &GrayImage, last: &GrayImage, fed: u32) -> f64 {
        let (Some(a), Some(b)) = (largest_region(first), largest_region(last)) else { return 0.0 };
        // `fed` frames span `fed - 1` frame intervals.
        let baseline = SPEED_M_PER_S * self.frame_interval_s * fed.saturating_sub(1) as f64;
        super::distance::distance(baseline, a.0 as f64, b.0 as f64).unwrap_or(0.0)
    }
}

fn size_error(want: (u32, u32), img: &GrayImage) -> TaskError {
    TaskError::FrameSize { want, got: img.dimensions() }
}

fn dist(a: Point, b: Point) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

/// The largest region of pixels farther than `REGION_CONTRAST` from the frame's median:
/// (width, height, area).
pub fn largest_region(img: &GrayImage) -> Option<(u32, u32, u32)> {
    let mut hist = [0u32; 256];
    for &p in img.as_raw() {
        hist[p as usize] += 1;
    }
    let half = img.as_raw().len() as u32 / 2;
    let mut seen = 0;
    let median = hist
        .iter()
        .position(|&n| {
            seen += n;
            seen > half
        })
        .unwrap_or(0) as i16;
    let binary = GrayImage::from_fn(img.width(), img.height(), |x, y| {
        let p = img.get_pixel(x, y)[0] as i16;
        image::Luma([if (p - median).unsigned_abs() > REGION_CONTRAST as u16 { 255 } else { 0 }])
    });
    let labels = label(&binary);
    labels.largest().map(|r| (r.bbox[2] - r.bbox[0] + 1, r.bbox[3] - r.bbox[1] + 1, r.area))
}

/// The first frame's salient patch matched near the last frame's salient peak.
fn recognition(first: &GrayImage, last: &GrayImage) -> f64 {
    let half = TEMPLATE / 2;
    if first.width() < TEMPLATE || first.height() < TEMPLATE {
        return 0.0;
    }
    let s = most_salient(first);
    let x0 = s.peak.0.saturating_sub(half).min(first.width() - TEMPLATE);
    let y0 = s.peak.1.saturating_sub(half).min(first.height() - TEMPLATE);
    let template = image::imageops::crop_imm(first, x0, y0, TEMPLATE, TEMPLATE).to_image();
    let around = most_salient(last).peak;
    match_template(last, &template, around, SEARCH_RADIUS).map_or(0.0, |(score, _)| score as f64)
}

/// The camera's affine motion between two frames (stabilisation's model), by RANSAC over
/// Harris matches.
fn affine(a: &GrayImage, b: &GrayImage) -> Option<nalgebra::Matrix3<f64>> {
    let (src, dst) = super::register::harris_matches(a, b);
    ransac_affine(&src, &dst, &Ransac { iterations: 500, threshold: 1.5, seed: SEED }).map(|f| f.model)
}

/// The shortest path's length in cells from the bottom centre to the top centre of the
/// frame's occupancy grid; 0 when there is none.
fn path_length(img: &GrayImage) -> f64 {
    let grid = Grid::from_image(img, CELL, 128);
    if grid.width == 0 || grid.height == 0 {
        return 0.0;
    }
    let (from, to) = ((grid.width / 2, grid.height - 1), (grid.width / 2, 0));
    bfs(&grid, from, to).map_or(0.0, |p| p.len() as f64)
}
