//! Exact queries on a static network through its compiled plan: P(e) and every marginal,
//! from one forward and one backward pass, with storage allocated once per network.

use crate::compile::factor::{self, FactorPlan};
use crate::compile::{Plan, SliceKind, compile, order};
use crate::model::Network;

/// Why a query has no answer.
#[derive(Clone, Debug, PartialEq)]
pub enum QueryError {
    /// The evidence has probability 0 under the model.
    ImpossibleEvidence,
    /// The plan is corrupt or the storage is short (a bug, reported rather than panicking).
    Eval(crate::compiled::EvalError),
}

impl std::error::Error for QueryError {}

impl std::fmt::Display for QueryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            QueryError::ImpossibleEvidence => write!(f, "the evidence has probability 0 under the network"),
            QueryError::Eval(e) => write!(f, "evaluation failed: {e}"),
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

/// Which plan form answers the queries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanForm {
    /// The documented size rule: the scalar circuit up to `CIRCUIT_MAX_ENTRIES` clique
    /// entries, the factor plan above.
    Auto,
    /// The scalar circuit (one node per product of table entries).
    Circuit,
    /// Dense tables over index maps (`compile::factor`).
    Factor,
}

/// The largest elimination (total clique entries, `compile::order::Order::clique_entries`)
/// compiled to a scalar circuit under `PlanForm::Auto`. Up to here a circuit's per-query
/// speed wins and its size (a few nodes per entry) stays in the megabytes; above it the
/// circuit's build time and memory grow with the entries while the factor plan stores only
/// the messages.
pub const CIRCUIT_MAX_ENTRIES: u128 = 1 << 16;

/// The default limit on total clique entries (`--max-entries` raises it): about 2 x 10^9,
/// seconds a query on the factor plan.
pub const DEFAULT_MAX_ENTRIES: u128 = 1 << 31;

/// Why a network is not compiled.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TooLarge {
    /// A lower bound on the total clique entries of the best order found: the search of
    /// each order stops once it passes the limit.
    pub estimate: u128,
    /// The limit.
    pub limit: u128,
    /// The largest clique of that order so far, as entries.
    pub largest: u128,
    /// The limit is `FACTOR_MAX_TABLE`, on one clique, not `--max-entries` on the total.
    pub per_table: bool,
}

impl std::error::Error for TooLarge {}

/// The most entries one clique of the factor plan may have: it indexes a block's entries
/// within a table in 32 bits (a table that size is already 32 GiB of f64).
pub const FACTOR_MAX_TABLE: u128 = 1 << 32;

impl std::fmt::Display for TooLarge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.per_table {
            return write!(
                f,
                "the network's elimination needs a clique of {} entries; the factor plan's limit is {} entries a clique",
                self.largest, self.limit
            );
        }
        write!(
            f,
            "the network's elimination needs more than {} clique entries (a clique of {} so far), \
             the limit is {}; `--max-entries N` raises it",
            self.estimate, self.largest, self.limit
        )
    }
}

// One per engine, never in a collection: the size of the circuit variant costs nothing.
#[allow(clippy::large_enum_variant)]
enum Form {
    Circuit {
        plan: Plan,
        params: Vec<f64>,
        indicators: Vec<f64>,
        values: Vec<f64>,
        adjoint: Vec<f64>,
        marginals: Vec<f64>,
    },
    Factor(Box<FactorPlan>),
}

/// A compiled static network with its evaluation storage.
pub struct StaticEngine {
    form: Form,
    cards: Vec<usize>,
}

/// The deterministic elimination order of `net`'s static slice, or `TooLarge` once its
/// clique entries pass `max_entries` (the search stops there, so nothing large is built):
/// the size check of a scalar circuit, which follows that order (`sortie plan`; the
/// engine's `with_form` also tries seeded orders for the factor form).
pub fn order_within(net: &Network, max_entries: u128) -> Result<order::Order, TooLarge> {
    let cards: Vec<usize> = net.vars.iter().map(|v| v.states.len()).collect();
    let quick = order::bounded(&factor::scopes(net), &cards, &[], None, max_entries);
    if quick.cut_short {
        return Err(TooLarge {
            estimate: quick.clique_entries,
            limit: max_entries,
            largest: quick.largest_clique,
            per_table: false,
        });
    }
    Ok(quick)
}

