//! The closed loop: camera frames -> the scheduled tasks -> evidence -> decision ->
//! placement -> the next slice's tasks.
//!
//! Slice `t` runs exactly the tasks of the scenario decided at slice `t - 1`, each where
//! that decision placed it (slice 0: the decision on an empty slice 0, what the network
//! expects before anything is seen). Each task is fed its camera's frames of the slice,
//! its kind's measure becomes its sensors' states through the spec's `above`
//! (`vision::evidence`), the sensors of tasks that did not run stay unobserved, the
//! non-vision sources (health monitor, camera link, MCDM external factors) come from the
//! caller, and the engine filters, decides and places.
//!
//! The HW placement has no accelerator here: a task placed in fabric runs the same SW code,
//! and reports the fabric latency the spec declares beside the time it took. Time comes
//! from a `Clock` the caller passes, so a test can fly deterministically.

pub mod frames;
pub mod render;
pub mod timeline;
pub mod video;

use crate::engine::{Engine, EngineError, Step};
use crate::model::num::to_f64;
use crate::model::placement::{Site, lpt_makespan};
use crate::model::{CameraId, Model, Q, TaskKind};
use crate::vision::GrayImage;
use crate::vision::evidence::{Measure, evidence_of};
use crate::vision::tasks::{Runner, TaskError};
use std::time::Duration;

/// Where the loop reads the time: measured wall time per task and per decision.
pub trait Clock {
    /// Time since an arbitrary origin.
    fn now(&mut self) -> Duration;
}

/// The machine's monotonic clock.
pub struct WallClock(std::time::Instant);

impl Default for WallClock {
    fn default() -> WallClock {
        WallClock(std::time::Instant::now())
    }
}

impl Clock for WallClock {
    fn now(&mut self) -> Duration {
        self.0.elapsed()
    }
}

/// A clock that advances by `step` at every reading: deterministic timings for tests.
pub struct TickClock {
    /// The current reading.
    pub now: Duration,
    /// The advance per reading.
    pub step: Duration,
}

impl Clock for TickClock {
    fn now(&mut self) -> Duration {
        self.now += self.step;
        self.now
    }
}

/// Why a camera gave no frames for a slice (its tasks' sensors stay unobserved).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FrameProblem {
    /// Frames of the slice are absent.
    Missing {
        /// The first absent frame's index in the camera's sequence.
        first: u64,
        /// How many of the slice's frames are absent.
        count: u32,
    },
    /// A frame could not be read or decoded (a truncated file, another format).
    Unreadable(String),
    /// A frame's size differs from the frames its task has seen.
    Task(TaskError),
}

impl std::fmt::Display for FrameProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameProblem::Missing { first, count: 1 } => write!(f, "frame {first} is missing"),
            FrameProblem::Missing { first, count } => {
                write!(f, "{count} frames from {first} are missing")
            }
            FrameProblem::Unreadable(why) => write!(f, "{why}"),
            FrameProblem::Task(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for FrameProblem {}

/// Where the loop gets a slice's frames.
pub trait Frames {
    /// Calls `each` on camera `camera`'s frames `first .. first + count` in order, one at a
    /// time; an absent or unreadable frame ends the walk with the problem.
    fn frames(
        &mut self,
        camera: CameraId,
        first: u64,
        count: u32,
        each: &mut dyn FnMut(&GrayImage) -> Result<(), TaskError>,
    ) -> Result<(), FrameProblem>;
}

/// A task the slice runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Scheduled {
    /// Index into `Model::tasks`.
    pub task: usize,
    /// The camera it reads (`None`: it reads none, or the first).
    pub camera: Option<CameraId>,
    /// Where the decision placed it.
    pub site: Site,
}

/// What one task did in a slice.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskReport {
    /// What ran.
    pub run: Scheduled,
    /// Its measure (`None`: it has no kind with a measure, or its frames failed).
    pub measure: Option<Measure>,
    /// The evidence it gave: (DBN variable, state).
    pub evidence: Vec<(usize, u16)>,
    /// Measured wall time over the slice's frames.
    pub wall: Duration,
    /// The latency the spec declares where it ran (ms), if it declares one.
    pub declared_ms: Option<f64>,
    /// Why it gave no measure, when its camera's frames failed.
    pub problem: Option<FrameProblem>,
}

