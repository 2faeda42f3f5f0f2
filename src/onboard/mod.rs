//! `sortie onboard`: a mission bundle flown in real time on the autopilot's MAVLink
//! telemetry. Each slice (the spec's length, on the monotonic clock, every deadline counted
//! from the start so that late slices do not drift the schedule) gathers what arrived,
//! reads it through the spec's `telemetry` rules into evidence, steps the bundle's engine,
//! publishes the decision, carries the entered scenario's `command` to its ACK, and logs.
//!
//! Invariants: a slice never waits past its deadline (inputs that did not arrive leave
//! their variables unobserved); what arrives is queued up to `link::QUEUE` messages and
//! the rest counted, so a flooding peer costs neither memory nor time.

pub mod command;
pub mod frame;
pub mod link;
pub mod listen;
pub mod log;
pub mod measure;
mod step;

use crate::engine::Engine;
use crate::model::Model;
use command::{Commander, Event};
use link::Link;
use listen::Listener;
use mavlink::ardupilotmega::MavMessage;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// `MAV_COMP_ID_ONBOARD_COMPUTER`: the component id sortie speaks as.
pub const COMPONENT_ID: u8 = 191;

/// How a flight runs.
#[derive(Clone, Debug)]
pub struct Options {
    /// Send commands (`--command`); otherwise announce them.
    pub live: bool,
    /// Transmissions of a command before it is given up (1 + retries).
    pub attempts: u32,
    /// The slice length (the spec's, or a faster clock for tests).
    pub slice: Duration,
    /// Stop after this many slices (else on a signal).
    pub slices: Option<u64>,
}

/// One slice, as logged.
#[derive(Clone, Debug)]
pub struct SliceRecord {
    /// Slice index.
    pub t: u64,
    /// The evidence per DBN variable.
    pub evidence: Vec<Option<u16>>,
    /// The scenario decided (its id).
    pub scenario: Option<String>,
    /// Whether it differs from the last slice's.
    pub changed: bool,
    /// The placement chosen.
    pub placement: Option<String>,
    /// What happened to commands.
    pub events: Vec<Event>,
    /// Why the slice failed safe, if it did.
    pub fail_safe: Option<String>,
    /// How late the slice's processing began after its deadline, in us.
    pub late_us: u64,
    /// The runtime's own cost for the slice (evidence, decision, publishing, log), in us.
    pub cost_us: u64,
    /// The next deadline had passed when the slice was done.
    pub overrun: bool,
    /// From the arrival of the telemetry that set a variable to the command's first
    /// transmission, in us (the slice that sent a command on new evidence).
    pub command_latency_us: Option<u64>,
}

/// What a flight did, for the summary.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Slices flown.
    pub slices: u64,
    /// Slices that overran.
    pub overruns: u64,
    /// The largest lateness of a slice's start, in us.
    pub max_late_us: u64,
    /// Per-slice runtime costs, in us, sorted.
    pub costs_us: Vec<u64>,
    /// Commands sent (transmissions), accepted, refused, failed.
    pub sent: u64,
    /// Accepted by the autopilot.
    pub accepted: u64,
    /// Refused by it.
    pub refused: u64,
    /// Given up without an answer.
    pub failed: u64,
    /// `--measure` lines that were not a finite number.
    pub malformed_measures: u64,
}

/// Why a flight stopped early.
#[derive(Debug)]
pub enum FlightError {
    /// The engine refused the evidence's shape (a bug, not bad telemetry).
    Step(String),
    /// The log could not be written.
    Log(std::io::Error),
}

impl std::fmt::Display for FlightError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FlightError::Step(e) => write!(f, "the engine refused a slice: {e}"),
            FlightError::Log(e) => write!(f, "cannot write the flight log: {e}"),
        }
    }
}

impl std::error::Error for FlightError {}

/// What steps the bundle: its engine alone, or `fly`'s loop, which runs the vision tasks on
/// the cameras' frames first.
enum Driver<'m> {
    /// The model's lifetime is the vision loop's; without `vision` nothing holds it.
    Engine(Box<Engine>, std::marker::PhantomData<&'m Model>),
    #[cfg(feature = "vision")]
    Vision(Box<crate::flight::Flight<'m>>, Box<dyn crate::flight::Frames + 'm>),
}

impl Driver<'_> {
    /// Steps one slice on `evidence` (the vision loop adds its sensors' states to it).
    fn advance(&mut self, evidence: &mut [Option<u16>], mcdm: &[Option<u16>]) -> Result<(), FlightError> {
        let step = |e: crate::compiled::filter::StepError| FlightError::Step(e.to_string());
        match self {
            Driver::Engine(engine, _) => engine.advance(evidence, mcdm).map_err(step),
            #[cfg(feature = "vision")]
            Driver::Vision(flight, frames) => {
                let mut clock = crate::flight::WallClock::default();
                let report = flight
                    .slice(frames.as_mut(), evidence, mcdm, &mut clock)
                    .map_err(|e| FlightError::Step(e.to_string()))?;
                for (v, s) in report.tasks.iter().flat_map(|t| &t.evidence) {
                    evidence[*v] = Some(*s);
                }
                Ok(())
            }
        }
    }

    fn engine(&self) -> &Engine {
        match self {
            Driver::Engine(engine, _) => engine,
            #[cfg(feature = "vision")]
            Driver::Vision(flight, _) => flight.engine(),
        }
    }
}

