//! The factor-level plan of a static network: dense f64 tables multiplied and summed out
//! over index maps, in the elimination order of `order`, with a reverse pass that gives
//! every marginal. The scalar circuit stores one node per product of table entries, which
//! is the right form for a mission slice (fixed point, z3, HLS) and the wrong one for large
//! cliques; this form stores only the tables each step makes and iterates each clique on
//! the fly, so its memory is the CPTs plus the messages, and its time the clique entries.
//!
//! Evidence enters as an indicator table per variable (1 for the states consistent with it,
//! 0 otherwise), multiplied in like any factor; P(X = s, e) is then the derivative of P(e)
//! by the indicator of (X, s) times its value, read from the reverse pass, as the circuit's
//! adjoints give it. A query visits only the observed states of observed variables, so
//! every indicator it reads is 1: the passes never multiply by one, and an indicator's
//! adjoint is the product of the step's other inputs.

use super::order::{self, Order};
use crate::model::Network;
use crate::model::expand::expand;
use crate::model::num::to_f64;

/// How many seeded orders `FactorPlan::new` tries beside the deterministic one.
pub const ORDER_TRIES: u64 = 4;

/// A table: where its entries live in the value (and adjoint) storage.
#[derive(Clone, Debug)]
struct Table {
    offset: usize,
}

/// One step: the clique is the step's scope (mixed radix, last fastest) with the summed
/// variable innermost; the output table is indexed by the scope alone, so its index is the
/// clique's outer counter.
#[derive(Clone, Debug)]
struct Step {
    inputs: Vec<usize>,
    out: usize,
    /// Cards of the scope's digits.
    dims: Vec<usize>,
    /// Card of the summed variable (1 for the last step).
    inner: usize,
    /// Per input, its stride for each digit of `dims`.
    strides: Vec<Vec<usize>>,
    /// Per input, its stride for the summed variable.
    inner_strides: Vec<usize>,
    /// Per input, whether the reverse pass needs its adjoint (indicators and messages; a
    /// CPT's adjoint is never read).
    wants: Vec<bool>,
    /// The variable of each digit of `dims`, and the summed one.
    vars: Vec<usize>,
    var: Option<usize>,
    /// The output table's stride for each digit.
    out_strides: Vec<usize>,
    /// `strides` flattened digit-major (`dstrides[d * inputs + j]`), for the odometer.
    dstrides: Vec<usize>,
    /// Per input, its stride for the last digit (0 without digits), and for the one before
    /// it (0 with fewer than two): the two digits the passes loop over themselves.
    last_strides: Vec<usize>,
    second_strides: Vec<usize>,
    /// The output's stride for the digit before the last (0 with fewer than two).
    out_second: usize,
    /// The inputs that are not indicator tables. In a query's window every indicator an
    /// input reads is 1 (an observed variable's digit takes its observed state, an
    /// unobserved one's indicators are all 1), so the passes multiply these alone.
    factors: Vec<usize>,
    /// The inputs that are indicator tables: their adjoint is the whole product.
    indicators: Vec<usize>,
}

/// The part of a clique one query visits: an observed variable's digit takes its observed
/// state only. Every other entry has a zero indicator below it or above it, so its value
/// is never read and its adjoint is exactly 0 (the root is multilinear in the indicators):
/// skipping it is exact, and divides the work by the observed variables' cards.
struct Window<'a> {
    lo: &'a mut [usize],
    hi: &'a mut [usize],
    digits: &'a mut [usize],
    offsets: &'a mut [usize],
    out: usize,
    inner: (usize, usize),
}

