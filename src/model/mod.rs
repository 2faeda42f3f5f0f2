//! The validated model: names resolved, numbers exact, units normalised.
//!
//! `lower` builds it from the syntax tree and reports every error it finds. Spans live in
//! a side table (`SpanTable`), so two specs that mean the same compare equal.

pub mod acyclic;
pub mod expand;
mod lower;
mod lower_fabric;
pub mod lower_net;
mod lower_telemetry;
pub use lower::FIELDS;
pub use lower_net::{MAX_CPT_ENTRIES, patterns};
pub mod num;
pub mod placement;
pub mod raise;
pub mod regions;
pub mod telemetry;

pub use lower::{Lowered, LoweredNetworks, Networks, is_network_file, lower, lower_networks};
pub use num::Q;

use crate::spec::Span;
use std::collections::BTreeMap;

/// A whole mission.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// The `mission` header.
    pub mission: Mission,
    /// The device.
    pub platform: Platform,
    /// The decision core's own fabric use and latency.
    pub decision_core: Implementation,
    /// Where those figures come from.
    pub decision_core_source: CoreSource,
    /// Health-management signals sensors may read.
    pub signals: Vec<Signal>,
    /// The cameras the vision tasks read: the spec's `camera` items, or with none the
    /// paper's pair (`Camera::paper_pair`).
    pub cameras: Vec<Camera>,
    /// The vision and flight tasks.
    pub tasks: Vec<Task>,
    /// The mission scenarios; exactly one is the emergency.
    pub scenarios: Vec<Scenario>,
    /// The DBN.
    pub dbn: Network,
    /// The placement network, if the spec has one.
    pub mcdm: Option<Network>,
    /// What the autopilot's telemetry sets onboard (`telemetry { .. }`).
    pub telemetry: telemetry::Telemetry,
}

/// Where the decision core's reservation comes from.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum CoreSource {
    /// The spec's `decision_core` block (figures written by hand, e.g. the paper's).
    #[default]
    Spec,
    /// The synthesis report of the generated core (`sortie fpga --synth`) at this path.
    Synthesis(String),
}

impl std::fmt::Display for CoreSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CoreSource::Spec => write!(f, "the spec's `decision_core` figures"),
            CoreSource::Synthesis(path) => write!(f, "the synthesis report {path}"),
        }
    }
}

/// What synthesis says the generated decision core uses (`fpga::synth::Report` reads
/// it from a report file): the figures `check --core-report` reserves in place of the
/// spec's `decision_core` block.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CoreSynthesis {
    /// LUTs, flip-flops, DSP48E1 slices and 18 Kb block RAMs.
    pub lut: u64,
    /// Flip-flops.
    pub ff: u64,
    /// DSP48E1 slices.
    pub dsp: u64,
    /// 18 Kb block RAMs.
    pub bram18: u64,
    /// Cycles a slice.
    pub cycles: u64,
}

impl Model {
    /// Whether DBN variable `v` is a sensor the vision pipeline computes: it reads a task
    /// whose kind has a measure. A sensor on a task without a kind has its measure, hence
    /// its state, from outside (`fly --sources`, a timeline's `observe`).
    pub fn from_vision(&self, v: usize) -> bool {
        let var = &self.dbn.vars[v];
        match var.reads {
            Some(Reads::Task(t, _)) if var.kind == VarKind::Sensor => {
                self.tasks[t].kind.and_then(TaskKind::measure).is_some()
            }
            _ => false,
        }
    }

    /// Whether some scenario waits (`Hold::holds`): the decision carries state.
    pub fn holds_anything(&self) -> bool {
        self.dbn.decision().is_some_and(|d| (0..self.dbn.vars[d].states.len()).any(|s| self.hold_of(s).holds()))
    }

    /// What scenario `state` (a state of the decision variable) needs to replace the held
    /// one: its own `hysteresis`/`dwell`, else the network's. The emergency scenario needs
    /// nothing: it is never delayed.
    pub fn hold_of(&self, state: usize) -> Hold {
        let Some(d) = self.dbn.decision() else { return Hold::default() };
        let name = self.dbn.vars[d].states.get(state);
        match self.scenarios.iter().find(|s| Some(&s.id) == name) {
            Some(s) if s.emergency => Hold::default(),
            Some(s) => s.hold.or(&self.dbn.hold),
            None => self.dbn.hold.clone(),
        }
    }

