//! The runtime decision engine on the host: a thin wrapper over the core. A model is built
//! into its mission bundle (`bundle::build`), the core validates it once
//! (`compiled::bundle`), the storage is allocated once, then one `step` per slice runs
//! `compiled::mission::Mission::step` (filter, predict, rank, rules, placement lookup)
//! without allocating. The host adds the alternatives' fits and expected utilities for
//! reports.
//!
//! Failure semantics: evidence the model rules out (P(e_t | history) = 0) is not an
//! abort. The slice fails safe: the decision is the emergency scenario, the reason is
//! reported, and the belief moves on with the largest consistent part of the evidence:
//! declared failure observations first (never dropped while possible on their own), then
//! the other observations in variable order, each kept while the whole stays possible.

#![deny(missing_docs)]

pub mod batch;
pub mod sample;
pub mod simulate;
pub mod trace;

use crate::bundle::{AlignedBytes, BuildError, OwnedStorage};
use crate::compiled::bundle::{Bundle, BundleError};
use crate::compiled::decide::Held;
use crate::compiled::filter::StepError;
use crate::compiled::mission::{Decision, Mission, State};
use crate::decide::{Alternative, Choice, Decider};
use crate::model::{Model, Network};

/// Why an engine could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum EngineError {
    /// The mission cannot be built (interface, lags, states, placement table).
    Build(BuildError),
    /// The bundle does not validate.
    Bundle(BundleError),
    /// The bundle was not built from this model (its shape differs).
    Mismatch,
}

impl std::fmt::Display for EngineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EngineError::Build(e) => e.fmt(f),
            EngineError::Bundle(e) => e.fmt(f),
            EngineError::Mismatch => write!(f, "the bundle was not built from this spec"),
        }
    }
}

impl std::error::Error for EngineError {}

impl From<BuildError> for EngineError {
    fn from(e: BuildError) -> EngineError {
        EngineError::Build(e)
    }
}

/// Why a slice failed safe instead of following the evidence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailSafe {
    /// The evidence has probability 0 given the history.
    ImpossibleEvidence,
}

impl std::fmt::Display for FailSafe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FailSafe::ImpossibleEvidence => {
                write!(
                    f,
                    "the evidence has probability 0 given the history; the slice keeps its largest consistent part (failures first)"
                )
            }
        }
    }
}

/// One slice's outcome, borrowed from the engine's storage.
#[derive(Clone, Copy, Debug)]
pub struct Step<'e> {
    /// Slice index.
    pub t: u64,
    /// P(e_t | e_0..t-1); 0 when the slice failed safe.
    pub p_evidence: f64,
    /// ln P(e_0..t); -inf from a failed-safe slice on.
    pub log_likelihood: f64,
    /// Filtered posterior of the decision variable (empty without one).
    pub posterior: &'e [f64],
    /// P(decision_t+1 | e_0..t).
    pub prediction: &'e [f64],
    /// Decision states, best first.
    pub ranking: &'e [u16],
    /// The argmax of the posterior (ties to the more urgent priority); the ranking's head.
    pub argmax: Option<u16>,
    /// The scenario flown next and its placement (thresholds, fail-safe and fallback
    /// applied): `choice.scenario` is the decision.
    pub choice: Choice,
    /// The flown scenario's placement alternatives, scored for this slice.
    pub alternatives: &'e [Alternative],
    /// Set when the slice did not follow its evidence.
    pub fail_safe: Option<FailSafe>,
    /// The decision state after the slice: the held scenario and its challenger.
    pub held: Held,
    /// What the regions held when the placement was chosen (`model::regions` number).
    pub config: u32,
    /// The chosen placement's time loading partial bitstreams (ms).
    pub load_ms: f64,
}

impl Step<'_> {
    /// The decision: the scenario flown next.
    pub fn decision(&self) -> Option<u16> {
        self.choice.scenario
    }

    /// The chosen placement alternative, if any.
    pub fn placement(&self) -> Option<&Alternative> {
        self.choice.placement.and_then(|k| self.alternatives.get(k))
    }
}

type BundleF64<'a> = Bundle<'a, f64>;

self_cell::self_cell!(
    /// A bundle's bytes and the core's validated view of them.
    struct Loaded {
        owner: AlignedBytes,
        #[covariant]
        dependent: BundleF64,
    }
);

/// Whether the bundle names what the model names, in the same order: the DBN's variables
/// and states, and every scenario's placement alternatives (so a `Step`'s indices mean the
/// same in both).
fn same_names(bundle: &Bundle<'_>, model: &Model, dec: &Decider) -> bool {
    let names = bundle.names();
    let net = &model.dbn;
    let mut k = 0;
    let mut next = |want: &str| {
        let ok = names.get(k) == want;
        k += 1;
        ok
    };
    let vars = net.vars.iter().all(|v| next(&v.name));
    let states = net.vars.iter().all(|v| v.states.iter().all(|s| next(s)));
    let n_states = bundle.mission().ram().states;
    let placement = bundle.mission().scenarios.and_then(|s| s.placement);
    let alts = (0..n_states as u16).all(|s| {
        let a = dec.alternatives(s);
        placement.is_some_and(|p| p.n_alternatives(s) == a.len()) && a.iter().all(|alt| next(&alt.name))
    });
    bundle.mission().transition.indicator_offset.len() == net.vars.len() && vars && states && alts
}

/// A mission bundle with its storage, stepped by the core.
pub struct Engine {
    loaded: Loaded,
    storage: OwnedStorage,
    decider: Option<Decider>,
    state: State,
    last: Decision,
}