/// A flight in progress: the bundle's engine, the link and what is between slices.
pub struct Flight<'m> {
    model: &'m Model,
    driver: Driver<'m>,
    link: Link,
    opts: Options,
    listener: Listener,
    commander: Commander,
    measures: measure::Measures,
    /// The NAMED_VALUE_FLOAT name per task of one's own (`Telemetry::value_names`).
    value_names: Vec<(usize, String)>,
    sensors: Vec<(usize, usize)>,
    last: Option<u16>,
    last_evidence: Vec<Option<u16>>,
    last_heartbeat: Option<Instant>,
    /// What ACKs did between slices, for the next slice's record.
    pending_events: Vec<Event>,
    /// The MCDM's external factors, never observed onboard.
    unobserved_mcdm: Vec<Option<u16>>,
    started: Instant,
}

impl<'m> Flight<'m> {
    /// Ready to fly `engine` (built from the bundle that carries `model`) over `link`.
    pub fn new(model: &'m Model, engine: Engine, link: Link, measures: measure::Measures, opts: Options) -> Self {
        Flight {
            commander: Commander::new(opts.live, opts.attempts),
            value_names: model.telemetry.value_names(&model.tasks),
            sensors: listen::measured_sensors(model),
            model,
            driver: Driver::Engine(Box::new(engine), std::marker::PhantomData),
            link,
            opts,
            listener: Listener::default(),
            measures,
            last: None,
            last_evidence: vec![None; model.dbn.vars.len()],
            last_heartbeat: None,
            pending_events: Vec::new(),
            unobserved_mcdm: vec![None; model.mcdm.as_ref().map_or(0, |m| m.vars.len())],
            started: Instant::now(),
        }
    }

    /// Runs the scenarios' vision tasks on `frames` (the cameras) each slice, as `fly` does:
    /// their sensors then come from the frames, the rest from telemetry.
    #[cfg(feature = "vision")]
    pub fn with_frames(mut self, frames: Box<dyn crate::flight::Frames + 'm>) -> Result<Self, FlightError> {
        let Driver::Engine(engine, _) = self.driver else { return Ok(self) };
        let flight =
            crate::flight::Flight::with_engine(self.model, *engine).map_err(|e| FlightError::Step(e.to_string()))?;
        self.driver = Driver::Vision(Box::new(flight), frames);
        Ok(self)
    }

    /// The link's counters (frames, drops).
    pub fn counts(&self) -> frame::Counts {
        self.link.counts()
    }

    /// Flies until `slices` or `stop`, calling `each` with every slice's record.
    pub fn fly(
        &mut self,
        stop: &AtomicBool,
        mut each: impl FnMut(&SliceRecord) -> Result<(), FlightError>,
    ) -> Result<Summary, FlightError> {
        let start = Instant::now();
        let slice_ns = self.opts.slice.as_nanos().max(1);
        let mut summary = Summary::default();
        let mut t = 0u64;
        while self.opts.slices.is_none_or(|n| t < n) && !stop.load(Ordering::SeqCst) {
            let deadline = start + Duration::from_nanos((slice_ns * u128::from(t + 1)) as u64);
            self.gather(deadline);
            let began = Instant::now();
            let mut record = self.conclude(t)?;
            record.late_us = began.saturating_duration_since(deadline).as_micros() as u64;
            let next = start + Duration::from_nanos((slice_ns * u128::from(t + 2)) as u64);
            record.overrun = Instant::now() > next;
            each(&record)?;
            let done = Instant::now();
            summary.overruns += u64::from(record.overrun);
            summary.max_late_us = summary.max_late_us.max(record.late_us);
            summary.costs_us.push(done.duration_since(began).as_micros() as u64);
            for e in &record.events {
                match e {
                    Event::Sent { .. } => summary.sent += 1,
                    Event::Accepted(_) => summary.accepted += 1,
                    Event::Refused(..) => summary.refused += 1,
                    Event::Failed(..) => summary.failed += 1,
                    _ => {}
                }
            }
            t += 1;
        }
        summary.slices = t;
        summary.malformed_measures = self.measures.malformed();
        summary.costs_us.sort_unstable();
        Ok(summary)
    }

    /// Takes what arrives until `deadline`, and stops at it even when messages keep
    /// coming (they are the next slice's).
    fn gather(&mut self, deadline: Instant) {
        while Instant::now() < deadline {
            match self.link.recv_until(deadline) {
                Some(r) => self.take(r),
                None => break,
            }
        }
    }

    /// Takes one received message into the slice in progress (the reader's queue does this
    /// in `fly`; a benchmark feeds it directly).
    pub fn take(&mut self, r: link::Received) {
        if let MavMessage::COMMAND_ACK(a) = &r.msg {
            let mut events = Vec::new();
            self.commander.ack(a.command as u16, a.result as u8, &mut events);
            self.pending_events.extend(events);
        }
        self.listener.take((r.header.system_id, r.header.component_id), &r.msg, r.at);
    }
}