    /// What `r` names, as the spec writes a `reads`: `motion_detection(front)`, `health_monitor`.
    pub fn reads_name(&self, r: &Reads) -> String {
        match r {
            Reads::Task(t, Some(c)) => format!("{}({})", self.tasks[*t].name, self.cameras[c.0].name),
            Reads::Task(t, None) => self.tasks[*t].name.clone(),
            Reads::Signal(s) => self.signals[*s].name.clone(),
        }
    }

    /// Reserves what the generated core uses, from its synthesis report at `path`: its
    /// LUT, FF, DSP and BRAM counts, and its cycles a slice at the platform's clock as
    /// the latency. The spec's `energy` figure, if any, stays.
    pub fn reserve_synthesized(&mut self, r: &CoreSynthesis, path: &str) {
        let count = |x: u64| Some(Figure { value: Amount::Count(Q::from_integer(x.into())), assumed: false });
        self.decision_core.fabric =
            Resources { lut: count(r.lut), ff: count(r.ff), dsp: count(r.dsp), bram18: count(r.bram18) };
        let ms = Q::from_integer(r.cycles.into()) * Q::from_integer(1000.into()) / &self.platform.clock_hz;
        self.decision_core.latency_ms = Some(Figure { value: ms, assumed: false });
        self.decision_core_source = CoreSource::Synthesis(path.to_string());
    }
}

/// The `mission` header.
#[derive(Clone, Debug, PartialEq)]
pub struct Mission {
    /// Its name.
    pub name: String,
    /// Slice length in milliseconds.
    pub slice_ms: Q,
    /// Bounded-check horizon in slices.
    pub horizon: u32,
    /// Allowed deviation of a CPT row sum from 1 (exact when absent).
    pub tolerance: Option<Q>,
    /// Largest interface joint (in states) the engine will carry.
    pub interface_limit: Option<u64>,
}

impl Mission {
    /// The interface limit when the mission does not set `interface_limit`: 2^16 joint
    /// states (a 512 KiB belief, and slice circuits that stay in the low millions of nodes).
    pub const DEFAULT_INTERFACE_LIMIT: u64 = 1 << 16;

    /// The interface limit in force.
    pub fn interface_limit(&self) -> u64 {
        self.interface_limit.unwrap_or(Mission::DEFAULT_INTERFACE_LIMIT)
    }
}

/// The device and its real capacities.
#[derive(Clone, Debug, PartialEq)]
pub struct Platform {
    /// Its name.
    pub name: String,
    /// Capacities.
    pub capacity: Resources<u64>,
    /// ARM cores available to SW tasks.
    pub cpu_cores: u32,
    /// Fabric clock in Hz.
    pub clock_hz: Q,
    /// Per-slice deadline in milliseconds.
    pub deadline_ms: Q,
    /// The configuration port's bandwidth (PCAP), bytes per second: how fast a region
    /// loads a partial bitstream. Required when the spec declares a region.
    pub config_port_bps: Option<Q>,
    /// The reconfigurable regions, in declared order.
    pub regions: Vec<Region>,
}

/// A reconfigurable region: fabric reserved in every placement that holds one task's
/// partial bitstream at a time (`region NAME { .. }`).
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// Its name.
    pub name: String,
    /// Its description.
    pub title: Option<String>,
    /// Its fabric, as written (counts or shares of the device).
    pub fabric: Resources<Option<Figure<Amount>>>,
}

/// Fabric resources.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Resources<T> {
    /// Look-up tables.
    pub lut: T,
    /// Flip-flops.
    pub ff: T,
    /// DSP48E1 slices.
    pub dsp: T,
    /// 18 Kb block RAMs.
    pub bram18: T,
}

/// A figure as written, with whether it is measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure<T> {
    /// The value in the model's unit.
    pub value: T,
    /// Marked `assumed` in the spec.
    pub assumed: bool,
}