impl Window<'_> {
    /// Puts the counter at the first visited entry of `step`'s clique.
    fn start(&mut self, step: &Step, tables: &[Table], obs: &[Option<usize>]) {
        for (d, &v) in step.vars.iter().enumerate() {
            (self.lo[d], self.hi[d]) = obs[v].map_or((0, step.dims[d]), |s| (s, s + 1));
            self.digits[d] = self.lo[d];
        }
        self.out = step.out_strides.iter().zip(&*self.lo).map(|(st, lo)| st * lo).sum();
        for (j, &k) in step.inputs.iter().enumerate() {
            let first: usize = step.strides[j].iter().zip(&*self.lo).map(|(st, lo)| st * lo).sum();
            self.offsets[j] = tables[k].offset + first;
        }
        self.inner = step.var.and_then(|v| obs[v]).map_or((0, step.inner), |s| (s, s + 1));
    }

    /// Moves the counter on by one visited block of the last two digits (which the passes
    /// loop over themselves); false past the last.
    fn advance_outer(&mut self, step: &Step) -> bool {
        let k = step.inputs.len();
        for d in (0..step.dims.len().saturating_sub(2)).rev() {
            let st = &step.dstrides[d * k..(d + 1) * k];
            self.digits[d] += 1;
            if self.digits[d] < self.hi[d] {
                for (off, st) in self.offsets.iter_mut().zip(st) {
                    *off += st;
                }
                self.out += step.out_strides[d];
                return true;
            }
            let span = self.hi[d] - 1 - self.lo[d];
            self.digits[d] = self.lo[d];
            for (off, st) in self.offsets.iter_mut().zip(st) {
                *off -= st * span;
            }
            self.out -= step.out_strides[d] * span;
        }
        false
    }

    /// How many states the last digit and the one before it visit (1 for a digit that is
    /// not there).
    fn spans(&self, step: &Step) -> (usize, usize) {
        let n = step.dims.len();
        let count = |d: usize| self.hi[d] - self.lo[d];
        match n {
            0 => (1, 1),
            1 => (1, count(0)),
            _ => (count(n - 2), count(n - 1)),
        }
    }
}

/// A compiled static network in factor form, with its storage.
pub struct FactorPlan {
    cards: Vec<usize>,
    tables: Vec<Table>,
    steps: Vec<Step>,
    values: Vec<f64>,
    adjoint: Vec<f64>,
    /// Per variable, the table of its indicators.
    indicator: Vec<usize>,
    marginals: Vec<f64>,
    marginal_offset: Vec<usize>,
    /// The elimination the plan follows.
    pub order: Order,
    scratch: Vec<f64>,
    counter: Counter,
    obs: Vec<Option<usize>>,
}

/// The storage of a `Window`, sized for the widest and deepest step.
struct Counter {
    offsets: Vec<usize>,
    digits: Vec<usize>,
    lo: Vec<usize>,
    hi: Vec<usize>,
}

impl Counter {
    fn window(&mut self, step: &Step) -> Window<'_> {
        let nd = step.dims.len();
        Window {
            lo: &mut self.lo[..nd],
            hi: &mut self.hi[..nd],
            digits: &mut self.digits[..nd],
            offsets: &mut self.offsets[..step.inputs.len()],
            out: 0,
            inner: (0, 0),
        }
    }
}

/// The initial factor scopes of `net`'s static slice: per variable its CPT (parents, then
/// the variable) where it has one, then per variable its indicators.
pub fn scopes(net: &Network) -> Vec<Vec<usize>> {
    let mut out = Vec::with_capacity(2 * net.vars.len());
    for v in 0..net.vars.len() {
        if let Some(cpt) = net.cpt_at_start(v) {
            let mut s: Vec<usize> = cpt.parents.iter().map(|p| p.var).collect();
            s.push(v);
            out.push(s);
        }
    }
    out.extend((0..net.vars.len()).map(|v| vec![v]));
    out
}

/// The best order a factor plan of `net` can follow, from the deterministic one already
/// searched (`first`): its table sizes are known before anything is allocated. The search
/// stops past `bound` clique entries (`Order::cut_short`).
pub fn improve(net: &Network, first: Order, bound: u128) -> Order {
    let cards: Vec<usize> = net.vars.iter().map(|v| v.states.len()).collect();
    order::improve(first, &scopes(net), &cards, &[], ORDER_TRIES, bound)
}

fn strides(scope: &[usize], cards: &[usize]) -> Vec<usize> {
    let mut s = vec![1; scope.len()];
    for k in (0..scope.len().saturating_sub(1)).rev() {
        s[k] = s[k + 1] * cards[scope[k + 1]];
    }
    s
}