/// One slice of the loop, beside the engine's `Step`.
#[derive(Clone, Debug, PartialEq)]
pub struct SliceReport {
    /// Slice index.
    pub t: u64,
    /// The scenario flown in this slice (a decision state), whose tasks ran.
    pub flown: Option<u16>,
    /// Its tasks, in `run` order.
    pub tasks: Vec<TaskReport>,
    /// Measured wall time of filtering, deciding and placing.
    pub decision_wall: Duration,
    /// The slice's measured latency (ms): the SW tasks' measured times on the platform's
    /// cores (longest first), or the HW tasks' declared latencies if longer, plus the
    /// decision core's declared latency.
    pub measured_ms: f64,
    /// Whether `measured_ms` exceeds the platform's deadline.
    pub overrun: bool,
}

/// Why the loop cannot fly.
#[derive(Clone, Debug, PartialEq)]
pub enum FlyError {
    /// The engine cannot be built.
    Engine(EngineError),
    /// The network has no decision variable.
    NoDecision,
    /// The evidence has the wrong shape (a caller bug).
    Step(crate::compiled::filter::StepError),
}

impl std::fmt::Display for FlyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FlyError::Engine(e) => e.fmt(f),
            FlyError::NoDecision => write!(f, "the network has no decision variable"),
            FlyError::Step(e) => write!(f, "slice rejected: {e}"),
        }
    }
}

impl std::error::Error for FlyError {}

/// The loop over one mission.
pub struct Flight<'m> {
    model: &'m Model,
    engine: Engine,
    /// The slice index of the next slice.
    t: u64,
    /// The scenario flown in the next slice and its tasks.
    flown: Option<u16>,
    schedule: Vec<Scheduled>,
    /// One runner per scheduled (task, camera), kept while the task keeps running.
    runners: Vec<(usize, Option<CameraId>, Runner)>,
    /// Per DBN variable: whether a task's measure gives it (the loop's, not the caller's).
    from_vision: Vec<bool>,
    evidence: Vec<Option<u16>>,
}

