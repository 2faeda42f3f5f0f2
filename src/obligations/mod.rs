//! Obligations: the claims `sortie check` proves or refutes about a model.
//!
//! Each obligation names the model part it is about (a span back into the spec), its
//! status, and on refutation a concrete counterexample.

mod wellformed;

pub use wellformed::{check_wellformed, find_cycle};

use crate::spec::{Diagnostic, Span};
use serde_json::Value;

/// What an obligation claims.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Every CPT row sums to 1 (exactly, or within the declared tolerance).
    Normalized,
    /// Every CPT entry lies in [0, 1] and every criterion weight is >= 0.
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
}

impl Kind {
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
}

/// The result of a check run.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// All obligations, in a stable order.
    pub obligations: Vec<Obligation>,
    /// Warnings that do not refute anything (e.g. shadowed rows).
    pub warnings: Vec<Diagnostic>,
}

impl Report {
    /// True when some obligation is refuted.
    pub fn refuted(&self) -> bool {
        self.obligations.iter().any(|o| o.status == Status::Refuted)
    }
}
