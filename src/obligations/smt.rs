//! The z3 backend of the decision claims: one QF_LRA query per slice kind and evidence.
//!
//! The belief entering the slice is a vector of real variables in the simplex over the
//! reachable support; the plan's nodes become terms (constants folded, so every product
//! has at most one belief-dependent side: the plan is linear in its belief); P(S = s, e)
//! is the root with the decision's indicators one-hot at s. The query asks for a belief
//! with P(e) > 0 at which the network's decision function (threshold rules in order, then
//! the argmax with ties to the more urgent priority) does, or does not, pick the target.
//! Every query can be printed as SMT-LIB2 with its `(check-sat)`.

use super::context::{Cx, Vertex};
use crate::compiled::Node;
use crate::model::Q;
use num_traits::{One, Zero};
use z3::ast::{Bool, Real};
use z3::{SatResult, Solver};

/// A node's value: a known rational, or a term linear in the belief.
#[derive(Clone)]
enum Term {
    Const(Q),
    Linear(Real),
}

fn real(q: &Q) -> Real {
    Real::from_rational_str(&q.numer().to_string(), &q.denom().to_string()).expect("a rational numeral")
}

impl Term {
    fn real(&self) -> Real {
        match self {
            Term::Const(q) => real(q),
            Term::Linear(r) => r.clone(),
        }
    }
    fn add(&self, o: &Term) -> Term {
        match (self, o) {
            (Term::Const(a), Term::Const(b)) => Term::Const(a + b),
            (Term::Const(c), t) | (t, Term::Const(c)) if c.is_zero() => t.clone(),
            _ => Term::Linear(self.real() + o.real()),
        }
    }
    fn mul(&self, o: &Term) -> Term {
        match (self, o) {
            (Term::Const(a), Term::Const(b)) => Term::Const(a * b),
            (Term::Const(c), _) | (_, Term::Const(c)) if c.is_zero() => Term::Const(Q::zero()),
            (Term::Const(c), t) | (t, Term::Const(c)) if c.is_one() => t.clone(),
            _ => Term::Linear(self.real() * o.real()),
        }
    }
}

/// The conjunction of `xs` (`true` when empty: z3 prints an empty `and` as a bare word).
fn all(xs: &[Bool]) -> Bool {
    if xs.is_empty() { Bool::from_bool(true) } else { Bool::and(xs) }
}

/// The disjunction of `xs` (`false` when empty).
fn any(xs: &[Bool]) -> Bool {
    if xs.is_empty() { Bool::from_bool(false) } else { Bool::or(xs) }
}

/// The answer to one query.
pub struct Answer {
    /// Sat: a belief exists (the claim's counterexample, or the witness asked for).
    pub sat: bool,
    /// z3 could not decide (it should not happen in linear real arithmetic; the claim is
    /// then `unknown`).
    pub unknown: bool,
    /// The belief z3 found (exact), for a sat transition query.
    pub belief: Option<Vec<Q>>,
    /// The query as SMT-LIB2.
    pub smt2: String,
    /// Number of assertions' top-level terms (a size figure for reports).
    pub size: usize,
}

/// A solver that leaves SIGINT to sortie: z3 by default installs its own handler while it
/// solves, which would swallow a Ctrl-C (the query returns `unknown` and the run goes on,
/// leaving the outputs the interrupt should have removed).
pub fn solver() -> Solver {
    let solver = Solver::new();
    let mut params = z3::Params::new();
    params.set_bool("ctrl_c", false);
    solver.set_params(&params);
    solver
}