impl<'m> Flight<'m> {
    /// Builds the engine and decides slice 0's tasks.
    pub fn new(model: &'m Model) -> Result<Flight<'m>, FlyError> {
        Flight::with_engine(model, Engine::new(model).map_err(FlyError::Engine)?)
    }

    /// As `new`, flying `engine` (built from `model`'s bundle, e.g. the file `onboard` read).
    pub fn with_engine(model: &'m Model, mut engine: Engine) -> Result<Flight<'m>, FlyError> {
        engine.decision_var().ok_or(FlyError::NoDecision)?;
        let n = model.dbn.vars.len();
        // Slice 0 flies what the engine decides with nothing observed; then it starts over.
        let none = vec![None; n];
        let mcdm_none = vec![None; model.mcdm.as_ref().map_or(0, |m| m.vars.len())];
        engine.advance(&none, &mcdm_none).map_err(FlyError::Step)?;
        let first = engine.last();
        let (flown, schedule) = (first.decision(), schedule(model, &first));
        engine.reset();
        let from_vision = (0..n).map(|v| model.from_vision(v)).collect();
        Ok(Flight { model, engine, t: 0, flown, schedule, runners: Vec::new(), from_vision, evidence: none })
    }

    /// The tasks the next slice runs.
    pub fn schedule(&self) -> &[Scheduled] {
        &self.schedule
    }

    /// The scenario the next slice flies.
    pub fn flown(&self) -> Option<u16> {
        self.flown
    }

    /// Flies decision state `scenario` in the next slice whatever the last decision, placed
    /// as the bundle places it with the external factors unobserved: a ground station's
    /// command, and how a benchmark times one scenario's slice.
    pub fn force(&mut self, scenario: u16) {
        let mission = self.engine.mission();
        let config = self.engine.config();
        let best = mission.scenarios.and_then(|s| s.placement).and_then(|p| p.best(config, scenario, 0));
        let sites = match (self.engine.decider(), best) {
            (Some(dec), Some(k)) => dec.alternatives(scenario).get(k).map(|a| a.sites.clone()),
            _ => None,
        };
        self.flown = Some(scenario);
        self.schedule = schedule_for(self.model, scenario, sites.as_deref());
    }

    /// Whether DBN variable `v` is computed from the frames (a sensor on a task), so a
    /// caller's source evidence must not give it.
    pub fn from_vision(&self, v: usize) -> bool {
        self.from_vision[v]
    }

    /// The engine (marginals, the bundle, the decider).
    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    /// The last slice's outcome: what `run` reports of it.
    pub fn last(&self) -> Step<'_> {
        self.engine.last()
    }

    /// The camera a run reads: its own, or the first declared; none for a task whose kind
    /// reads no frames.
    fn camera_of(&self, run: &Scheduled) -> Option<CameraId> {
        match self.model.tasks[run.task].kind {
            None | Some(TaskKind::EmergencyLanding) => None,
            Some(_) => run.camera.or((!self.model.cameras.is_empty()).then_some(CameraId(0))),
        }
    }

    /// Flies one slice: runs the scheduled tasks on `frames`, takes `sources` (per DBN
    /// variable; variables computed from the frames are ignored) and `mcdm` (per MCDM
    /// variable), filters, decides and places; the decision schedules the next slice, and
    /// `last` shows it.
    pub fn slice(
        &mut self,
        frames: &mut dyn Frames,
        sources: &[Option<u16>],
        mcdm: &[Option<u16>],
        clock: &mut dyn Clock,
    ) -> Result<SliceReport, FlyError> {
        let model = self.model;
        let t = self.t;
        let schedule = self.schedule.clone();
        self.keep_runners(&schedule);
        for (v, e) in self.evidence.iter_mut().enumerate() {
            *e = if self.from_vision[v] { None } else { sources.get(v).copied().flatten() };
        }
        let mut reports: Vec<TaskReport> = schedule
            .iter()
            .map(|s| TaskReport {
                run: *s,
                measure: None,
                evidence: Vec::new(),
                wall: Duration::ZERO,
                declared_ms: model.tasks[s.task]
                    .implementation(s.site)
                    .and_then(|i| i.latency_ms.as_ref())
                    .map(|l| to_f64(&l.value)),
                problem: None,
            })
            .collect();
        self.run_on_frames(frames, clock, &schedule, &mut reports);
        self.measure(clock, &schedule, &mut reports);
        let start = clock.now();
        self.engine.advance(&self.evidence, mcdm).map_err(FlyError::Step)?;
        let decision_wall = clock.now().saturating_sub(start);
        let measured_ms = slice_latency(model, &reports);
        let report = SliceReport {
            t,
            flown: self.flown,
            tasks: reports,
            decision_wall,
            measured_ms,
            overrun: measured_ms > to_f64(&model.platform.deadline_ms),
        };
        let step = self.engine.last();
        self.flown = step.decision();
        self.schedule = self::schedule(model, &step);
        self.t += 1;
        Ok(report)
    }

    /// Keeps the runners of tasks that run again (a task that stopped starts afresh) and
    /// starts those of tasks new to `schedule`.
    fn keep_runners(&mut self, schedule: &[Scheduled]) {
        let model = self.model;
        // Keep the runners of tasks that run again; a task that stopped starts afresh.
        self.runners.retain(|(task, cam, _)| schedule.iter().any(|s| s.task == *task && s.camera == *cam));
        for s in schedule {
            if !self.runners.iter().any(|(task, cam, _)| *task == s.task && *cam == s.camera)
                && let Some(kind) = model.tasks[s.task].kind
            {
                let interval = self.camera_of(s).map_or(0.0, |c| 1.0 / to_f64(&model.cameras[c.0].rate_hz));
                self.runners.push((s.task, s.camera, Runner::new(kind, interval)));
            }
        }
    }

    /// Reads each camera's frames once and feeds them to every task on it; a camera whose
    /// frames fail marks its tasks' reports, and their runners start afresh.
    fn run_on_frames(
        &mut self,
        frames: &mut dyn Frames,
        clock: &mut dyn Clock,
        schedule: &[Scheduled],
        reports: &mut [TaskReport],
    ) {
        let (model, t) = (self.model, self.t);
        let mut cameras: Vec<CameraId> = schedule.iter().filter_map(|s| self.camera_of(s)).collect();
        cameras.sort();
        cameras.dedup();
        for r in &mut self.runners {
            r.2.begin_slice();
        }
        for cam in cameras {
            let n = model.cameras[cam.0].frames_per_slice;
            let on_cam: Vec<usize> =
                (0..schedule.len()).filter(|&k| self.camera_of(&schedule[k]) == Some(cam)).collect();
            let runners = &mut self.runners;
            let mut feed = |img: &GrayImage| -> Result<(), TaskError> {
                for &k in &on_cam {
                    let s = schedule[k];
                    if let Some((_, _, runner)) = runners.iter_mut().find(|r| r.0 == s.task && r.1 == s.camera) {
                        let start = clock.now();
                        runner.frame(img)?;
                        reports[k].wall += clock.now().saturating_sub(start);
                    }
                }
                Ok(())
            };
            if let Err(problem) = frames.frames(cam, t * n as u64, n, &mut feed) {
                for &k in &on_cam {
                    reports[k].problem = Some(problem.clone());
                }
                // A partial slice leaves the models half-updated: those tasks start afresh.
                let failed: Vec<Scheduled> = on_cam.iter().map(|&k| schedule[k]).collect();
                self.runners.retain(|r| !failed.iter().any(|s| s.task == r.0 && s.camera == r.1));
            }
        }
    }

    /// Each task's measure of the slice, and the evidence it gives.
    fn measure(&mut self, clock: &mut dyn Clock, schedule: &[Scheduled], reports: &mut [TaskReport]) {
        let model = self.model;
        for (k, s) in schedule.iter().enumerate() {
            if reports[k].problem.is_some() {
                continue;
            }
            let Some((_, _, runner)) = self.runners.iter().find(|r| r.0 == s.task && r.1 == s.camera) else { continue };
            let start = clock.now();
            let measure = runner.measure();
            reports[k].wall += clock.now().saturating_sub(start);
            if let Some(m) = measure {
                reports[k].evidence = evidence_of(model, s.task, s.camera, m).collect();
                for &(v, state) in &reports[k].evidence {
                    self.evidence[v] = Some(state);
                }
            }
            reports[k].measure = measure;
        }
    }
}

/// The tasks a step's decision runs next, where it placed them.
fn schedule(model: &Model, step: &Step<'_>) -> Vec<Scheduled> {
    match step.decision() {
        Some(state) => schedule_for(model, state, step.placement().map(|a| a.sites.as_slice())),
        None => Vec::new(),
    }
}

/// The tasks of decision state `state`, at `sites` (in `run` order).
fn schedule_for(model: &Model, state: u16, sites: Option<&[Site]>) -> Vec<Scheduled> {
    let Some(d) = model.dbn.decision() else { return Vec::new() };
    let id = &model.dbn.vars[d].states[state as usize];
    let Some(scenario) = model.scenarios.iter().find(|s| &s.id == id) else { return Vec::new() };
    scenario
        .runs
        .iter()
        .enumerate()
        .map(|(k, r)| Scheduled {
            task: r.task,
            camera: r.camera,
            // Without a placement (no feasible one), a task runs where it can: SW first.
            site: sites.and_then(|s| s.get(k).copied()).unwrap_or(if model.tasks[r.task].sw.is_some() {
                Site::Sw
            } else {
                Site::Hw
            }),
        })
        .collect()
}

/// The slice's latency from measured SW times: the SW tasks on the platform's cores,
/// longest first (`model::placement::lpt_makespan`, the schedule placement assumes), or the
/// declared latency of the HW tasks if longer, plus the decision core's declared latency.
fn slice_latency(model: &Model, reports: &[TaskReport]) -> f64 {
    let micros = |d: Duration| Q::from_integer((d.as_micros() as u64).into());
    let sw: Vec<Q> = reports.iter().filter(|r| r.run.site == Site::Sw).map(|r| micros(r.wall)).collect();
    let sw_ms = to_f64(&lpt_makespan(&sw, model.platform.cpu_cores)) / 1000.0;
    let hw_ms = reports.iter().filter(|r| r.run.site == Site::Hw).filter_map(|r| r.declared_ms).fold(0.0, f64::max);
    let core_ms = model.decision_core.latency_ms.as_ref().map_or(0.0, |l| to_f64(&l.value));
    sw_ms.max(hw_ms) + core_ms
}