/// A fabric amount: an absolute count or a share of the device.
#[derive(Clone, Debug, PartialEq)]
pub enum Amount {
    /// An absolute count.
    Count(Q),
    /// A percentage of the platform's capacity.
    Percent(Q),
}

impl Amount {
    /// The whole units this amount takes of a device with `capacity`: a percentage is
    /// resolved exactly, then rounded up (28% of 280 BRAM18 is 78.4, so 79 blocks: a
    /// fraction of a LUT or a block RAM cannot be placed).
    pub fn resolve(&self, capacity: u64) -> Q {
        match self {
            Amount::Count(q) => q.ceil(),
            Amount::Percent(p) => (p * Q::from_integer(capacity.into()) / Q::from_integer(100.into())).ceil(),
        }
    }
}

/// An implementation's figures (a task's `sw` or `hw`, or the decision core).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Implementation {
    /// Latency per slice, in milliseconds.
    pub latency_ms: Option<Figure<Q>>,
    /// Fabric use (HW only).
    pub fabric: Resources<Option<Figure<Amount>>>,
    /// Energy per run, in millijoules.
    pub energy_mj: Option<Figure<Q>>,
    /// The reconfigurable region it loads into (index into `Platform::regions`); `None`:
    /// static fabric, always there.
    pub region: Option<usize>,
    /// Its partial bitstream's size in bytes (with a region).
    pub bitstream_bytes: Option<Figure<Q>>,
    /// The energy one load of that bitstream takes, in millijoules (with a region).
    pub load_energy_mj: Option<Figure<Q>>,
}

/// A health-management signal.
#[derive(Clone, Debug, PartialEq)]
pub struct Signal {
    /// Its name.
    pub name: String,
    /// Its description.
    pub title: Option<String>,
}

/// A task with its SW and HW figures.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    /// Its name.
    pub name: String,
    /// Its description.
    pub title: Option<String>,
    /// What it computes (`kind`); `None`: nothing the vision pipeline runs.
    pub kind: Option<TaskKind>,
    /// How often it takes a new input (ms), when faster than once a slice: a task that
    /// processes every camera frame must finish one within the frame interval.
    pub period_ms: Option<Figure<Q>>,
    /// On the ARM cores.
    pub sw: Option<Implementation>,
    /// In fabric.
    pub hw: Option<Implementation>,
}

/// A camera the vision tasks read.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Its name, as `run TASK(name)` and `reads TASK(name)` write it.
    pub name: String,
    /// Its description.
    pub title: Option<String>,
    /// Frames per second.
    pub rate_hz: Q,
    /// Frames per slice: the rate times the slice length, a whole number (lowering
    /// refuses a rate that does not give one).
    pub frames_per_slice: u32,
}

impl Camera {
    /// The rate of a camera a spec does not declare: 20 frames/s, the paper's motion
    /// detection period of 50 ms.
    pub const DEFAULT_RATE_HZ: u32 = 20;

    /// The cameras of a spec with no `camera` item: the paper's `front` (aerial targets)
    /// and `bottom` (ground targets and pose), at 20 frames/s when that gives a whole
    /// number of frames per slice of `slice_ms` (any multiple of 50 ms), else at one frame
    /// per slice.
    pub fn paper_pair(slice_ms: &Q) -> Vec<Camera> {
        let twenty = Q::from_integer(Camera::DEFAULT_RATE_HZ.into());
        let (rate_hz, frames) = match frames_per_slice(&twenty, slice_ms) {
            Some(n) => (twenty, n),
            None => (Q::from_integer(1000.into()) / slice_ms, 1),
        };
        ["front", "bottom"]
            .into_iter()
            .map(|name| Camera { name: name.into(), title: None, rate_hz: rate_hz.clone(), frames_per_slice: frames })
            .collect()
    }
}