impl StaticEngine {
    /// Compiles `net` (its per-slice CPTs, ignoring any temporal structure) in the form the
    /// size rule picks, with no size limit.
    pub fn new(net: &Network) -> StaticEngine {
        match StaticEngine::with_form(net, PlanForm::Auto, u128::MAX) {
            Ok(e) => e,
            Err(_) => unreachable!("no limit"),
        }
    }

    /// Compiles `net` in `form`, refusing an elimination above `max_entries` clique entries
    /// before any table or node is allocated.
    pub fn with_form(net: &Network, form: PlanForm, max_entries: u128) -> Result<StaticEngine, TooLarge> {
        let cards: Vec<usize> = net.vars.iter().map(|v| v.states.len()).collect();
        let quick = order::bounded(&factor::scopes(net), &cards, &[], None, max_entries);
        let small = !quick.cut_short && quick.clique_entries <= CIRCUIT_MAX_ENTRIES;
        let circuit = match form {
            PlanForm::Circuit => true,
            PlanForm::Factor => false,
            PlanForm::Auto => small,
        };
        // The circuit follows the deterministic order; the factor plan the best of a few.
        let chosen = if circuit || small { quick } else { factor::improve(net, quick, max_entries) };
        if chosen.cut_short {
            return Err(TooLarge {
                estimate: chosen.clique_entries,
                limit: max_entries,
                largest: chosen.largest_clique,
                per_table: false,
            });
        }
        if !circuit && chosen.largest_clique > FACTOR_MAX_TABLE {
            return Err(TooLarge {
                estimate: chosen.clique_entries,
                limit: FACTOR_MAX_TABLE,
                largest: chosen.largest_clique,
                per_table: true,
            });
        }
        let form = if circuit {
            let plan = compile(net, SliceKind::Static);
            let n = plan.nodes.len();
            Form::Circuit {
                params: plan.param_values(),
                indicators: vec![1.0; plan.indicator_node.len()],
                values: vec![0.0; n],
                adjoint: vec![0.0; n],
                marginals: vec![0.0; plan.indicator_node.len()],
                plan,
            }
        } else {
            Form::Factor(Box::new(FactorPlan::new(net, chosen)))
        };
        Ok(StaticEngine { form, cards })
    }

    /// The compiled circuit, when the engine runs one.
    pub fn plan(&self) -> Option<&Plan> {
        match &self.form {
            Form::Circuit { plan, .. } => Some(plan),
            Form::Factor(_) => None,
        }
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
        let (plan, params, indicators, values, adjoint, marginals) = match &mut self.form {
            Form::Factor(f) => {
                let p_e = f.evaluate(evidence);
                return if p_e > 0.0 { Ok(p_e) } else { Err(QueryError::ImpossibleEvidence) };
            }
            Form::Circuit { plan, params, indicators, values, adjoint, marginals } => {
                (plan, params, indicators, values, adjoint, marginals)
            }
        };
        for (v, &card) in self.cards.iter().enumerate() {
            let off = plan.indicator_offset[v] as usize;
            let obs = evidence.get(v).copied().flatten();
            for s in 0..card {
                indicators[off + s] = if obs.is_none_or(|o| o == s) { 1.0 } else { 0.0 };
            }
        }
        plan.eval_f64(params, indicators, &[], values, adjoint).map_err(QueryError::Eval)?;
        let p_e = values[plan.root as usize];
        if p_e <= 0.0 || !p_e.is_finite() {
            return Err(QueryError::ImpossibleEvidence);
        }
        for (k, node) in plan.indicator_node.iter().enumerate() {
            let joint = node.map_or(0.0, |n| adjoint[n as usize] * indicators[k]);
            marginals[k] = joint / p_e;
        }
        Ok(p_e)
    }

    /// P(v = s | e) per state after the last `evaluate`.
    pub fn marginal(&self, v: usize) -> &[f64] {
        match &self.form {
            Form::Factor(f) => f.marginal(v),
            Form::Circuit { plan, marginals, .. } => {
                let off = plan.indicator_offset[v] as usize;
                &marginals[off..off + self.cards[v]]
            }
        }
    }
}
