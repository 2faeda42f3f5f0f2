//! Exact forward filtering, one slice at a time, over caller-provided storage.
//!
//! The belief is the joint distribution over the interface (the variables with arcs into
//! the next slice), carried as a normalised vector. A slice runs the plan forward with the
//! belief and the evidence indicators as inputs, divides the interface outputs by the root
//! (P(e_t | e_0..t-1)) to get the next belief, and runs the adjoint pass for the filtered
//! marginals of every variable. Normalising every slice keeps the numbers in [0, 1]; the
//! likelihood is accumulated as a sum of logarithms, so nothing drifts or underflows over
//! a long mission.
//!
//! Nothing here allocates or panics: every size is checked once by `Filter::new`, and
//! evidence is checked per slice.

use super::{ABSENT, EvalError, Inputs, Node, Real, backward, forward};

/// A plan as the core reads it: borrowed tables, owned elsewhere (a host `Plan`, or data
/// decoded into static storage onboard).
#[derive(Clone, Copy, Debug)]
pub struct PlanRef<'a, T = f64> {
    /// The circuit, in topological order.
    pub nodes: &'a [Node],
    /// One value per parameter.
    pub params: &'a [T],
    /// Per variable, the index of its first indicator.
    pub indicator_offset: &'a [u32],
    /// Per indicator, its node, or `ABSENT` when the indicator does not occur in the circuit.
    pub indicator_node: &'a [u32],
    /// Number of belief inputs.
    pub n_belief: u32,
    /// One node per output state.
    pub outputs: &'a [u32],
    /// The sum of the outputs.
    pub root: u32,
}

impl<T> PlanRef<'_, T> {
    /// Number of indicators.
    pub fn n_indicators(&self) -> usize {
        self.indicator_node.len()
    }

    /// The indicators of variable `v`: first index and count.
    pub fn indicators_of(&self, v: usize) -> Option<(usize, usize)> {
        let start = *self.indicator_offset.get(v)? as usize;
        let end = self.indicator_offset.get(v + 1).map_or(self.n_indicators(), |&o| o as usize);
        Some((start, end.checked_sub(start)?))
    }
}

/// The one-step prediction as the linear map it is: with no evidence in slice t+1,
/// P(var_t+1 = d | e_0..t) = sum_i matrix[d][i] * belief_t[i]. The host tabulates it once
/// from the prediction plan (one evaluation per interface state), which turns a circuit
/// walk per slice into a small dense product.
#[derive(Clone, Copy, Debug)]
pub struct Prediction<'a, T = f64> {
    /// Row-major, `n_states` rows of `belief.len()` columns.
    pub matrix: &'a [T],
    /// States of the predicted variable.
    pub n_states: usize,
}

/// Why a slice could not be filtered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepError {
    /// The plan or the storage is inconsistent (reported by `Filter::new` or evaluation).
    Eval(EvalError),
    /// The evidence vector does not have one entry per variable.
    EvidenceLength,
    /// Variable `var` was given a state it does not have.
    NoSuchState {
        /// The variable's index.
        var: u32,
    },
    /// The evidence has probability 0 given the history: the model rules it out.
    ImpossibleEvidence,
    /// A value became NaN or infinite (a corrupt parameter table).
    NotFinite,
}

impl core::fmt::Display for StepError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            StepError::Eval(e) => write!(f, "the slice could not be evaluated: {e}"),
            StepError::EvidenceLength => f.write_str("the evidence does not have one entry per variable"),
            StepError::NoSuchState { var } => write!(f, "variable {var} was given a state it does not have"),
            StepError::ImpossibleEvidence => f.write_str("the evidence has probability 0 given the history"),
            StepError::NotFinite => f.write_str("a value became NaN or infinite (a corrupt parameter table)"),
        }
    }
}

impl core::error::Error for StepError {}

impl From<EvalError> for StepError {
    fn from(e: EvalError) -> StepError {
        StepError::Eval(e)
    }
}

/// The storage a filter works in, all caller-provided.
#[derive(Debug)]
pub struct Memory<'a, T = f64> {
    /// Node values; at least the largest plan's node count.
    pub values: &'a mut [T],
    /// Node adjoints; same size as `values`.
    pub adjoint: &'a mut [T],
    /// One entry per indicator.
    pub indicators: &'a mut [T],
    /// The belief over the interface; its length is the transition plan's `n_belief`.
    pub belief: &'a mut [T],
    /// Filtered marginals, one entry per indicator (variable `v`, state `s` at
    /// `indicator_offset[v] + s`).
    pub marginals: &'a mut [T],
    /// The one-step prediction, one entry per state of the predicted variable.
    pub prediction: &'a mut [T],
}