impl Engine {
    /// Builds the model's mission bundle (without its source) and runs from it. Scenario
    /// priorities and the emergency scenario come from the model's scenarios (matched to
    /// the decision variable's states by name).
    pub fn new(model: &Model) -> Result<Engine, EngineError> {
        let bytes = crate::bundle::build(model, None, [0; 32])?;
        Engine::from_bundle(bytes, Some(model))
    }

    /// A bare network: all decision states share one priority (index order breaks ties),
    /// no rules, no emergency state, nothing placed.
    pub fn for_network(net: &Network, interface_limit: u64) -> Result<Engine, EngineError> {
        Engine::from_bundle(crate::bundle::build_network(net, interface_limit)?, None)
    }

    /// Runs from a bundle (validated here, once). `model`, the spec the bundle was built
    /// from, supplies the placement alternatives' fits for reports; its shape must match.
    pub fn from_bundle(bytes: AlignedBytes, model: Option<&Model>) -> Result<Engine, EngineError> {
        let loaded =
            Loaded::try_new(bytes, |b| Bundle::<f64>::from_bytes(b.as_bytes())).map_err(EngineError::Bundle)?;
        let decider = model.map(Decider::new);
        if let (Some(m), Some(dec)) = (model, &decider)
            && !same_names(loaded.borrow_dependent(), m, dec)
        {
            return Err(EngineError::Mismatch);
        }
        let mission = loaded.borrow_dependent().mission();
        Ok(Engine {
            storage: OwnedStorage::new(&mission),
            decider,
            state: State::default(),
            last: Decision {
                t: 0,
                p_evidence: 0.0,
                log_likelihood: 0.0,
                argmax: None,
                choice: Choice::default(),
                fail_safe: false,
                config: 0,
                load_ms: 0.0,
            },
            loaded,
        })
    }

    /// The mission the core runs (plans, tables), borrowed from the bundle.
    pub fn mission(&self) -> Mission<'_> {
        self.loaded.borrow_dependent().mission()
    }

    /// The bundle's bytes.
    pub fn bundle(&self) -> &[u8] {
        self.loaded.borrow_owner().as_bytes()
    }

    /// The decision variable's index.
    pub fn decision_var(&self) -> Option<usize> {
        self.mission().scenarios.map(|s| s.var as usize)
    }

    /// Back to slice 0.
    pub fn reset(&mut self) {
        self.state = State::default();
    }

    /// Filtered marginals of every variable after the last step, indexed per variable as
    /// the plan's `indicator_offset` says.
    pub fn marginals(&self) -> &[f64] {
        self.storage.marginals()
    }

    /// Filtered marginal of variable `v` after the last step.
    pub fn marginal(&self, v: usize) -> &[f64] {
        let off = self.mission().transition.indicator_offset;
        let start = off[v] as usize;
        let marginals = self.storage.marginals();
        let end = off.get(v + 1).map_or(marginals.len(), |&o| o as usize);
        &marginals[start..end]
    }

    /// The belief over the interface after the last step.
    pub fn belief(&self) -> &[f64] {
        self.storage.belief()
    }

    /// What the reconfigurable regions hold for the next slice (`model::regions` number).
    pub fn config(&self) -> u32 {
        self.state.config
    }

    /// The decision function's alternatives and fits (absent for a bare network).
    pub fn decider(&self) -> Option<&Decider> {
        self.decider.as_ref()
    }

    /// Filters one slice and decides. `evidence[v]` is variable `v`'s observed state.
    /// Errors only on evidence of the wrong shape (length, state out of range); evidence
    /// the model rules out fails safe (see the module docs).
    pub fn step(&mut self, evidence: &[Option<u16>]) -> Result<Step<'_>, StepError> {
        self.step_observed(evidence, &[])
    }

    /// As `step`, with the MCDM's observed external factors (`mcdm_evidence[v]` for MCDM
    /// variable `v`; unobserved externals use their prior).
    pub fn step_observed(
        &mut self,
        evidence: &[Option<u16>],
        mcdm_evidence: &[Option<u16>],
    ) -> Result<Step<'_>, StepError> {
        self.advance(evidence, mcdm_evidence)?;
        Ok(self.last())
    }

    /// Filters and decides one slice without returning it; `last` shows it. (A `Step` from
    /// `step` borrows the engine mutably; this pair lets a caller keep using `&self`.)
    pub fn advance(&mut self, evidence: &[Option<u16>], mcdm_evidence: &[Option<u16>]) -> Result<(), StepError> {
        let mission = self.loaded.borrow_dependent().mission();
        let decision = mission.step(&mut self.storage.storage(), &mut self.state, evidence, mcdm_evidence)?;
        let placement = mission.scenarios.and_then(|s| s.placement);
        if let (Some(dec), Some(s), Some(p)) = (&mut self.decider, decision.choice.scenario, placement) {
            let code = mission.evidence_code(mcdm_evidence);
            dec.set_config(decision.config as usize);
            dec.show_eu(s, |k| p.expected_utility(decision.config, s, k, code));
        }
        self.last = decision;
        Ok(())
    }

    /// The last slice's outcome (slice 0 before any slice ran is all zeros).
    pub fn last(&self) -> Step<'_> {
        let mission = self.mission();
        let alternatives = match (&self.decider, self.last.choice.scenario) {
            (Some(dec), Some(s)) => dec.alternatives(s),
            _ => &[][..],
        };
        let d = &self.last;
        Step {
            t: d.t,
            p_evidence: d.p_evidence,
            log_likelihood: d.log_likelihood,
            posterior: mission.posterior(self.storage.marginals()),
            prediction: self.storage.prediction(),
            ranking: self.storage.ranking(),
            argmax: d.argmax,
            choice: d.choice,
            alternatives,
            fail_safe: d.fail_safe.then_some(FailSafe::ImpossibleEvidence),
            held: self.state.held,
            config: d.config,
            load_ms: d.load_ms,
        }
    }
}
