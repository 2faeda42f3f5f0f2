//! The runtime decision engine on the host: a model's DBN compiled once into its slice
//! plans, the storage allocated once, then one `step` per slice that filters, predicts,
//! ranks and decides without allocating.
//!
//! Failure semantics: evidence the model rules out (P(e_t | history) = 0) is not an
//! abort. The slice fails safe: the decision is the emergency scenario, the reason is
//! reported, and the belief moves on with the largest consistent part of the evidence:
//! declared failure observations first (never dropped while possible on their own), then
//! the other observations in variable order, each kept while the whole stays possible.

#![deny(missing_docs)]

pub mod decision;
pub mod mcdm;
pub mod sample;
pub mod trace;

use crate::compile::{Plan, SliceKind, compile, compile_prediction};
use crate::compiled::decide::rank;
use crate::compiled::filter::{Filter, Memory, PlanRef, Prediction, StepError};
use crate::compiled::{Inputs, forward};
use crate::model::{InterfaceTooLarge, Model, Network};
use decision::{Alternative, Choice, Decider};

/// Why an engine could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum EngineError {
    /// The interface joint is larger than the limit.
    InterfaceTooLarge(InterfaceTooLarge),
    /// A temporal arc reaches back more than one slice.
    LagTooLong {
        /// The child variable.
        var: String,
    },
    /// The decision variable has more states than the ranking can hold.
    TooManyStates,
}

impl std::fmt::Display for EngineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EngineError::InterfaceTooLarge(e) => e.fmt(f),
            EngineError::LagTooLong { var } => write!(f, "`{var}` depends on a slice before t-1"),
            EngineError::TooManyStates => write!(f, "the decision variable has more than 65535 states"),
        }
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

/// The three plans of a DBN.
#[derive(Clone, Debug)]
pub struct Plans {
    /// Slice 0.
    pub initial: Plan,
    /// Slices t >= 1.
    pub transition: Plan,
    /// The decision variable's one-step prediction, if there is a decision variable.
    pub prediction: Option<Plan>,
}

fn plan_ref<'a>(p: &'a Plan, params: &'a [f64]) -> PlanRef<'a> {
    PlanRef {
        nodes: &p.nodes,
        params,
        indicator_offset: &p.indicator_offset,
        indicator_node: &p.indicator_node,
        n_belief: p.n_belief,
        outputs: &p.outputs,
        root: p.root,
    }
}

/// The prediction plan as a matrix: entry (d, i) is d output_d / d belief_i, exact because
/// the plan is linear in its belief (so the derivative does not depend on the belief, and
/// the forward values at any belief serve). One adjoint pass per output state, rather than
/// a forward pass per interface state.
fn tabulate(plan: &Plan) -> Vec<f64> {
    let n = (plan.n_belief as usize).max(1);
    let n_states = plan.outputs.len();
    let params = plan.param_values();
    let mut values = vec![0.0; plan.nodes.len()];
    let mut adjoint = vec![0.0; plan.nodes.len()];
    let belief = vec![0.0; plan.n_belief as usize];
    let inputs = Inputs { params: &params, indicators: &[], belief: &belief };
    forward(&plan.nodes, inputs, &mut values).expect("a compiled plan evaluates");
    let mut belief_node = vec![None; n];
    for (k, node) in plan.nodes.iter().enumerate() {
        if let crate::compiled::Node::Belief(i) = *node {
            belief_node[i as usize] = Some(k);
        }
    }
    let mut matrix = vec![0.0; n_states * n];
    for d in 0..n_states {
        if plan.n_belief == 0 {
            // No belief: the output is a constant.
            matrix[d] = values[plan.outputs[d] as usize];
            continue;
        }
        crate::compiled::backward(&plan.nodes, plan.outputs[d], &values, &mut adjoint)
            .expect("a compiled plan evaluates");
        for (i, node) in belief_node.iter().enumerate() {
            matrix[d * n + i] = node.map_or(0.0, |k| adjoint[k]);
        }
    }
    matrix
}

/// What `last` reports besides the storage.
#[derive(Clone, Copy, Debug, Default)]
struct Last {
    p_evidence: f64,
    argmax: Option<u16>,
    choice: Choice,
    fail_safe: Option<FailSafe>,
}