/// Whether the network decides `target` (`wanted = true`) or something else
/// (`wanted = false`) at some belief of slice kind `at` with evidence `ev` and P(e) > 0.
pub fn query(cx: &Cx<'_>, at: Vertex, ev: &[Option<u16>], target: u16, wanted: bool) -> Answer {
    let solver = solver();
    let sp = cx.slice(at);
    let plan = &sp.plan;
    let mut belief: Vec<Term> = vec![Term::Const(Q::zero()); plan.n_belief as usize];
    let mut vars = Vec::new();
    if at != Vertex::Initial {
        for &i in &cx.support {
            let b = Real::new_const(format!("b{i}"));
            solver.assert(b.ge(Real::from_rational_str("0", "1").expect("0")));
            belief[i as usize] = Term::Linear(b.clone());
            vars.push((i, b));
        }
        let sum = vars.iter().map(|(_, b)| b.clone()).reduce(|a, b| a + b).unwrap_or_else(|| real(&Q::zero()));
        solver.assert(sum.eq(real(&Q::one())));
    }
    let eval = |only: Option<u16>| -> Real {
        let ind = cx.indicators::<bool>(plan, ev, only);
        let mut values: Vec<Term> = Vec::with_capacity(plan.nodes.len());
        for node in &plan.nodes {
            let t = match *node {
                Node::Zero => Term::Const(Q::zero()),
                Node::One => Term::Const(Q::one()),
                Node::Param(k) => Term::Const(sp.q[k as usize].clone()),
                Node::Indicator(k) => Term::Const(if ind[k as usize] { Q::one() } else { Q::zero() }),
                Node::Belief(k) => belief[k as usize].clone(),
                Node::Add(a, b) => values[a as usize].add(&values[b as usize]),
                Node::Mul(a, b) => values[a as usize].mul(&values[b as usize]),
            };
            values.push(t);
        }
        values[plan.root as usize].real()
    };
    let p: Vec<Real> = (0..cx.n_states() as u16).map(|s| eval(Some(s))).collect();
    let pe = eval(None);
    solver.assert(pe.gt(real(&Q::zero())));
    let fires: Vec<Bool> = cx.thresholds_q.iter().map(|(s, at)| p[*s as usize].ge(real(at) * pe.clone())).collect();
    // Decided by rule k: it fires and no earlier rule does.
    let by_rule = |k: usize| all(&fires[..k].iter().map(|f| f.not()).chain([fires[k].clone()]).collect::<Vec<_>>());
    let no_rule = all(&fires.iter().map(|f| f.not()).collect::<Vec<_>>());
    let precedes = |a: u16, b: u16| (cx.priority[a as usize], a) < (cx.priority[b as usize], b);
    let argmax = |s: u16| {
        let beats: Vec<Bool> = (0..cx.n_states() as u16)
            .filter(|&o| o != s)
            .map(|o| {
                let (x, y) = (&p[s as usize], &p[o as usize]);
                if precedes(s, o) { x.ge(y) } else { x.gt(y) }
            })
            .collect();
        all(&beats)
    };
    let rule_cases: Vec<Bool> = (0..fires.len()).filter(|&k| cx.thresholds_q[k].0 == target).map(by_rule).collect();
    let decides = any(&rule_cases.into_iter().chain([all(&[no_rule, argmax(target)])]).collect::<Vec<_>>());
    solver.assert(if wanted { decides } else { decides.not() });
    let smt2 = solver.to_smt2();
    let size = smt2.len();
    let result = solver.check();
    let (sat, unknown) = (result == SatResult::Sat, result == SatResult::Unknown);
    let belief = (sat && at != Vertex::Initial).then(|| {
        let mut b = vec![Q::zero(); plan.n_belief as usize];
        if let Some(model) = solver.get_model() {
            for (i, var) in &vars {
                b[*i as usize] =
                    model.eval(var, true).and_then(|v| parse_numeral(&v.to_string())).unwrap_or_else(Q::zero);
            }
        }
        b
    });
    Answer { sat, unknown, belief, smt2, size }
}

/// Parses z3's printed numerals: `3.0`, `(/ 1.0 3.0)`, `(- 2.0)`.
fn parse_numeral(text: &str) -> Option<Q> {
    let t = text.trim();
    if let Some(inner) = t.strip_prefix("(-").and_then(|r| r.strip_suffix(')')) {
        return parse_numeral(inner).map(|q| -q);
    }
    if let Some(inner) = t.strip_prefix("(/").and_then(|r| r.strip_suffix(')')) {
        let mut parts = inner.split_whitespace();
        let (n, d) = (parse_numeral(parts.next()?)?, parse_numeral(parts.next()?)?);
        return (!d.is_zero()).then(|| n / d);
    }
    crate::model::num::parse_decimal(t).ok()
}

#[cfg(test)]
mod tests {
    use super::parse_numeral;
    use crate::model::Q;

    #[test]
    fn numerals_parse_exactly() {
        assert_eq!(parse_numeral("(/ 1.0 3.0)"), Some(Q::new(1.into(), 3.into())));
        assert_eq!(parse_numeral("2.0"), Some(Q::from_integer(2.into())));
        assert_eq!(parse_numeral("(- (/ 1.0 2.0))"), Some(Q::new((-1).into(), 2.into())));
    }
}