/// What a slice produced besides the storage it updated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliceSummary<T = f64> {
    /// The slice index (0 for the first slice).
    pub t: u64,
    /// P(e_t | e_0..t-1).
    pub p_evidence: T,
    /// ln P(e_0..t).
    pub log_likelihood: f64,
}

/// A forward filter over borrowed plans and storage.
#[derive(Debug)]
pub struct Filter<'a, T = f64> {
    initial: PlanRef<'a, T>,
    transition: PlanRef<'a, T>,
    prediction: Option<Prediction<'a, T>>,
    mem: Memory<'a, T>,
    t: u64,
    log_likelihood: f64,
}

/// Storage sizes, checked once. Everything else `step` reads through checked accesses
/// that report `MalformedPlan`, so constructing a filter per slice costs nothing.
fn check_plan<T>(p: &PlanRef<'_, T>, mem: &Memory<'_, T>) -> Result<(), EvalError> {
    let n = p.nodes.len();
    if mem.values.len() < n || mem.adjoint.len() < n {
        return Err(EvalError::StorageTooSmall);
    }
    Ok(())
}

const MALFORMED: StepError = StepError::Eval(EvalError::MalformedPlan);

impl<'a, T: Real> Filter<'a, T> {
    /// A filter at slice 0. Checks every plan against the storage once, so that `step`
    /// can only fail on its evidence.
    pub fn new(
        initial: PlanRef<'a, T>,
        transition: PlanRef<'a, T>,
        prediction: Option<Prediction<'a, T>>,
        mem: Memory<'a, T>,
    ) -> Result<Filter<'a, T>, StepError> {
        for p in [&initial, &transition] {
            check_plan(p, &mem)?;
        }
        let n_interface = initial.outputs.len();
        let n_ind = transition.n_indicators();
        let consistent = transition.outputs.len() == n_interface
            && (transition.n_belief as usize == n_interface || (transition.n_belief == 0 && n_interface == 1))
            && initial.n_belief == 0
            && initial.indicator_offset == transition.indicator_offset
            && initial.n_indicators() == n_ind
            && prediction.is_none_or(|p| p.matrix.len() == p.n_states * n_interface);
        if !consistent {
            return Err(StepError::Eval(EvalError::MalformedPlan));
        }
        let n_pred = prediction.map_or(0, |p| p.n_states);
        if mem.belief.len() < n_interface
            || mem.indicators.len() < n_ind
            || mem.marginals.len() < n_ind
            || mem.prediction.len() < n_pred
        {
            return Err(StepError::Eval(EvalError::StorageTooSmall));
        }
        Ok(Filter { initial, transition, prediction, mem, t: 0, log_likelihood: 0.0 })
    }

    /// A filter that continues at slice `t` with the belief already in `mem` and the
    /// log-likelihood so far (a host engine keeps these between slices). Same checks as `new`.
    pub fn resume(
        initial: PlanRef<'a, T>,
        transition: PlanRef<'a, T>,
        prediction: Option<Prediction<'a, T>>,
        mem: Memory<'a, T>,
        t: u64,
        log_likelihood: f64,
    ) -> Result<Filter<'a, T>, StepError> {
        let mut f = Filter::new(initial, transition, prediction, mem)?;
        f.t = t;
        f.log_likelihood = log_likelihood;
        Ok(f)
    }

    /// Back to slice 0 (the storage is kept).
    pub fn reset(&mut self) {
        self.t = 0;
        self.log_likelihood = 0.0;
    }

    /// The next slice's index.
    pub fn t(&self) -> u64 {
        self.t
    }

    /// ln P(e_0..t) so far.
    pub fn log_likelihood(&self) -> f64 {
        self.log_likelihood
    }

    /// The current belief over the interface.
    pub fn belief(&self) -> &[T] {
        &self.mem.belief[..self.initial.outputs.len()]
    }

    /// The filtered marginals after the last slice, indexed like the indicators.
    pub fn marginals(&self) -> &[T] {
        &self.mem.marginals[..self.transition.n_indicators()]
    }

    /// Marginal of variable `v` after the last slice (empty if `v` is out of range).
    pub fn marginal(&self, v: usize) -> &[T] {
        self.transition.indicators_of(v).and_then(|(off, card)| self.mem.marginals.get(off..off + card)).unwrap_or(&[])
    }

    /// P(var_t+1 | e_0..t) after the last slice (empty without a prediction plan).
    pub fn prediction(&self) -> &[T] {
        &self.mem.prediction[..self.prediction.map_or(0, |p| p.n_states)]
    }

    /// Filters one slice. `evidence[v]` is the observed state of variable `v`, if any.
    /// On an evidence error (`EvidenceLength`, `NoSuchState`, `ImpossibleEvidence`) the
    /// filter is unchanged (same slice, same belief), so the caller can decide what to do
    /// (the host engine fails safe and retries without the evidence). A corrupt plan is
    /// reported as `MalformedPlan`, never a panic, but may leave the belief half written.
    pub fn step(&mut self, evidence: &[Option<u16>]) -> Result<SliceSummary<T>, StepError> {
        let plan = self.plan();
        let mass = self.evidence_mass(evidence)?;
        match mass {
            Mass::Linear(p_e) if p_e <= T::zero() => return Err(StepError::ImpossibleEvidence),
            Mass::Linear(_) => backward(plan.nodes, plan.root, self.mem.values, self.mem.adjoint)?,
            // The log passes have run already (`evidence_mass`).
            Mass::Ln(_) => {}
        }
        // `conclude` reads the passes through accessors (a batch of lanes passes its own).
        let values = core::mem::take(&mut self.mem.values);
        let adjoint = core::mem::take(&mut self.mem.adjoint);
        let summary = match mass {
            Mass::Linear(p_e) => self.conclude(p_e, |n| adjoint.get(n).copied(), |n| values.get(n).copied()),
            // Log values and adjoints normalised by ln P(e) are the linear pass's quotients,
            // so `conclude` divides by one; the likelihood takes ln P(e) itself.
            Mass::Ln(ln_p) => match (T::as_f64(&*values), T::as_f64(&*adjoint)) {
                (Some(v), Some(a)) => {
                    let scaled = |xs: &[f64], n: usize| xs.get(n).map(|&x| T::from_f64(libm::exp(x - ln_p)));
                    self.conclude(T::one(), |n| scaled(a, n), |n| scaled(v, n)).map(|s| {
                        self.log_likelihood += ln_p;
                        SliceSummary {
                            p_evidence: T::from_f64(libm::exp(ln_p)),
                            log_likelihood: self.log_likelihood,
                            ..s
                        }
                    })
                }
                _ => Err(MALFORMED),
            },
        };
        self.mem.values = values;
        self.mem.adjoint = adjoint;
        summary
    }

    /// The plan of the next slice (the initial one at slice 0).
    pub fn plan(&self) -> PlanRef<'a, T> {
        if self.t == 0 { self.initial } else { self.transition }
    }

    /// Finishes a slice whose passes have run, given P(e) (above 0) and the node adjoints
    /// and values by index: the marginals (from the indicators in storage), the belief,
    /// the prediction and the likelihood, then the next slice. `step` passes its own
    /// storage; a batch evaluating several missions at once passes one lane's.
    pub fn conclude(
        &mut self,
        p_e: T,
        adjoint: impl Fn(usize) -> Option<T>,
        value: impl Fn(usize) -> Option<T>,
    ) -> Result<SliceSummary<T>, StepError> {
        let plan = self.plan();
        // One division per slice; every normalisation below multiplies by it.
        let inv = T::one().div(p_e);
        let n_ind = plan.n_indicators();
        if self.mem.marginals.len() < n_ind || self.mem.indicators.len() < n_ind {
            return Err(MALFORMED);
        }
        for (k, &node) in plan.indicator_node.iter().enumerate() {
            let adjoint = match node {
                ABSENT => T::zero(),
                n => adjoint(n as usize).ok_or(MALFORMED)?,
            };
            self.mem.marginals[k] = adjoint.mul(self.mem.indicators[k]).mul(inv).at_most_one();
        }
        // The belief is written last: the forward pass read the old one.
        if self.mem.belief.len() < plan.outputs.len() {
            return Err(MALFORMED);
        }
        for (b, &o) in self.mem.belief.iter_mut().zip(plan.outputs) {
            *b = value(o as usize).ok_or(MALFORMED)?.mul(inv);
        }
        if let Some(pred) = self.prediction {
            let n = plan.outputs.len();
            let belief = &self.mem.belief[..n];
            let mut mass = T::zero();
            for (x, row) in self.mem.prediction.iter_mut().zip(pred.matrix.chunks_exact(n)) {
                *x = row.iter().zip(belief).fold(T::zero(), |acc, (m, b)| acc.add(m.mul(*b)));
                mass = mass.add(*x);
            }
            // The rows of the map sum to 1 per interface state; dividing removes rounding.
            if mass > T::zero() {
                for x in &mut self.mem.prediction[..pred.n_states] {
                    *x = x.div(mass);
                }
            }
        }
        self.log_likelihood += p_e.ln();
        let t = self.t;
        self.t += 1;
        Ok(SliceSummary { t, p_evidence: p_e, log_likelihood: self.log_likelihood })
    }

    /// Sets the indicators in storage for `evidence` against the next slice's plan (1 for
    /// every state of an unobserved variable, else 1 for the observed state and 0 for the
    /// rest) and returns them.
    pub fn set_indicators(&mut self, evidence: &[Option<u16>]) -> Result<&[T], StepError> {
        let plan = self.plan();
        let n_vars = plan.indicator_offset.len();
        if evidence.len() != n_vars {
            return Err(StepError::EvidenceLength);
        }
        for (v, obs) in evidence.iter().enumerate() {
            let (off, card) = plan.indicators_of(v).ok_or(MALFORMED)?;
            if obs.is_some_and(|s| s as usize >= card) {
                return Err(StepError::NoSuchState { var: v as u32 });
            }
            let slots = self.mem.indicators.get_mut(off..off + card).ok_or(MALFORMED)?;
            for (s, x) in slots.iter_mut().enumerate() {
                *x = if obs.is_none_or(|o| o as usize == s) { T::one() } else { T::zero() };
            }
        }
        Ok(&self.mem.indicators[..plan.n_indicators()])
    }

    /// Whether `evidence` has probability above 0 given the history, without filtering:
    /// the belief, the marginals and the slice count are left as they are (the node values
    /// and indicators are scratch). The fail-safe uses it to keep what evidence it can.
    pub fn possible(&mut self, evidence: &[Option<u16>]) -> Result<bool, StepError> {
        Ok(match self.evidence_mass(evidence)? {
            Mass::Linear(p) => p > T::zero(),
            Mass::Ln(_) => true,
        })
    }

    /// Sets the indicators for `evidence` and runs the plan forward: P(e_t | history).
    /// Below what the linear pass carries, the slice is run again in the log domain
    /// (where the number type has one), which leaves the log passes in storage.
    fn evidence_mass(&mut self, evidence: &[Option<u16>]) -> Result<Mass<T>, StepError> {
        let plan = self.plan();
        self.set_indicators(evidence)?;
        let belief: &[T] =
            if self.t == 0 { &[] } else { self.mem.belief.get(..plan.n_belief as usize).ok_or(MALFORMED)? };
        let inputs = Inputs { params: plan.params, indicators: &self.mem.indicators[..], belief };
        forward(plan.nodes, inputs, self.mem.values)?;
        let p_e = *self.mem.values.get(plan.root as usize).ok_or(MALFORMED)?;
        if !p_e.is_finite() {
            return Err(StepError::NotFinite);
        }
        if p_e.carried() {
            return Ok(Mass::Linear(p_e));
        }
        let n_belief = if self.t == 0 { 0 } else { plan.n_belief as usize };
        let (Some(values), Some(adjoint)) = (T::as_f64_mut(self.mem.values), T::as_f64_mut(self.mem.adjoint)) else {
            return Ok(Mass::Linear(p_e));
        };
        let params = T::as_f64(plan.params).ok_or(MALFORMED)?;
        let indicators = T::as_f64(&self.mem.indicators[..]).ok_or(MALFORMED)?;
        let belief = T::as_f64(self.mem.belief.get(..n_belief).ok_or(MALFORMED)?).ok_or(MALFORMED)?;
        let ln_p = super::ln::passes(plan.nodes, plan.root, Inputs { params, indicators, belief }, values, adjoint)?;
        if ln_p.is_nan() || ln_p == f64::INFINITY {
            return Err(StepError::NotFinite);
        }
        Ok(if ln_p == f64::NEG_INFINITY { Mass::Linear(T::zero()) } else { Mass::Ln(ln_p) })
    }
}

/// P(e_t | history) as the linear pass gave it, or its logarithm from the log domain.
#[derive(Clone, Copy, Debug)]
enum Mass<T> {
    Linear(T),
    Ln(f64),
}