/// Frames of a camera at `rate_hz` in a slice of `slice_ms`, when a whole number from 1 to
/// `MAX_FRAMES_PER_SLICE`.
pub fn frames_per_slice(rate_hz: &Q, slice_ms: &Q) -> Option<u32> {
    let n = rate_hz * slice_ms / Q::from_integer(1000.into());
    if !n.is_integer() {
        return None;
    }
    let n = num_traits::ToPrimitive::to_u32(&n.to_integer())?;
    (1..=MAX_FRAMES_PER_SLICE).contains(&n).then_some(n)
}

/// Most frames a camera may deliver per slice (an hour of 720x480 video at 30 frames/s
/// in one slice would be 10^5 frames: a slice that long is a spec error, not a camera).
pub const MAX_FRAMES_PER_SLICE: u32 = 10_000;

/// A camera, by its index in `Model::cameras`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CameraId(pub usize);

/// What a task computes, and so the measure a sensor reading it compares with `above`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum TaskKind {
    /// Mixture-of-Gaussians background subtraction on every frame.
    MotionDetection,
    /// Thresholding and 8-connected labeling of the slice's last frame.
    RegionLabeling,
    /// Bottom-up saliency and template matching at the salient region.
    ObjectRecognition,
    /// Motion detection feeding a dynamic neural field, every frame.
    VideoTracking,
    /// Paper eq. (1) from the largest region's extent in two frames.
    DistanceMeasurement,
    /// Corners, descriptors and a RANSAC homography between two frames.
    PoseEstimation,
    /// The same homography, applied to compensate the camera's motion.
    Stabilization,
    /// Breadth-first search on the occupancy grid of a frame.
    PathPlanning,
    /// The landing itself: no vision, no measure.
    EmergencyLanding,
}

impl TaskKind {
    /// Every kind, in the order LANGUAGE.md lists them.
    pub const ALL: [TaskKind; 9] = [
        TaskKind::MotionDetection,
        TaskKind::RegionLabeling,
        TaskKind::ObjectRecognition,
        TaskKind::VideoTracking,
        TaskKind::DistanceMeasurement,
        TaskKind::PoseEstimation,
        TaskKind::Stabilization,
        TaskKind::PathPlanning,
        TaskKind::EmergencyLanding,
    ];

    /// The spec's word for it.
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::MotionDetection => "motion_detection",
            TaskKind::RegionLabeling => "region_labeling",
            TaskKind::ObjectRecognition => "object_recognition",
            TaskKind::VideoTracking => "video_tracking",
            TaskKind::DistanceMeasurement => "distance_measurement",
            TaskKind::PoseEstimation => "pose_estimation",
            TaskKind::Stabilization => "stabilization",
            TaskKind::PathPlanning => "path_planning",
            TaskKind::EmergencyLanding => "emergency_landing",
        }
    }

    /// The kind a word names.
    pub fn from_name(word: &str) -> Option<TaskKind> {
        TaskKind::ALL.into_iter().find(|k| k.name() == word)
    }

    /// The measure its sensors read, in words (`None`: it has none, so nothing can read it).
    pub fn measure(self) -> Option<&'static str> {
        match self {
            TaskKind::MotionDetection => Some("the largest blob's area over the slice's frames, in pixels"),
            TaskKind::RegionLabeling => Some("the largest region's area in the slice's last frame, in pixels"),
            TaskKind::ObjectRecognition => Some("the template's normalised cross-correlation at the salient region"),
            TaskKind::VideoTracking => Some("the field's peak activation at the slice's last frame"),
            TaskKind::DistanceMeasurement => Some("the distance to the largest region, in metres"),
            TaskKind::PoseEstimation => Some("the homography's inlier count between the slice's last two frames"),
            TaskKind::Stabilization => {
                Some("the camera's motion between the last two frames at the frame's corners, in pixels")
            }
            TaskKind::PathPlanning => Some("the shortest path's length in cells (0 when there is none)"),
            TaskKind::EmergencyLanding => None,
        }
    }
}

/// A task run by a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskRun {
    /// Index into `Model::tasks`.
    pub task: usize,
    /// Its camera.
    pub camera: Option<CameraId>,
    /// The site the scenario's `pin` holds it to; `None`: any it has.
    pub pin: Option<placement::Site>,
}