/// A compiled DBN with its storage.
pub struct Engine {
    plans: Plans,
    params: [Vec<f64>; 2],
    prediction_map: Vec<f64>,
    values: Vec<f64>,
    adjoint: Vec<f64>,
    indicators: Vec<f64>,
    belief: Vec<f64>,
    marginals: Vec<f64>,
    prediction: Vec<f64>,
    ranking: Vec<u16>,
    kept: Vec<Option<u16>>,
    failures: Vec<(usize, u16)>,
    decision_var: Option<usize>,
    priority: Vec<u32>,
    decider: Option<Decider>,
    last: Last,
    t: u64,
    log_likelihood: f64,
}

impl Engine {
    /// Compiles the model's DBN. Scenario priorities and the emergency scenario come from
    /// the model's scenarios (matched to the decision variable's states by name).
    pub fn new(model: &Model) -> Result<Engine, EngineError> {
        let net = &model.dbn;
        let limit = model.mission.interface_limit();
        let by_name = |s: &str| model.scenarios.iter().find(|sc| sc.id == s);
        let mut engine = Engine::for_network(net, limit)?;
        if let Some(d) = engine.decision_var {
            let states = &net.vars[d].states;
            engine.priority = states.iter().map(|s| by_name(s).map_or(u32::MAX, |sc| sc.priority)).collect();
        }
        engine.decider = Some(Decider::new(model));
        Ok(engine)
    }

    /// Compiles a bare network; all decision states share one priority (index order breaks
    /// ties) and there is no emergency state.
    pub fn for_network(net: &Network, interface_limit: u64) -> Result<Engine, EngineError> {
        net.check_interface(interface_limit).map_err(EngineError::InterfaceTooLarge)?;
        if let Some((v, _, _)) = net.long_lag() {
            return Err(EngineError::LagTooLong { var: net.vars[v].name.clone() });
        }
        let decision_var = net.decision();
        let n_states = decision_var.map_or(0, |d| net.vars[d].states.len());
        if n_states > u16::MAX as usize {
            return Err(EngineError::TooManyStates);
        }
        let plans = Plans {
            initial: compile(net, SliceKind::Initial),
            transition: compile(net, SliceKind::Transition),
            prediction: decision_var.map(|d| compile_prediction(net, d)),
        };
        let n_nodes = [Some(&plans.initial), Some(&plans.transition), plans.prediction.as_ref()]
            .into_iter()
            .flatten()
            .map(|p| p.nodes.len())
            .max()
            .unwrap_or(0);
        let n_ind = plans.transition.indicator_node.len();
        let params = [plans.initial.param_values(), plans.transition.param_values()];
        let prediction_map = plans.prediction.as_ref().map_or_else(Vec::new, tabulate);
        Ok(Engine {
            params,
            prediction_map,
            values: vec![0.0; n_nodes],
            adjoint: vec![0.0; n_nodes],
            indicators: vec![1.0; n_ind],
            belief: vec![0.0; plans.initial.outputs.len()],
            marginals: vec![0.0; n_ind],
            prediction: vec![0.0; n_states],
            ranking: vec![0; n_states],
            kept: vec![None; net.vars.len()],
            failures: net.failures.iter().map(|&(v, s)| (v, s as u16)).collect(),
            decision_var,
            priority: vec![0; n_states],
            decider: None,
            last: Last::default(),
            t: 0,
            log_likelihood: 0.0,
            plans,
        })
    }

    /// The compiled plans.
    pub fn plans(&self) -> &Plans {
        &self.plans
    }

    /// The decision variable's index.
    pub fn decision_var(&self) -> Option<usize> {
        self.decision_var
    }

    /// Back to slice 0.
    pub fn reset(&mut self) {
        self.t = 0;
        self.log_likelihood = 0.0;
    }

    /// Filtered marginals of every variable after the last step, indexed per variable as
    /// the plan's `indicator_offset` says.
    pub fn marginals(&self) -> &[f64] {
        &self.marginals
    }

    /// Filtered marginal of variable `v` after the last step.
    pub fn marginal(&self, v: usize) -> &[f64] {
        let off = &self.plans.transition.indicator_offset;
        let start = off[v] as usize;
        let end = off.get(v + 1).map_or(self.marginals.len(), |&o| o as usize);
        &self.marginals[start..end]
    }

    /// The belief over the interface after the last step.
    pub fn belief(&self) -> &[f64] {
        &self.belief
    }

