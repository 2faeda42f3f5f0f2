//! Exact queries on a static network through its compiled plan: P(e) and every marginal,
//! from one forward and one backward pass, with storage allocated once per network.

use crate::compile::{Plan, SliceKind, compile};
use crate::model::Network;

/// Why a query has no answer.
#[derive(Clone, Debug, PartialEq)]
pub enum QueryError {
    /// The evidence has probability 0 under the model.
    ImpossibleEvidence,
    /// The plan is corrupt or the storage is short (a bug, reported rather than panicking).
    Eval(crate::compiled::EvalError),
}

impl std::fmt::Display for QueryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            QueryError::ImpossibleEvidence => write!(f, "the evidence has probability 0 under the network"),
            QueryError::Eval(e) => write!(f, "evaluation failed: {e:?}"),
        }
    }
}

/// P(e) and the marginals P(X = s | e), per variable and state.
#[derive(Clone, Debug, PartialEq)]
pub struct Posterior {
    /// P(e).
    pub p_evidence: f64,
    /// Per variable, per state.
    pub marginals: Vec<Vec<f64>>,
}

/// A compiled static network with its evaluation storage.
pub struct StaticEngine {
    plan: Plan,
    params: Vec<f64>,
    indicators: Vec<f64>,
    values: Vec<f64>,
    adjoint: Vec<f64>,
    marginals: Vec<f64>,
    cards: Vec<usize>,
}

impl StaticEngine {
    /// Compiles `net` (its per-slice CPTs, ignoring any temporal structure).
    pub fn new(net: &Network) -> StaticEngine {
        let plan = compile(net, SliceKind::Static);
        let n = plan.nodes.len();
        StaticEngine {
            params: plan.param_values(),
            indicators: vec![1.0; plan.indicator_node.len()],
            values: vec![0.0; n],
            adjoint: vec![0.0; n],
            marginals: vec![0.0; plan.indicator_node.len()],
            cards: net.vars.iter().map(|v| v.states.len()).collect(),
            plan,
        }
    }

    /// The compiled plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Answers one query; `evidence[v]` is the observed state of variable `v`, if any.
    pub fn query(&mut self, evidence: &[Option<usize>]) -> Result<Posterior, QueryError> {
        let p_e = self.evaluate(evidence)?;
        let marginals = (0..self.cards.len()).map(|v| self.marginal(v).to_vec()).collect();
        Ok(Posterior { p_evidence: p_e, marginals })
    }

    /// Answers one query into the engine's own storage, allocating nothing: returns P(e);
    /// `marginal(v)` then holds P(v | e).
    pub fn evaluate(&mut self, evidence: &[Option<usize>]) -> Result<f64, QueryError> {
        for (v, &card) in self.cards.iter().enumerate() {
            let off = self.plan.indicator_offset[v] as usize;
            let obs = evidence.get(v).copied().flatten();
            for s in 0..card {
                self.indicators[off + s] = if obs.is_none_or(|o| o == s) { 1.0 } else { 0.0 };
            }
        }
        self.plan
            .eval_f64(&self.params, &self.indicators, &[], &mut self.values, &mut self.adjoint)
            .map_err(QueryError::Eval)?;
        let p_e = self.values[self.plan.root as usize];
        if p_e <= 0.0 || !p_e.is_finite() {
            return Err(QueryError::ImpossibleEvidence);
        }
        for (k, node) in self.plan.indicator_node.iter().enumerate() {
            let joint = node.map_or(0.0, |n| self.adjoint[n as usize] * self.indicators[k]);
            self.marginals[k] = joint / p_e;
        }
        Ok(p_e)
    }

    /// P(v = s | e) per state after the last `evaluate`.
    pub fn marginal(&self, v: usize) -> &[f64] {
        let off = self.plan.indicator_offset[v] as usize;
        &self.marginals[off..off + self.cards[v]]
    }
}
