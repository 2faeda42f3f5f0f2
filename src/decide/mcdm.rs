//! Expected utility of placements from the spec's MCDM network, through the same compiled
//! plan machinery as the DBN: EU(D) = sum_j w_j sum_k u_j(k) P(C_j = k | D, scenario,
//! observed external factors) (MISSION-NOTES 3.1; never the paper's degenerate formula).
//!
//! The EU depends only on the scenario, the external evidence and the alternative, so
//! answers are memoised in a table allocated up front: after the first slice with a given
//! key, a lookup; before it, one exact query into preallocated storage. Nothing allocates.

use crate::infer::{QueryError, StaticEngine};
use crate::model::num::to_f64;
use crate::model::{Network, VarKind};

/// The largest memo table (entries); larger MCDMs are queried every time.
const MAX_MEMO: usize = 1 << 20;

struct Criterion {
    var: usize,
    weight: f64,
    utility: Vec<f64>,
}

fn criteria(net: &Network) -> Vec<Criterion> {
    net.vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.kind == VarKind::Criterion)
        .map(|(k, v)| Criterion {
            var: k,
            weight: v.weight.as_ref().map_or(0.0, to_f64),
            utility: v.utility.iter().map(to_f64).collect(),
        })
        .collect()
}

/// EU = sum_j w_j sum_k u_j(k) P(C_j = k | ...), over the engine's last query.
fn weighted_utility(criteria: &[Criterion], engine: &StaticEngine) -> f64 {
    criteria
        .iter()
        .map(|c| c.weight * c.utility.iter().zip(engine.marginal(c.var)).map(|(u, p)| u * p).sum::<f64>())
        .sum()
}

/// The EU of each state of `net`'s decision given `evidence` (indexed by variable; the
/// decision's entry is overwritten): an influence diagram read from a network file, which
/// has no scenario input. `None` without a decision variable or without criteria.
pub fn decision_utilities(net: &Network, evidence: &[Option<usize>]) -> Option<Result<Vec<f64>, QueryError>> {
    let d = net.decision()?;
    let criteria = criteria(net);
    if criteria.is_empty() {
        return None;
    }
    let mut engine = StaticEngine::new(net);
    let mut ev = evidence.to_vec();
    let mut out = Vec::new();
    for s in 0..net.vars[d].states.len() {
        ev[d] = Some(s);
        if let Err(e) = engine.evaluate(&ev) {
            return Some(Err(e));
        }
        out.push(weighted_utility(&criteria, &engine));
    }
    Some(Ok(out))
}

/// A compiled MCDM with its memo table.
pub struct Mcdm {
    engine: StaticEngine,
    input: usize,
    /// The placement decision; `None` when the placements are generated and told apart
    /// by derived criteria only.
    decision: Option<usize>,
    /// Per MCDM input state, and per MCDM variable, what the evidence vector holds.
    externals: Vec<usize>,
    cards: Vec<usize>,
    criteria: Vec<Criterion>,
    evidence: Vec<Option<usize>>,
    memo: Vec<f64>,
    n_codes: usize,
    n_alternatives: usize,
}

impl Mcdm {
    /// Compiles `net` (a validated MCDM: one input, at most one decision, weighted criteria).
    pub fn new(net: &Network) -> Option<Mcdm> {
        let input = net.vars.iter().position(|v| v.kind == VarKind::Input)?;
        let decision = net.decision();
        let externals: Vec<usize> = (0..net.vars.len()).filter(|&v| net.vars[v].kind == VarKind::External).collect();
        let criteria = criteria(net);
        let cards: Vec<usize> = net.vars.iter().map(|v| v.states.len()).collect();
        let n_codes = externals.iter().try_fold(1usize, |acc, &v| acc.checked_mul(cards[v] + 1));
        let n_inputs = cards[input];
        let n_alternatives = decision.map_or(1, |d| cards[d]);
        let size = n_codes.and_then(|c| c.checked_mul(n_inputs)).and_then(|c| c.checked_mul(n_alternatives));
        let memo = match size {
            Some(n) if n <= MAX_MEMO => vec![f64::NAN; n],
            _ => Vec::new(),
        };
        Some(Mcdm {
            engine: StaticEngine::new(net),
            input,
            decision,
            externals,
            evidence: vec![None; cards.len()],
            cards,
            criteria,
            memo,
            n_codes: n_codes.unwrap_or(0),
            n_alternatives,
        })
    }

    /// The MCDM's input variable (the scenario) and decision variable (the placement), if any.
    pub fn input_and_decision(&self) -> (usize, Option<usize>) {
        (self.input, self.decision)
    }

    /// EU of placement state `alternative` for input state `scenario`, given the external
    /// factors observed in `observed` (indexed by MCDM variable; only externals are read)
    /// and the alternative's derived levels `derived` ((MCDM variable, state), computed
    /// from its figures; such queries are not memoised, the alternative index does not
    /// determine them).
    pub fn expected_utility(
        &mut self,
        scenario: usize,
        observed: &[Option<u16>],
        alternative: usize,
        derived: &[(usize, usize)],
    ) -> Result<f64, QueryError> {
        let mut code = 0usize;
        for &v in &self.externals {
            let obs = observed.get(v).copied().flatten().filter(|&s| (s as usize) < self.cards[v]);
            code = code * (self.cards[v] + 1) + obs.map_or(0, |s| s as usize + 1);
        }
        let slot = if derived.is_empty() {
            (scenario * self.n_codes + code) * self.n_alternatives + alternative
        } else {
            usize::MAX
        };
        if let Some(&eu) = self.memo.get(slot).filter(|eu| !eu.is_nan()) {
            return Ok(eu);
        }
        self.evidence.iter_mut().for_each(|e| *e = None);
        for &v in &self.externals {
            self.evidence[v] = observed.get(v).copied().flatten().map(usize::from).filter(|&s| s < self.cards[v]);
        }
        self.evidence[self.input] = Some(scenario);
        if let Some(d) = self.decision {
            self.evidence[d] = Some(alternative);
        }
        for &(v, level) in derived {
            if let Some(e) = self.evidence.get_mut(v) {
                *e = Some(level);
            }
        }
        self.engine.evaluate(&self.evidence)?;
        let eu = weighted_utility(&self.criteria, &self.engine);
        if let Some(m) = self.memo.get_mut(slot) {
            *m = eu;
        }
        Ok(eu)
    }
}