    fn filter(&mut self) -> Filter<'_> {
        let pred = (!self.prediction_map.is_empty())
            .then(|| Prediction { matrix: &self.prediction_map, n_states: self.prediction.len() });
        let mem = Memory {
            values: &mut self.values,
            adjoint: &mut self.adjoint,
            indicators: &mut self.indicators,
            belief: &mut self.belief,
            marginals: &mut self.marginals,
            prediction: &mut self.prediction,
        };
        Filter::resume(
            plan_ref(&self.plans.initial, &self.params[0]),
            plan_ref(&self.plans.transition, &self.params[1]),
            pred,
            mem,
            self.t,
            self.log_likelihood,
        )
        .expect("the engine's own plans fit its storage")
    }

    /// The decision function (absent for a bare network).
    pub fn decider(&self) -> Option<&Decider> {
        self.decider.as_ref()
    }

    /// The largest consistent part of an impossible slice's evidence, into `kept`: the
    /// declared failure observations first (in declared order), then every other
    /// observation in variable order, each kept when the evidence kept so far stays
    /// possible. So a failure that is possible on its own is never dropped.
    fn keep_consistent(&mut self, evidence: &[Option<u16>], kept: &mut [Option<u16>]) -> Result<(), StepError> {
        kept.iter_mut().for_each(|k| *k = None);
        let failures = self.failures.len();
        for k in 0..failures + evidence.len() {
            let v = k.checked_sub(failures).unwrap_or_else(|| self.failures[k].0);
            let Some(obs) = evidence.get(v).copied().flatten() else { continue };
            if k < failures && obs != self.failures[k].1 {
                continue;
            }
            if kept.get(v).copied().flatten().is_some() {
                continue;
            }
            kept[v] = Some(obs);
            if !self.filter().possible(kept)? {
                kept[v] = None;
            }
        }
        Ok(())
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
        let mut fail_safe = None;
        let mut filter = self.filter();
        let summary = match filter.step(evidence) {
            Ok(s) => s,
            Err(StepError::ImpossibleEvidence) => {
                fail_safe = Some(FailSafe::ImpossibleEvidence);
                let mut kept = std::mem::take(&mut self.kept);
                let res = self.keep_consistent(evidence, &mut kept).and_then(|()| self.filter().step(&kept));
                self.kept = kept;
                let mut s = res?;
                s.p_evidence = 0.0;
                s
            }
            Err(e) => return Err(e),
        };
        self.t = summary.t + 1;
        self.log_likelihood = if fail_safe.is_some() { f64::NEG_INFINITY } else { summary.log_likelihood };
        let argmax = match self.decision_var {
            Some(d) => {
                let start = self.plans.transition.indicator_offset[d] as usize;
                let post = &self.marginals[start..start + self.priority.len()];
                rank(post, &self.priority, &mut self.ranking)
            }
            None => None,
        };
        let choice = match &mut self.decider {
            Some(dec) => {
                let start = self.decision_var.map_or(0, |d| self.plans.transition.indicator_offset[d] as usize);
                let post = &self.marginals[start..start + self.priority.len()];
                dec.decide(evidence, post, argmax, fail_safe.is_some(), mcdm_evidence)
            }
            None => Choice { scenario: argmax, rule: None, fallback_from: None, placement: None },
        };
        self.last = Last { p_evidence: summary.p_evidence, argmax, choice, fail_safe };
        Ok(())
    }

    /// The last slice's outcome (slice 0 before any slice ran is all zeros).
    pub fn last(&self) -> Step<'_> {
        let posterior = match self.decision_var {
            Some(d) => {
                let start = self.plans.transition.indicator_offset[d] as usize;
                &self.marginals[start..start + self.priority.len()]
            }
            None => &[][..],
        };
        let alternatives = match (&self.decider, self.last.choice.scenario) {
            (Some(dec), Some(s)) => dec.alternatives(s),
            _ => &[][..],
        };
        Step {
            t: self.t.saturating_sub(1),
            p_evidence: self.last.p_evidence,
            log_likelihood: self.log_likelihood,
            posterior,
            prediction: &self.prediction,
            ranking: &self.ranking,
            argmax: self.last.argmax,
            choice: self.last.choice,
            alternatives,
            fail_safe: self.last.fail_safe,
        }
    }
}