impl FactorPlan {
    /// Compiles `net`'s static slice along `order` (from `improve`).
    pub fn new(net: &Network, order: Order) -> FactorPlan {
        let cards: Vec<usize> = net.vars.iter().map(|v| v.states.len()).collect();
        let mut scope_of: Vec<Vec<usize>> = scopes(net);
        let mut values = Vec::new();
        let mut tables = Vec::new();
        for (v, &card) in cards.iter().enumerate() {
            let Some(cpt) = net.cpt_at_start(v) else { continue };
            let offset = values.len();
            for row in &expand(net, cpt).row_of {
                match row {
                    Some(r) => values.extend(cpt.rows[*r].probs.iter().map(to_f64)),
                    // A valid model covers every configuration; an uncovered one is 0.
                    None => values.resize(values.len() + card, 0.0),
                }
            }
            tables.push(Table { offset });
        }
        let mut indicator = Vec::with_capacity(cards.len());
        for &c in &cards {
            indicator.push(tables.len());
            tables.push(Table { offset: values.len() });
            values.resize(values.len() + c, 1.0);
        }
        let n_initial = tables.len();
        let is_indicator = |k: usize| (n_initial - cards.len()..n_initial).contains(&k);
        let mut wants_adj: Vec<bool> = (0..n_initial).map(|k| k >= n_initial - cards.len()).collect();
        let mut steps = Vec::with_capacity(order.steps.len());
        let (mut widest, mut deepest) = (0, 0);
        for s in &order.steps {
            let dims: Vec<usize> = s.scope.iter().map(|&v| cards[v]).collect();
            let inner = s.var.map_or(1, |v| cards[v]);
            let len: usize = dims.iter().product();
            let out = tables.len();
            tables.push(Table { offset: values.len() });
            values.resize(values.len() + len, 0.0);
            wants_adj.push(true);
            scope_of.push(s.scope.clone());
            let mut st = Vec::with_capacity(s.inputs.len());
            let mut inner_st = Vec::with_capacity(s.inputs.len());
            for &k in &s.inputs {
                let sc = &scope_of[k];
                let own = strides(sc, &cards);
                let at = |v: usize| sc.iter().position(|&x| x == v).map_or(0, |p| own[p]);
                st.push(s.scope.iter().map(|&v| at(v)).collect());
                inner_st.push(s.var.map_or(0, at));
            }
            widest = widest.max(s.inputs.len());
            deepest = deepest.max(s.scope.len());
            let wants = s.inputs.iter().map(|&k| wants_adj[k]).collect();
            let nd = s.scope.len();
            let dstrides = (0..nd).flat_map(|d| st.iter().map(move |x: &Vec<usize>| x[d])).collect();
            let digit = |back: usize| -> Vec<usize> {
                st.iter().map(|x: &Vec<usize>| if nd < back { 0 } else { x[nd - back] }).collect()
            };
            let (last_strides, second_strides) = (digit(1), digit(2));
            let out_strides = strides(&s.scope, &cards);
            let out_second = if nd < 2 { 0 } else { out_strides[nd - 2] };
            let (indicators, factors): (Vec<usize>, Vec<usize>) =
                (0..s.inputs.len()).partition(|&j| is_indicator(s.inputs[j]));
            steps.push(Step {
                inputs: s.inputs.clone(),
                out,
                dims,
                inner,
                strides: st,
                inner_strides: inner_st,
                wants,
                vars: s.scope.clone(),
                var: s.var,
                out_strides,
                dstrides,
                last_strides,
                second_strides,
                out_second,
                factors,
                indicators,
            });
        }
        let mut marginal_offset = Vec::with_capacity(cards.len());
        let mut n = 0;
        for &c in &cards {
            marginal_offset.push(n);
            n += c;
        }
        FactorPlan {
            adjoint: vec![0.0; values.len()],
            values,
            tables,
            steps,
            indicator,
            marginals: vec![0.0; n],
            marginal_offset,
            order,
            scratch: vec![0.0; 2 * widest + 2],
            counter: Counter {
                offsets: vec![0; widest],
                digits: vec![0; deepest],
                lo: vec![0; deepest],
                hi: vec![0; deepest],
            },
            obs: vec![None; cards.len()],
            cards,
        }
    }