/// A mission scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Its id, also a state of the DBN's decision variable.
    pub id: String,
    /// Its description.
    pub title: Option<String>,
    /// The tasks run in the next slice.
    pub runs: Vec<TaskRun>,
    /// 1 = most urgent; ties in the posterior go to the smaller number.
    pub priority: u32,
    /// The emergency landing.
    pub emergency: bool,
    /// Its own `hysteresis` and `dwell`, over the network's.
    pub hold: Hold,
    /// What it asks the autopilot when entered (`command ..`); `None` when not written.
    pub command: Option<telemetry::Command>,
}

/// What a scenario needs to replace the held one (`hysteresis P`, `dwell N`): declared in
/// the `network` block for every scenario, or in a scenario for itself.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Hold {
    /// The lead its posterior needs over the held scenario's, in [0, 1].
    pub margin: Option<Q>,
    /// The slices in a row it must have that lead, at least 1.
    pub dwell: Option<u32>,
}

impl Hold {
    /// `self`, with `base`'s values where `self` declares none.
    pub fn or(&self, base: &Hold) -> Hold {
        Hold { margin: self.margin.clone().or(base.margin.clone()), dwell: self.dwell.or(base.dwell) }
    }

    /// Whether it holds anything back (a positive margin or a dwell above one slice).
    pub fn holds(&self) -> bool {
        self.margin.as_ref().is_some_and(num_traits::Signed::is_positive) || self.dwell.is_some_and(|d| d > 1)
    }
}

/// Which network a variable belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum NetId {
    /// The DBN.
    Dbn,
    /// The MCDM network.
    Mcdm,
}

/// A variable's role.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarKind {
    /// Hidden world or health state.
    Chance,
    /// Observed output of a task or HM signal.
    Sensor,
    /// Observed data source (imaging sensor, HM).
    Source,
    /// The DBN's scenario node, or the MCDM's placement decision.
    Decision,
    /// The MCDM's input: the DBN's decision variable.
    Input,
    /// An observed MCDM external factor.
    External,
    /// A hidden MCDM sub-criterion.
    Subcriterion,
    /// An MCDM criterion with weight and utilities.
    Criterion,
}

impl VarKind {
    /// The keyword.
    pub fn keyword(self) -> &'static str {
        match self {
            VarKind::Chance => "chance",
            VarKind::Sensor => "sensor",
            VarKind::Source => "source",
            VarKind::Decision => "decision",
            VarKind::Input => "input",
            VarKind::External => "external",
            VarKind::Subcriterion => "subcriterion",
            VarKind::Criterion => "criterion",
        }
    }

    /// Whether evidence can be given for it.
    pub fn is_observable(self) -> bool {
        matches!(self, VarKind::Sensor | VarKind::Source | VarKind::External)
    }
}

/// What a sensor or external factor reads.
#[derive(Clone, Debug, PartialEq)]
pub enum Reads {
    /// A task's output, with its camera.
    Task(usize, Option<CameraId>),
    /// An HM signal.
    Signal(usize),
}

/// A discrete variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Var {
    /// Its name.
    pub name: String,
    /// Its role.
    pub kind: VarKind,
    /// Its states in order.
    pub states: Vec<String>,
    /// What it reads.
    pub reads: Option<Reads>,
    /// A criterion's weight.
    pub weight: Option<Q>,
    /// A criterion's utility per state (empty for other kinds).
    pub utility: Vec<Q>,
    /// A sensor on a task: it reads its last state when the task's measure is above this
    /// value, its first state otherwise (`reads TASK(camera) above X`).
    pub above: Option<Q>,
    /// An MCDM criterion or subcriterion whose state is computed from the placement's
    /// figures (`from FIGURE {...}`) rather than drawn from a CPT.
    pub derived: Option<Derived>,
    /// Its title and attributes: what other tools know it by.
    pub meta: VarMeta,
}

impl Var {
    /// A sensor's state for its task's `measure`: its last state when the measure is above
    /// its `above` threshold, its first otherwise; `None` without a threshold.
    pub fn state_for(&self, measure: f64) -> Option<u16> {
        let above = num::to_f64(self.above.as_ref()?);
        Some(if measure > above { self.states.len().saturating_sub(1) as u16 } else { 0 })
    }
}

