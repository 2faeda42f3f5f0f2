//! Obligations: the claims `sortie check` proves or refutes about a model.
//!
//! Each obligation names the model part it is about (a span back into the spec), its
//! status, and on refutation a concrete counterexample.
//!
//! A claim (the `Kind`: what is asserted, over which model parts) is separate from how it
//! is discharged (the `Backend`): well-formedness by exhaustive exact checks; the decision
//! claims structurally, by exact enumeration over belief vertices, or by z3; placement by
//! the exact feasibility the engine uses. `Discharge` records which backend answered, how
//! long it took, how large the query was, the robustness figure and witness traces.

pub mod chatter;
pub mod context;
pub mod decisions;
pub mod evidence;
pub mod explore;
mod fits;
mod reach;
pub mod region;
pub mod robust;
#[cfg(feature = "verify")]
pub mod smt;
mod wellformed;

pub use wellformed::{check_networks, check_wellformed};

use crate::model::{Model, SpanTable};
use std::time::Instant;

use crate::spec::{Diagnostic, Span};
use serde_json::Value;

/// What an obligation claims.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Every CPT row sums to 1 (exactly, or within the declared tolerance).
    Normalized,
    /// Every CPT entry lies in [0, 1] (a positive one at least f64's smallest normal) and
    /// every criterion weight is >= 0.
    UnitInterval,
    /// Every parent configuration is covered by a row.
    RowsCover,
    /// No directed cycle within a slice.
    Acyclic,
    /// Temporal arcs reach back one slice only.
    TemporalLag,
    /// The MCDM utilities can tell placements apart.
    UtilitiesDistinguish,
    /// The DBN's interface joint fits the mission's `interface_limit`.
    InterfaceBounded,
    /// An observed declared failure makes the network decide the emergency scenario.
    SuOnFailure,
    /// From every reachable belief some evidence leads to the emergency scenario.
    SuReachable,
    /// A scenario is the decision at some slice of some trace within the horizon.
    ScenarioReachable,
    /// Every decidable scenario has a feasible placement, and it is the one chosen.
    PlacementFits,
    /// The flown scenario switches at most K times in any W slices (`switches K in W`).
    SwitchesBounded,
    /// The FPGA core's fixed-point words never overflow (so it computes what the Rust
    /// fixed-point core computes), with the smallest width that proves every golden vector.
    FixedPointSound,
}

impl Kind {
    /// A claim the runtime's safety rests on: the emergency on a failure, that it can be
    /// reached, and that every decision can be placed. An unknown one blocks the commands
    /// that fly a spec (`--allow-unknown` overrides).
    pub fn is_safety(self) -> bool {
        matches!(self, Kind::SuOnFailure | Kind::SuReachable | Kind::PlacementFits)
    }

    /// The id prefix and JSON `kind`.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Normalized => "normalized",
            Kind::UnitInterval => "unit_interval",
            Kind::RowsCover => "rows_cover",
            Kind::Acyclic => "acyclic",
            Kind::TemporalLag => "temporal_lag",
            Kind::UtilitiesDistinguish => "utilities_distinguish",
            Kind::InterfaceBounded => "interface_bounded",
            Kind::SuOnFailure => "su_on_failure",
            Kind::SuReachable => "su_reachable",
            Kind::ScenarioReachable => "scenario_reachable",
            Kind::PlacementFits => "placement_fits",
            Kind::SwitchesBounded => "switches_bounded",
            Kind::FixedPointSound => "fixed_point_sound",
        }
    }
}

/// Outcome of discharging an obligation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Holds.
    Proved,
    /// Does not hold; see the counterexample.
    Refuted,
    /// Could not be decided.
    Unknown,
}

impl Status {
    /// The JSON `status`.
    pub fn name(self) -> &'static str {
        match self {
            Status::Proved => "proved",
            Status::Refuted => "refuted",
            Status::Unknown => "unknown",
        }
    }
}

/// One discharged obligation.
#[derive(Clone, Debug, PartialEq)]
pub struct Obligation {
    /// Stable id, e.g. `normalized:dbn.health`.
    pub id: String,
    /// What it claims.
    pub kind: Kind,
    /// Whether it holds.
    pub status: Status,
    /// One line for people.
    pub message: String,
    /// The spec part it is about (on refutation: the offending part).
    pub span: Span,
    /// On refutation, the data that shows it.
    pub counterexample: Option<Value>,
    /// How it was discharged.
    pub discharge: Discharge,
}

/// What discharges a claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// An argument from the model's structure (zeros in the tables).
    Structural,
    /// Exact enumeration (rationals, or f64 with exact re-evaluation near ties).
    Exact,
    /// The z3 SMT solver.
    Z3,
}

impl Backend {
    /// The JSON `engine`.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Structural => "structural",
            Backend::Exact => "exact",
            Backend::Z3 => "z3",
        }
    }
}

/// Which backend the decision claims use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Choice {
    /// Structural where it applies, else exact where it is complete (no threshold rules),
    /// else z3.
    #[default]
    Auto,
    /// Exact enumeration (z3 where threshold rules make it incomplete).
    Exact,
    /// z3.
    Z3,
}