    /// Answers one query: returns P(e) (0 when the evidence is impossible); `marginal(v)`
    /// then holds P(v | e). Allocates nothing.
    pub fn evaluate(&mut self, evidence: &[Option<usize>]) -> f64 {
        // A state out of range is possible nowhere (and the passes assume every indicator
        // they read is 1).
        if self.cards.iter().zip(evidence).any(|(&card, e)| e.is_some_and(|s| s >= card)) {
            return 0.0;
        }
        for (v, &card) in self.cards.iter().enumerate() {
            let t = &self.tables[self.indicator[v]];
            let obs = evidence.get(v).copied().flatten();
            self.obs[v] = obs;
            for s in 0..card {
                self.values[t.offset + s] = if obs.is_none_or(|o| o == s) { 1.0 } else { 0.0 };
            }
        }
        for step in &self.steps {
            let mut w = self.counter.window(step);
            forward(step, &self.tables, &mut self.values, &mut w, &self.obs);
        }
        let root = self.tables[self.steps.last().map_or(0, |s| s.out)].offset;
        let p_e = self.values[root];
        if !(p_e > 0.0 && p_e.is_finite()) {
            return 0.0;
        }
        self.adjoint.iter_mut().for_each(|a| *a = 0.0);
        self.adjoint[root] = 1.0;
        for step in self.steps.iter().rev() {
            let mut w = self.counter.window(step);
            backward(step, &self.tables, &self.values, &mut self.adjoint, &mut self.scratch, &mut w, &self.obs);
        }
        for v in 0..self.cards.len() {
            let t = &self.tables[self.indicator[v]];
            for s in 0..self.cards[v] {
                let k = t.offset + s;
                self.marginals[self.marginal_offset[v] + s] = self.adjoint[k] * self.values[k] / p_e;
            }
        }
        p_e
    }

    /// P(v = s | e) per state after the last `evaluate`.
    pub fn marginal(&self, v: usize) -> &[f64] {
        let off = self.marginal_offset[v];
        &self.marginals[off..off + self.cards[v]]
    }
}

fn forward(step: &Step, tables: &[Table], values: &mut [f64], w: &mut Window<'_>, obs: &[Option<usize>]) {
    let base = tables[step.out].offset;
    w.start(step, tables, obs);
    let (f, ss, ls, is) = (&step.factors, &step.second_strides, &step.last_strides, &step.inner_strides);
    let (x0, x1) = w.inner;
    loop {
        let (count2, count) = w.spans(step);
        for u in 0..count2 {
            for t in 0..count {
                let mut acc = 0.0;
                // Two factors are the common step (a message and a CPT): no inner loop.
                if let [a, b] = f[..] {
                    let (pa, pb) = (w.offsets[a] + u * ss[a] + t * ls[a], w.offsets[b] + u * ss[b] + t * ls[b]);
                    for x in x0..x1 {
                        acc += values[pa + x * is[a]] * values[pb + x * is[b]];
                    }
                } else {
                    for x in x0..x1 {
                        let mut p = 1.0;
                        for &j in f {
                            p *= values[w.offsets[j] + u * ss[j] + t * ls[j] + x * is[j]];
                        }
                        acc += p;
                    }
                }
                // The output is indexed by the scope, last digit fastest (stride 1).
                values[base + w.out + u * step.out_second + t] = acc;
            }
        }
        if !w.advance_outer(step) {
            return;
        }
    }
}

fn backward(
    step: &Step,
    tables: &[Table],
    values: &[f64],
    adjoint: &mut [f64],
    scratch: &mut [f64],
    w: &mut Window<'_>,
    obs: &[Option<usize>],
) {
    let base = tables[step.out].offset;
    w.start(step, tables, obs);
    let (f, ss, ls, is) = (&step.factors, &step.second_strides, &step.last_strides, &step.inner_strides);
    let k = f.len();
    let (vals, prefix) = scratch.split_at_mut(k + 1);
    let (x0, x1) = w.inner;
    loop {
        let (count2, count) = w.spans(step);
        for u in 0..count2 {
            for t in 0..count {
                let g = adjoint[base + w.out + u * step.out_second + t];
                if g == 0.0 {
                    continue;
                }
                for x in x0..x1 {
                    let at = |j: usize| w.offsets[j] + u * ss[j] + t * ls[j] + x * is[j];
                    for (q, &j) in f.iter().enumerate() {
                        vals[q] = values[at(j)];
                    }
                    // prefix[q] = g times the factors before q; the suffix runs backwards.
                    prefix[0] = g;
                    for q in 0..k {
                        prefix[q + 1] = prefix[q] * vals[q];
                    }
                    let mut suffix = 1.0;
                    for q in (0..k).rev() {
                        if step.wants[f[q]] {
                            adjoint[at(f[q])] += prefix[q] * suffix;
                        }
                        suffix *= vals[q];
                    }
                    // An indicator is 1 here: its adjoint is g times every factor.
                    for &j in &step.indicators {
                        adjoint[at(j)] += prefix[k];
                    }
                }
            }
        }
        if !w.advance_outer(step) {
            return;
        }
    }
}