/// What a variable is called outside the spec: a display title and other tools'
/// attributes (`id` among them: the name it has in the file it was imported from).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct VarMeta {
    /// The display name (`chance NAME "title" {...}`; GeNIe's `<name>`).
    pub title: Option<String>,
    /// `(state, key, value)` in written order; `state` is `None` for the variable's own.
    pub attributes: Vec<(Option<usize>, String, String)>,
}

/// The attribute that records a name's spelling in the file it was imported from, where
/// the spec could not hold it as written.
pub const ID_ATTRIBUTE: &str = "id";

impl VarMeta {
    /// The value of the variable's (`state` = `None`) or a state's attribute `key`.
    pub fn get(&self, state: Option<usize>, key: &str) -> Option<&str> {
        self.attributes.iter().find(|(s, k, _)| *s == state && k == key).map(|(_, _, v)| v.as_str())
    }
}

impl Var {
    /// The variable's name in the file it came from (its `id` attribute), else its name.
    pub fn file_name(&self) -> &str {
        self.meta.get(None, ID_ATTRIBUTE).unwrap_or(&self.name)
    }

    /// State `k`'s name in the file it came from, else its name.
    pub fn file_state(&self, k: usize) -> &str {
        self.meta.get(Some(k), ID_ATTRIBUTE).unwrap_or(&self.states[k])
    }

    /// The state called `name` in the spec or in the file it came from.
    pub fn state_named(&self, name: &str) -> Option<usize> {
        (0..self.states.len()).find(|&k| self.states[k] == name || self.file_state(k) == name)
    }
}

/// A placement figure an MCDM variable can be derived from (LANGUAGE.md defines each).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FigureKind {
    /// The slice latency (ms).
    Latency,
    /// The scenario's all-SW slice latency over this placement's.
    Speedup,
    /// The largest share of a fabric resource the tasks take of what the decision core leaves.
    Area,
    /// The tasks' energy per slice (mJ).
    Energy,
    /// Speed-up gained per share of fabric: (speedup - 1) / area, 0 without fabric.
    Efficiency,
    /// How many times over the slowest task keeps up with its input: the least, over the
    /// tasks, of the task's period (else the slice) over its latency where it runs.
    Headroom,
    /// The time the slice spends loading partial bitstreams into regions (ms): zero for a
    /// placement that keeps what is loaded.
    Reconfiguration,
}

impl FigureKind {
    /// Every figure, in documentation order.
    pub const ALL: [FigureKind; 7] = [
        FigureKind::Latency,
        FigureKind::Speedup,
        FigureKind::Area,
        FigureKind::Energy,
        FigureKind::Efficiency,
        FigureKind::Headroom,
        FigureKind::Reconfiguration,
    ];

    /// The name in specs.
    pub fn name(self) -> &'static str {
        match self {
            FigureKind::Latency => "latency",
            FigureKind::Speedup => "speedup",
            FigureKind::Area => "area",
            FigureKind::Energy => "energy",
            FigureKind::Efficiency => "efficiency",
            FigureKind::Headroom => "headroom",
            FigureKind::Reconfiguration => "reconfiguration",
        }
    }
}

/// How a derived variable's state follows from a figure: the first `cuts` entry whose
/// least value the figure reaches, else `otherwise`.
#[derive(Clone, Debug, PartialEq)]
pub struct Derived {
    /// The figure.
    pub figure: FigureKind,
    /// (state, least figure) in declared order.
    pub cuts: Vec<(usize, Q)>,
    /// The state when no cut is reached.
    pub otherwise: usize,
}

impl Derived {
    /// The state for figure value `x`.
    pub fn level(&self, x: &Q) -> usize {
        self.cuts.iter().find(|(_, at)| x >= at).map_or(self.otherwise, |&(s, _)| s)
    }
}

/// A parent of a CPT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Parent {
    /// Index into the network's variables.
    pub var: usize,
    /// Slices back; 0 = same slice.
    pub lag: u32,
}

