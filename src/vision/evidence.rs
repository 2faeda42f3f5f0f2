//! From a task's result to the evidence the spec's sensors read. Each task reports one
//! measure, its kind's (`spec/LANGUAGE.md`, "Task kinds", lists them); a sensor declared
//! `reads TASK(camera) above X` reads its last state (e.g. `yes`) when the measure is above
//! X and its first state otherwise. The thresholds live in the spec, so retuning a detector
//! never means editing code.

use super::dnf::Track;
use super::labeling::Labels;
use super::motion::Detection;
use crate::model::{CameraId, Model, Reads, VarKind};

/// A task's result, reduced to what its sensors read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Measure {
    /// Largest blob area, pixels.
    Motion(f64),
    /// Largest region area, pixels.
    Regions(f64),
    /// Template score in [-1, 1].
    Recognition(f64),
    /// Peak activation.
    Tracking(f64),
    /// Distance, metres.
    Distance(f64),
    /// Inlier count.
    Pose(f64),
    /// Path length, cells.
    Path(f64),
    /// Mean compensated displacement, pixels.
    Stabilization(f64),
}

impl Measure {
    /// The number compared with `above`.
    pub fn value(self) -> f64 {
        match self {
            Measure::Motion(v)
            | Measure::Regions(v)
            | Measure::Recognition(v)
            | Measure::Tracking(v)
            | Measure::Distance(v)
            | Measure::Pose(v)
            | Measure::Path(v)
            | Measure::Stabilization(v) => v,
        }
    }

    /// Motion detection's measure.
    pub fn of_detection(d: &Detection) -> Measure {
        Measure::Motion(d.blobs.first().map_or(0.0, |b| b.area as f64))
    }

    /// Region labeling's measure.
    pub fn of_labels(l: &Labels) -> Measure {
        Measure::Regions(l.largest().map_or(0.0, |r| r.area as f64))
    }

    /// Video tracking's measure.
    pub fn of_track(t: &Track) -> Measure {
        Measure::Tracking(t.activation as f64)
    }
}

/// The evidence `measure` of task `task` (run on `camera`) gives the DBN: `(variable,
/// state)` for every sensor on that task with an `above` threshold.
pub fn evidence(model: &Model, task: &str, camera: Option<CameraId>, measure: Measure) -> Vec<(usize, u16)> {
    match model.tasks.iter().position(|x| x.name == task) {
        Some(t) => evidence_of(model, t, camera, measure).collect(),
        None => Vec::new(),
    }
}

/// `evidence` by task index: a sensor reads the task when it names the task and either
/// names no camera or the one the task ran on.
pub fn evidence_of(
    model: &Model,
    task: usize,
    camera: Option<CameraId>,
    measure: Measure,
) -> impl Iterator<Item = (usize, u16)> + '_ {
    model.dbn.vars.iter().enumerate().filter_map(move |(v, var)| {
        let Some(Reads::Task(rt, rcam)) = var.reads else { return None };
        let same_camera = rcam.is_none() || camera.is_none() || rcam == camera;
        let state = var.state_for(measure.value())?;
        (var.kind == VarKind::Sensor && rt == task && same_camera).then_some((v, state))
    })
}