impl Choice {
    /// The backend for a claim: `structural` says whether the structural argument
    /// applies; `rules` whether threshold rules make enumeration incomplete.
    pub fn resolve(self, structural: impl FnOnce() -> bool, rules: bool) -> Backend {
        match self {
            Choice::Auto if structural() => Backend::Structural,
            Choice::Auto | Choice::Exact if !rules => Backend::Exact,
            _ => Backend::Z3,
        }
    }
}

/// Options of a check run.
#[derive(Clone, Debug)]
pub struct Options {
    /// Backend choice for the decision claims.
    pub backend: Choice,
    /// Compute robustness figures.
    pub robustness: bool,
    /// Keep every z3 query as SMT-LIB2.
    pub emit_smt: bool,
    /// Discharge the decision and placement claims (off: well-formedness only).
    pub decisions: bool,
    /// Reserve the generated core's synthesised figures (the report and its path) instead
    /// of the spec's `decision_core` block.
    pub core_report: Option<(crate::model::CoreSynthesis, String)>,
}

impl Default for Options {
    fn default() -> Options {
        Options { backend: Choice::Auto, robustness: true, emit_smt: false, decisions: true, core_report: None }
    }
}

impl Options {
    /// Well-formedness only: what loading a model for a tool or a test needs.
    pub fn wellformed_only() -> Options {
        Options { decisions: false, ..Options::default() }
    }
}

/// A witness trace: per slice, evidence per DBN variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Witness {
    /// A file stem, e.g. `scenario_reachable.S1`.
    pub name: String,
    /// The trace.
    pub trace: Vec<Vec<Option<u16>>>,
}

/// The largest CPT perturbation a proved claim survives (a sound lower bound).
#[derive(Clone, Debug, PartialEq)]
pub struct Robustness {
    /// Every CPT entry may move by up to this much.
    pub epsilon: f64,
    /// What the figure means beyond the number, if anything.
    pub note: Option<String>,
}

/// How an obligation was discharged.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Discharge {
    /// The backend that answered (`None`: the well-formedness checks).
    pub backend: Option<Backend>,
    /// Wall time in milliseconds.
    pub elapsed_ms: f64,
    /// Size of the query: evaluations, solver terms or search steps.
    pub query_size: u64,
    /// The robustness figure of a proved decision claim.
    pub robustness: Option<Robustness>,
    /// Witness traces (a refuted su_on_failure, each reachable scenario).
    pub witnesses: Vec<Witness>,
}

impl Discharge {
    /// A discharge that started at `start`.
    pub fn timed(start: Instant) -> Discharge {
        Discharge { elapsed_ms: start.elapsed().as_secs_f64() * 1e3, ..Discharge::default() }
    }
}

/// One z3 query as SMT-LIB2, with the answer it got.
#[derive(Clone, Debug, PartialEq)]
pub struct SmtQuery {
    /// A file stem.
    pub name: String,
    /// The query, ending in `(check-sat)`.
    pub text: String,
    /// z3's answer.
    pub sat: bool,
}

/// The result of a check run.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// All obligations, in a stable order.
    pub obligations: Vec<Obligation>,
    /// Warnings that do not refute anything (e.g. shadowed rows).
    pub warnings: Vec<Diagnostic>,
    /// The z3 queries, when asked for.
    pub smt: Vec<SmtQuery>,
}

/// Every obligation: well-formedness, and when that holds, the decision and placement
/// claims (which need a well-formed network to compile).
pub fn check_all(model: &Model, spans: &SpanTable, opts: &Options) -> Report {
    check_decisions_of(check_wellformed(model, spans), model, spans, opts)
}

/// The decision obligations after the well-formedness `report`: none when it refutes
/// something (the networks are not what the claims are about) or `opts` leaves them out.
pub fn check_decisions_of(mut report: Report, model: &Model, spans: &SpanTable, opts: &Options) -> Report {
    if report.refuted() || !opts.decisions {
        return report;
    }
    let Ok(cx) = context::Cx::new(model) else {
        return report;
    };
    let mut smt = Vec::new();
    let decisions = decisions::check_decisions(&cx, spans, opts, &mut smt);
    let decidable: Vec<u16> = decisions
        .iter()
        .filter(|o| o.kind == Kind::ScenarioReachable && o.status != Status::Refuted)
        .filter_map(|o| o.id.strip_prefix("scenario_reachable:"))
        .filter_map(|name| cx.net.vars[cx.decision].states.iter().position(|s| s == name))
        .map(|s| s as u16)
        .collect();
    report.obligations.extend(decisions);
    report.obligations.extend(chatter::switches_bounded(&cx, spans));
    report.obligations.push(fits::placement_fits(model, spans, &decidable));
    report.smt = smt;
    report
}

impl Report {
    /// True when some obligation is refuted.
    pub fn refuted(&self) -> bool {
        self.obligations.iter().any(|o| o.status == Status::Refuted)
    }

    /// Whether any obligation was left undecided.
    pub fn unknown(&self) -> bool {
        self.obligations.iter().any(|o| o.status == Status::Unknown)
    }

    /// The safety claims left undecided: what `run`, `fly`, `build` and `simulate` refuse
    /// without `--allow-unknown`.
    pub fn unknown_safety(&self) -> impl Iterator<Item = &Obligation> {
        self.obligations.iter().filter(|o| o.status == Status::Unknown && o.kind.is_safety())
    }
}