/// Which configurations a row covers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RowMatch {
    /// One entry per parent: a state index or `None` for `*`. Empty for a parentless CPT.
    Pattern(Vec<Option<usize>>),
    /// Every configuration no earlier row covers.
    Otherwise,
}

/// One row as declared.
#[derive(Clone, Debug, PartialEq)]
pub struct CptRow {
    /// What it covers.
    pub key: RowMatch,
    /// One probability per child state, as used: the written entries, or, for a row the
    /// mission's `tolerance` accepted though it does not sum to 1, the written entries
    /// divided by their sum (exactly).
    pub probs: Vec<Q>,
    /// The written sum of a renormalised row (`None`: the row is used as written).
    pub written_sum: Option<Q>,
}

/// A conditional probability table as declared (first matching row wins).
#[derive(Clone, Debug, PartialEq)]
pub struct Cpt {
    /// Its parents in order.
    pub parents: Vec<Parent>,
    /// Its rows in order.
    pub rows: Vec<CptRow>,
}

/// A (dynamic) Bayesian network.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Network {
    /// Its variables.
    pub vars: Vec<Var>,
    /// The CPT used in every slice after the first (or in every slice when no `initial`).
    /// `None` only for MCDM `input` and `decision` variables.
    pub cpt: Vec<Option<Cpt>>,
    /// The slice-0 CPT, where declared.
    pub initial: Vec<Option<Cpt>>,
    /// `(variable, state)` observations that count as a failure.
    pub failures: Vec<(usize, usize)>,
    /// Decision rules, in declared order: decide the state (of the decision variable) whenever
    /// its filtered posterior is at least the threshold; the first rule that fires wins.
    pub thresholds: Vec<Threshold>,
    /// The decision variable's state flown when no placement of the chosen scenario is
    /// feasible (`None`: the emergency scenario).
    pub fallback: Option<usize>,
    /// `hysteresis` and `dwell` for every scenario (a scenario's own override them).
    pub hold: Hold,
    /// `switches K in W`: the chattering bound the `switches_bounded` obligation checks.
    pub switch_limit: Option<SwitchLimit>,
}

/// At most `at_most` scenario switches in any `window` consecutive slices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SwitchLimit {
    /// Switches allowed (K).
    pub at_most: u32,
    /// Slices (W), 2 to `MAX_SWITCH_WINDOW`.
    pub window: u32,
}

/// The longest window `switches K in W` may name.
pub const MAX_SWITCH_WINDOW: u32 = 64;

/// `threshold STATE >= P`.
#[derive(Clone, Debug, PartialEq)]
pub struct Threshold {
    /// A state of the decision variable.
    pub state: usize,
    /// The posterior at which it is decided, in [0, 1].
    pub at_least: Q,
    /// `immediate`: flown at once, past hysteresis and dwell.
    pub immediate: bool,
}

impl Network {
    /// The variable named `name`.
    pub fn var_index(&self, name: &str) -> Option<usize> {
        self.vars.iter().position(|v| v.name == name)
    }

    /// The variable called `name` in the spec or, failing that, in the file it came from.
    pub fn var_named(&self, name: &str) -> Option<usize> {
        self.var_index(name).or_else(|| self.vars.iter().position(|v| v.file_name() == name))
    }

    /// The DBN's observed variables (sensors and sources), in variable order: what a trace
    /// may hold a column for.
    pub fn observed(&self) -> Vec<usize> {
        (0..self.vars.len()).filter(|&v| matches!(self.vars[v].kind, VarKind::Sensor | VarKind::Source)).collect()
    }

    /// The index of the (single) decision variable.
    pub fn decision(&self) -> Option<usize> {
        self.vars.iter().position(|v| v.kind == VarKind::Decision)
    }

    /// Variables with an arc into the next slice (the interface), in variable order.
    pub fn interface(&self) -> Vec<usize> {
        let mut out: Vec<usize> =
            self.cpt.iter().flatten().flat_map(|c| c.parents.iter().filter(|p| p.lag == 1).map(|p| p.var)).collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Joint size of the interface in states (saturating).
    pub fn interface_size(&self) -> u128 {
        self.interface().iter().map(|&v| self.vars[v].states.len() as u128).fold(1u128, |a, b| a.saturating_mul(b))
    }

    /// The interface joint's size, or why it is above `limit`: the one interface check
    /// (the `interface_bounded` obligation and `Engine::new` both call it).
    pub fn check_interface(&self, limit: u64) -> Result<u128, InterfaceTooLarge> {
        let size = self.interface_size();
        if size > limit as u128 {
            let vars = self
                .interface()
                .iter()
                .map(|&v| format!("{} ({})", self.vars[v].name, self.vars[v].states.len()))
                .collect();
            return Err(InterfaceTooLarge { size, limit, vars });
        }
        Ok(size)
    }

    /// The first temporal parent that reaches back more than one slice, as (child, parent
    /// index in its CPT, the parent): the one lag check (`temporal_lag` and `Engine::new`).
    pub fn long_lag(&self) -> Option<(usize, usize, Parent)> {
        self.cpt.iter().enumerate().find_map(|(v, c)| {
            let parents = &c.as_ref()?.parents;
            parents.iter().position(|p| p.lag > 1).map(|k| (v, k, parents[k]))
        })
    }

    /// The CPT in force at slice 0.
    pub fn cpt_at_start(&self, var: usize) -> Option<&Cpt> {
        self.initial[var].as_ref().or(self.cpt[var].as_ref())
    }
}

/// The interface joint is above the limit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InterfaceTooLarge {
    /// Its size in states (saturated at u128::MAX).
    pub size: u128,
    /// The limit in force.
    pub limit: u64,
    /// The interface variables with their state counts, e.g. `health (2)`.
    pub vars: Vec<String>,
}

impl std::error::Error for InterfaceTooLarge {}

impl std::fmt::Display for InterfaceTooLarge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the interface joint has {} states ({}), above the limit of {}; \
             raise `interface_limit` in the mission block or cut temporal arcs",
            self.size,
            self.vars.join(" x "),
            self.limit
        )
    }
}

impl CptRow {
    /// The row's sum, when it is not exactly 1 (beyond `tolerance`): the one row-sum check
    /// (the `normalized` obligation and `sortie infer`'s BIF warning).
    pub fn off_one(&self, tolerance: &Q) -> Option<Q> {
        use num_traits::{One, Signed};
        let sum: Q = self.probs.iter().sum();
        ((&sum - Q::one()).abs() > *tolerance).then_some(sum)
    }
}

/// Identifies one declared CPT.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CptKey {
    /// Which network.
    pub net: NetId,
    /// The child.
    pub var: usize,
    /// The slice-0 table.
    pub initial: bool,
}

/// A place in the model that a span points back to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Site {
    /// The `mission` header.
    Mission,
    /// The `platform` block.
    Platform,
    /// The `decision_core` block.
    DecisionCore,
    /// A task.
    Task(usize),
    /// A reconfigurable region.
    Region(usize),
    /// A scenario.
    Scenario(usize),
    /// A network block.
    Network(NetId),
    /// A variable declaration.
    Var(NetId, usize),
    /// A CPT header.
    Cpt(CptKey),
    /// A CPT row.
    Row(CptKey, usize),
    /// A parent reference in a CPT header.
    Parent(CptKey, usize),
    /// A failure declaration.
    Failure(usize),
    /// A threshold rule.
    Threshold(usize),
    /// The fallback declaration.
    Fallback,
    /// The network's `hysteresis` declaration.
    Hysteresis,
    /// The network's `dwell` declaration.
    Dwell,
    /// The network's `switches K in W` declaration.
    Switches,
    /// A scenario's own `hysteresis` or `dwell` (by scenario index).
    ScenarioHold(usize),
}

/// Spans of model parts, so obligations can point at spec lines.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpanTable(pub BTreeMap<Site, Span>);

impl SpanTable {
    /// The span of `site`, or an empty span at the file start.
    pub fn get(&self, site: Site) -> Span {
        self.0.get(&site).copied().unwrap_or_default()
    }
}
