//! The factor-level plan of a static network: dense f64 tables multiplied and summed out
//! over index maps, in the elimination order of `order`, with a reverse pass that gives
//! every marginal. The scalar circuit stores one node per product of table entries, which
//! is the right form for a mission slice (fixed point, z3, HLS) and the wrong one for large
//! cliques; this form stores only the tables each step makes and iterates each clique on
//! the fly, so its memory is the CPTs plus the messages, and its time the clique entries.
//!
//! A step's clique is walked in blocks (its summed variable and trailing digits, 256 to
//! 4096 entries) through per-input offsets computed once, so index arithmetic is paid once
//! per block; steps with up to four inputs have their products unrolled.
//!
//! Evidence is a window, not a product: a query visits only the observed states of
//! observed variables. Every other entry has a zero indicator below or above it, so
//! skipping it is exact. The reverse pass carries the adjoint of P(e) by each message
//! (the rest of the network's product summed onto the message's scope); the joint of a
//! clique entry with the evidence is its inputs' product times its output's adjoint, and
//! P(X = s | e) is the sum of the joints of X's step at X = s, over P(e).
//!
//! Savings exact by construction: entries dead under every evidence (0 times their
//! adjoint, from zeros in the CPTs; `find_live`) are never made, a step whose output
//! depends on neither this query's evidence nor the last one's keeps its output, inputs
//! over one same scope are multiplied once per scope entry before the clique that sums them
//! (`same_scope_groups`), and the reverse pass skips outputs that are 0.

use super::order::{self, Order};
use crate::model::Network;
use crate::model::expand::expand;
use crate::model::num::to_f64;

/// How many seeded orders `FactorPlan::new` tries beside the deterministic one.
pub const ORDER_TRIES: u64 = 4;

/// The most inputs the passes unroll (`Fixed`); steps with more take `Any`.
const FIXED_MAX: usize = 4;

/// How many clique entries a step's block covers at least (where its trailing digits
/// allow): the passes iterate a block through precomputed offsets, so the odometer's index
/// arithmetic is paid once per block.
const BLOCK_MIN: usize = 256;
/// And at most, so that one block's offsets stay small and in cache.
const BLOCK_MAX: usize = 4096;

/// One step: the clique is the step's scope (mixed radix, last fastest) with the summed
/// variable innermost. Its trailing digits and the summed variable form the block, which the
/// passes visit whole through per-input offsets; the digits before it are the outer
/// counter's. The output table is indexed by the scope alone, so within a block it is
/// contiguous.
#[derive(Clone, Debug)]
struct Step {
    /// Where the output table starts in the storage, and its length.
    out: usize,
    out_len: usize,
    /// Per output entry, whether it can be anything but 0 times its adjoint (empty: all
    /// can; see `FactorPlan::find_live`).
    live: Vec<bool>,
    /// Card of the summed variable (1 for the last step) and the variable.
    inner: usize,
    var: Option<usize>,
    /// The outer digits: their variables, cards, the output's stride for each, and per
    /// digit the inputs' strides (`dstrides[d * factors + j]`).
    outer_vars: Vec<usize>,
    outer_dims: Vec<usize>,
    out_strides: Vec<usize>,
    dstrides: Vec<usize>,
    /// The inputs multiplied: CPTs and earlier steps' messages (an indicator input is the
    /// window, not a product: see `Window`). Where each starts in the storage.
    factors: Vec<usize>,
    /// The messages among `factors` (they come first, one per step that made one): the
    /// steps that made them, and where each message's table starts and its length. The
    /// reverse pass gives their adjoints.
    producers: Vec<usize>,
    message_tables: Vec<(usize, usize)>,
    /// Entries in a block (a multiple of `inner`), and per input the offset of each block
    /// entry from the input's position at the block's start (`offsets[j * block + e]`).
    block: usize,
    offsets: Vec<u32>,
}

/// The part of a clique one query visits: an observed variable's outer digit takes its
/// observed state only, and so does an observed summed variable. Every other entry has a
/// zero indicator below it or above it, so its value is never read and its adjoint is
/// exactly 0 (the root is multilinear in the indicators): skipping it is exact, and divides
/// the work by the observed variables' cards. Block digits are visited whole (their extra
/// entries are finite and reach nothing: their adjoints are 0).
struct Window<'a> {
    lo: &'a mut [usize],
    hi: &'a mut [usize],
    digits: &'a mut [usize],
    bases: &'a mut [usize],
    out: usize,
    inner: (usize, usize),
}

impl Window<'_> {
    /// Puts the counter at the first visited block of `step`'s clique.
    fn start(&mut self, step: &Step, obs: &[Option<usize>]) {
        for (d, &v) in step.outer_vars.iter().enumerate() {
            (self.lo[d], self.hi[d]) = obs[v].map_or((0, step.outer_dims[d]), |s| (s, s + 1));
            self.digits[d] = self.lo[d];
        }
        let k = step.factors.len();
        self.out = step.out;
        for (b, &f) in self.bases.iter_mut().zip(&step.factors) {
            *b = f;
        }
        for d in 0..step.outer_vars.len() {
            self.out += step.out_strides[d] * self.lo[d];
            for (b, st) in self.bases.iter_mut().zip(&step.dstrides[d * k..(d + 1) * k]) {
                *b += st * self.lo[d];
            }
        }
        self.inner = step.var.and_then(|v| obs[v]).map_or((0, step.inner), |s| (s, s + 1));
    }

    /// Moves the counter on by one visited block; false past the last.
    fn advance(&mut self, step: &Step) -> bool {
        let k = step.factors.len();
        for d in (0..step.outer_vars.len()).rev() {
            let st = &step.dstrides[d * k..(d + 1) * k];
            self.digits[d] += 1;
            if self.digits[d] < self.hi[d] {
                for (b, st) in self.bases.iter_mut().zip(st) {
                    *b += st;
                }
                self.out += step.out_strides[d];
                return true;
            }
            let span = self.hi[d] - 1 - self.lo[d];
            self.digits[d] = self.lo[d];
            for (b, st) in self.bases.iter_mut().zip(st) {
                *b -= st * span;
            }
            self.out -= step.out_strides[d] * span;
        }
        false
    }
}

/// A compiled static network in factor form, with its storage.
pub struct FactorPlan {
    cards: Vec<usize>,
    steps: Vec<Step>,
    values: Vec<f64>,
    /// Per step output, the adjoint of the root by it (the rest of the storage, CPTs, has
    /// none): `adjoint[k]` belongs to `values[k]`, from `messages_start` on.
    adjoint: Vec<f64>,
    messages_start: usize,
    marginals: Vec<f64>,
    marginal_offset: Vec<usize>,
    /// The elimination the plan follows.
    pub order: Order,
    counter: Counter,
    obs: Vec<Option<usize>>,
    /// No evidence, for the steps that `cached` says to recompute in full.
    no_evidence: Vec<Option<usize>>,
    /// Per step, whether its output depends on this query's evidence (an observed variable
    /// is summed out in it or in a step that made one of its messages), and whether its
    /// stored output is not the evidence-free one (it depended on the last query's, or has
    /// not been made yet). A step that depends on neither query keeps its output: the
    /// forward pass of a warm query recomputes the evidence's ancestors in the elimination
    /// tree and the steps the last query left behind, no more.
    depends: Vec<bool>,
    stale: Vec<bool>,
}

/// The storage of a `Window`, sized for the widest and deepest step.
struct Counter {
    bases: Vec<usize>,
    digits: Vec<usize>,
    lo: Vec<usize>,
    hi: Vec<usize>,
}

impl Counter {
    /// A window over `step`'s clique under `obs`, at its first visited block.
    fn window(&mut self, step: &Step, obs: &[Option<usize>]) -> Window<'_> {
        let nd = step.outer_vars.len();
        let mut w = Window {
            lo: &mut self.lo[..nd],
            hi: &mut self.hi[..nd],
            digits: &mut self.digits[..nd],
            bases: &mut self.bases[..step.factors.len()],
            out: 0,
            inner: (0, 0),
        };
        w.start(step, obs);
        w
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
        let mut plan = FactorPlan::unmarked(net, order);
        if plan.values[..plan.messages_start].contains(&0.0) {
            plan.find_live();
        }
        plan
    }

    /// The plan with every entry live.
    fn unmarked(net: &Network, order: Order) -> FactorPlan {
        let cards: Vec<usize> = net.vars.iter().map(|v| v.states.len()).collect();
        let scope_of: Vec<Vec<usize>> = scopes(net);
        let mut values = Vec::new();
        // Per factor id, where its table starts (`None` for an indicator, which has none).
        let mut table: Vec<Option<usize>> = Vec::with_capacity(scope_of.len() + order.steps.len());
        for (v, &card) in cards.iter().enumerate() {
            let Some(cpt) = net.cpt_at_start(v) else { continue };
            table.push(Some(values.len()));
            for row in &expand(net, cpt).row_of {
                match row {
                    Some(r) => values.extend(cpt.rows[*r].probs.iter().map(to_f64)),
                    // A valid model covers every configuration; an uncovered one is 0.
                    None => values.resize(values.len() + card, 0.0),
                }
            }
        }
        table.resize(scope_of.len(), None);
        let messages_start = values.len();
        let steps = steps_of(&order, (table, scope_of), &cards, &mut values);
        let widest = steps.iter().map(|s| s.factors.len()).max().unwrap_or(0);
        let deepest = steps.iter().map(|s| s.outer_vars.len()).max().unwrap_or(0);
        let n_steps = steps.len();
        let mut marginal_offset = Vec::with_capacity(cards.len());
        let mut n = 0;
        for &c in &cards {
            marginal_offset.push(n);
            n += c;
        }
        FactorPlan {
            adjoint: vec![0.0; values.len()],
            values,
            messages_start,
            steps,
            marginals: vec![0.0; n],
            marginal_offset,
            order,
            counter: Counter {
                bases: vec![0; widest],
                digits: vec![0; deepest],
                lo: vec![0; deepest],
                hi: vec![0; deepest],
            },
            obs: vec![None; cards.len()],
            no_evidence: vec![None; cards.len()],
            depends: vec![false; n_steps],
            stale: vec![true; n_steps],
            cards,
        }
    }

    /// Marks each step's dead output entries: those whose joint with the rest of the network
    /// (the entry's value times its adjoint) is 0 under every evidence, because a CPT is 0
    /// somewhere on every path through it. Evidence only lowers values and adjoints (an
    /// indicator is 0 or 1), so a dead entry stays dead, and the forward pass skips it: its
    /// value is never multiplied by anything but 0. Exact: one evidence-free pass over the
    /// CPTs' supports (1 where an entry is not 0), each table clamped back to 0 or 1 as it
    /// is made, so the counts stay small integers.
    fn find_live(&mut self) {
        let cpts = self.values[..self.messages_start].to_vec();
        let support = |x: &mut f64| *x = if *x != 0.0 { 1.0 } else { 0.0 };
        self.values[..self.messages_start].iter_mut().for_each(support);
        for step in &self.steps {
            let mut w = self.counter.window(step, &self.no_evidence);
            forward(step, &mut self.values, &mut w);
            self.values[step.out..step.out + step.out_len].iter_mut().for_each(support);
        }
        self.adjoint.iter_mut().for_each(|a| *a = 0.0);
        if let Some(last) = self.steps.last() {
            self.adjoint[last.out] = 1.0;
        }
        let mut scratch = vec![0.0; self.cards.iter().copied().max().unwrap_or(1)];
        for step in self.steps.iter().rev() {
            let mut w = self.counter.window(step, &self.no_evidence);
            backward(step, &self.values, &mut self.adjoint, &mut scratch[..step.inner], &mut w);
            divide(step, &self.values, &mut self.adjoint);
            for &(off, len) in &step.message_tables {
                self.adjoint[off..off + len].iter_mut().for_each(support);
            }
        }
        for step in &mut self.steps {
            let (vals, adj) = (&self.values[step.out..][..step.out_len], &self.adjoint[step.out..][..step.out_len]);
            step.live = vals.iter().zip(adj).map(|(&v, &a)| v != 0.0 && a != 0.0).collect();
        }
        // Every message starts at 0 (a dead entry is never written again), and the CPTs are
        // themselves again.
        self.values[..self.messages_start].copy_from_slice(&cpts);
        self.values[self.messages_start..].iter_mut().for_each(|v| *v = 0.0);
        self.adjoint.iter_mut().for_each(|a| *a = 0.0);
    }

    /// Answers one query: returns P(e) (0 when the evidence is impossible); `marginal(v)`
    /// then holds P(v | e). Allocates nothing.
    pub fn evaluate(&mut self, evidence: &[Option<usize>]) -> f64 {
        // A state out of range is possible nowhere (and the windows assume a state exists).
        if self.cards.iter().zip(evidence).any(|(&card, e)| e.is_some_and(|s| s >= card)) {
            return 0.0;
        }
        for (v, o) in self.obs.iter_mut().enumerate() {
            *o = evidence.get(v).copied().flatten();
        }
        for (i, step) in self.steps.iter().enumerate() {
            let depends =
                step.var.is_some_and(|v| self.obs[v].is_some()) || step.producers.iter().any(|&p| self.depends[p]);
            self.depends[i] = depends;
            // An evidence-free output is made whole: later queries may read any entry of it.
            let obs = match (depends, self.stale[i]) {
                (true, _) => &self.obs,
                (false, true) => &self.no_evidence,
                (false, false) => continue,
            };
            self.stale[i] = depends;
            let mut w = self.counter.window(step, obs);
            forward(step, &mut self.values, &mut w);
        }
        let root = self.steps.last().map_or(0, |s| s.out);
        let p_e = if self.steps.is_empty() { 1.0 } else { self.values[root] };
        if !(p_e > 0.0 && p_e.is_finite()) {
            return 0.0;
        }
        self.adjoint[self.messages_start..].iter_mut().for_each(|a| *a = 0.0);
        self.marginals.iter_mut().for_each(|m| *m = 0.0);
        if let Some(a) = self.adjoint.get_mut(root) {
            *a = 1.0;
        }
        let mut root_marginal = [0.0];
        for step in self.steps.iter().rev() {
            let marg = match step.var {
                Some(v) => &mut self.marginals[self.marginal_offset[v]..self.marginal_offset[v] + self.cards[v]],
                None => &mut root_marginal[..],
            };
            let mut w = self.counter.window(step, &self.obs);
            backward(step, &self.values, &mut self.adjoint, marg, &mut w);
            marg.iter_mut().for_each(|m| *m /= p_e);
            divide(step, &self.values, &mut self.adjoint);
        }
        p_e
    }

    /// P(v = s | e) per state after the last `evaluate`.
    pub fn marginal(&self, v: usize) -> &[f64] {
        let off = self.marginal_offset[v];
        &self.marginals[off..off + self.cards[v]]
    }
}

/// The plan's steps along `order`, their outputs appended to `values`: each order step,
/// preceded by one step per group of its inputs over one same scope (`same_scope_groups`).
/// `initial` is where each initial factor's table starts and its scope; the order's
/// messages take the ids after them, and the groups' products the ids after those.
fn steps_of(
    order: &Order,
    (table, scope): (Vec<Option<usize>>, Vec<Vec<usize>>),
    cards: &[usize],
    values: &mut Vec<f64>,
) -> Vec<Step> {
    let n_ids = order.n_initial + order.steps.len();
    let mut known = Known { producer: vec![None; n_ids], table, scope };
    known.table.resize(n_ids, None);
    known.scope.resize(n_ids, Vec::new());
    let mut steps: Vec<Step> = Vec::with_capacity(order.steps.len());
    let mut push_step = |s: &order::Step, values: &mut Vec<f64>, known: &Known| {
        let out = values.len();
        let out_len: usize = s.scope.iter().map(|&v| cards[v]).product();
        values.resize(out + out_len, 0.0);
        // Messages first: the reverse pass writes the adjoints of a prefix of the inputs.
        let (mut inputs, cpts): (Vec<Input>, Vec<Input>) = s
            .inputs
            .iter()
            .filter_map(|&k| Some(Input { at: known.table[k]?, scope: &known.scope[k], producer: known.producer[k] }))
            .partition(|i| i.producer.is_some());
        inputs.extend(cpts);
        steps.push(Step::new(s, &inputs, cards, out));
        (out, steps.len() - 1)
    };
    for (k, s) in order.steps.iter().enumerate() {
        let mut s = s.clone();
        for group in same_scope_groups(&s, &known) {
            let scope = known.scope[group[0]].clone();
            let product = order::Step { inputs: group.clone(), var: None, scope: scope.clone() };
            let (out, made_by) = push_step(&product, values, &known);
            s.inputs.retain(|k| !group.contains(k));
            s.inputs.push(known.table.len());
            known.table.push(Some(out));
            known.scope.push(scope);
            known.producer.push(Some(made_by));
        }
        let (out, made_by) = push_step(&s, values, &known);
        let id = order.n_initial + k;
        (known.table[id], known.scope[id], known.producer[id]) = (Some(out), s.scope, Some(made_by));
    }
    steps
}

/// The groups (two or more) of `s`'s tabled inputs over one same scope, smaller than the
/// step's clique. Their product is made first, once per scope entry, by a step of its own
/// (`var: None`): the clique then multiplies one input where it multiplied the group. On
/// pathfinder, 45 of the 58 inputs of the step that sums out Fault (63 states) are messages
/// over Fault alone.
fn same_scope_groups(s: &order::Step, known: &Known) -> Vec<Vec<usize>> {
    let sorted = |sc: &[usize]| {
        let mut v = sc.to_vec();
        v.sort_unstable();
        v
    };
    let clique = s.scope.len() + usize::from(s.var.is_some());
    let mut groups: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
    for &k in s.inputs.iter().filter(|&&k| known.table[k].is_some() && known.scope[k].len() < clique) {
        let key = sorted(&known.scope[k]);
        match groups.iter_mut().find(|(g, _)| *g == key) {
            Some((_, members)) => members.push(k),
            None => groups.push((key, vec![k])),
        }
    }
    groups.into_iter().map(|(_, members)| members).filter(|m| m.len() > 1).collect()
}

/// The factors known while a plan is built, by id: the order's (CPTs, indicators, then one
/// message per order step), then the products of `same_scope_groups`.
struct Known {
    /// Where each one's table starts (`None` for an indicator, which has none).
    table: Vec<Option<usize>>,
    scope: Vec<Vec<usize>>,
    /// The plan step that makes it (`None` for a CPT or an indicator).
    producer: Vec<Option<usize>>,
}

/// One input of a step: where its table starts, its scope, and the step that makes it
/// (`None` for a CPT, which has no adjoint).
struct Input<'a> {
    at: usize,
    scope: &'a [usize],
    producer: Option<usize>,
}

impl Step {
    /// The step of `s` over `inputs` (the messages first), its output at `out`.
    fn new(s: &order::Step, inputs: &[Input], cards: &[usize], out: usize) -> Step {
        let dims: Vec<usize> = s.scope.iter().map(|&v| cards[v]).collect();
        let inner = s.var.map_or(1, |v| cards[v]);
        // Per input, its stride for each scope digit and for the summed variable.
        let mut st: Vec<Vec<usize>> = Vec::with_capacity(inputs.len());
        let mut inner_st = Vec::with_capacity(inputs.len());
        for input in inputs {
            let sc = input.scope;
            let own = strides(sc, cards);
            let at = |v: usize| sc.iter().position(|&x| x == v).map_or(0, |p| own[p]);
            st.push(s.scope.iter().map(|&v| at(v)).collect());
            inner_st.push(s.var.map_or(0, at));
        }
        // The block: the summed variable and as many trailing digits as keep it small.
        let nd = dims.len();
        let (mut block, mut nb) = (inner, 0);
        while nb < nd && block < BLOCK_MIN && block * dims[nd - 1 - nb] <= BLOCK_MAX {
            block *= dims[nd - 1 - nb];
            nb += 1;
        }
        let outer = nd - nb;
        let mut offsets = Vec::with_capacity(inputs.len() * block);
        for j in 0..inputs.len() {
            let mut digit = vec![0; nb];
            for _ in 0..block / inner {
                let base: usize = (0..nb).map(|d| digit[d] * st[j][outer + d]).sum();
                // Below the input's length, which `infer::FACTOR_MAX_TABLE` keeps within u32.
                offsets.extend((0..inner).map(|x| (base + x * inner_st[j]) as u32));
                // Next block digit, last fastest.
                for d in (0..nb).rev() {
                    digit[d] += 1;
                    if digit[d] < dims[outer + d] {
                        break;
                    }
                    digit[d] = 0;
                }
            }
        }
        let out_strides = strides(&s.scope, cards)[..outer].to_vec();
        let dstrides = (0..outer).flat_map(|d| st.iter().map(move |x| x[d])).collect();
        let messages = &inputs[..inputs.iter().take_while(|i| i.producer.is_some()).count()];
        let message_tables = messages.iter().map(|i| (i.at, i.scope.iter().map(|&v| cards[v]).product())).collect();
        Step {
            out,
            inner,
            var: s.var,
            outer_vars: s.scope[..outer].to_vec(),
            outer_dims: dims[..outer].to_vec(),
            out_strides,
            dstrides,
            factors: inputs.iter().map(|i| i.at).collect(),
            out_len: dims.iter().product(),
            live: Vec::new(),
            producers: messages.iter().filter_map(|i| i.producer).collect(),
            message_tables,
            block,
            offsets,
        }
    }
}

/// A block's inputs: each block entry's offset from where each input is at the block's
/// start (`bases`). `Fixed` knows their number at compile time and copies the bases (the
/// common steps have one to four inputs), so the products over them are unrolled.
trait Inputs {
    /// `init` times the inputs' product at block entry `e`.
    fn product(&self, bases: &[usize], values: &[f64], e: usize, init: f64) -> f64;
    /// Adds to the adjoint of each of the first `m` inputs at block entry `e` its share of
    /// `g`: `g` times the other inputs' product. Returns `g` times every input's product.
    fn spread(&self, bases: &[usize], values: &[f64], adjoint: &mut [f64], at: Entry) -> f64;
}

struct Fixed<'a, const K: usize> {
    bases: [usize; K],
    offsets: [&'a [u32]; K],
}

impl<'a, const K: usize> Fixed<'a, K> {
    fn new(step: &'a Step, bases: &[usize]) -> Self {
        let b = step.block;
        Fixed {
            bases: core::array::from_fn(|j| bases[j]),
            offsets: core::array::from_fn(|j| &step.offsets[j * b..(j + 1) * b]),
        }
    }
}

impl<const K: usize> Inputs for Fixed<'_, K> {
    fn product(&self, _: &[usize], values: &[f64], e: usize, init: f64) -> f64 {
        let mut p = init;
        for j in 0..K {
            p *= values[self.bases[j] + self.offsets[j][e] as usize];
        }
        p
    }

    fn spread(&self, _: &[usize], values: &[f64], adjoint: &mut [f64], entry: Entry) -> f64 {
        let Entry { e, m, g } = entry;
        let at: [usize; K] = core::array::from_fn(|j| self.bases[j] + self.offsets[j][e] as usize);
        // before[j] = g times the inputs before j; the inputs after j multiply in backwards.
        let mut before = [0.0; K];
        let mut joint = g;
        for j in 0..K {
            before[j] = joint;
            joint *= values[at[j]];
        }
        let mut after = 1.0;
        for j in (0..K).rev() {
            if j < m {
                adjoint[at[j]] += before[j] * after;
            }
            after *= values[at[j]];
        }
        joint
    }
}

/// One clique entry of the reverse pass: the block entry, how many inputs are messages, and
/// the output's adjoint there.
#[derive(Clone, Copy)]
struct Entry {
    e: usize,
    m: usize,
    g: f64,
}

/// Any number of inputs.
struct Any<'a> {
    offsets: &'a [u32],
    block: usize,
}

impl Inputs for Any<'_> {
    fn product(&self, bases: &[usize], values: &[f64], e: usize, init: f64) -> f64 {
        let mut p = init;
        for (j, &b) in bases.iter().enumerate() {
            p *= values[b + self.offsets[j * self.block + e] as usize];
        }
        p
    }

    /// Many inputs: adds the joint itself to each message's entry, and the step divides the
    /// sums by the messages afterwards (`divide`): fewer products than the prefix and suffix.
    fn spread(&self, bases: &[usize], values: &[f64], adjoint: &mut [f64], entry: Entry) -> f64 {
        let Entry { e, m, g } = entry;
        let joint = self.product(bases, values, e, g);
        for (j, &b) in bases[..m].iter().enumerate() {
            adjoint[b + self.offsets[j * self.block + e] as usize] += joint;
        }
        joint
    }
}

/// Makes `step`'s output: per entry, the sum over the summed variable of the inputs'
/// product.
fn forward(step: &Step, values: &mut [f64], w: &mut Window<'_>) {
    match step.factors.len() {
        1 => forward_with(step, values, w, |b| Fixed::<1>::new(step, b)),
        2 => forward_with(step, values, w, |b| Fixed::<2>::new(step, b)),
        3 => forward_with(step, values, w, |b| Fixed::<3>::new(step, b)),
        4 => forward_with(step, values, w, |b| Fixed::<4>::new(step, b)),
        _ => forward_with(step, values, w, |_| Any { offsets: &step.offsets, block: step.block }),
    }
}

fn forward_with<I: Inputs>(step: &Step, values: &mut [f64], w: &mut Window<'_>, inputs: impl Fn(&[usize]) -> I) {
    let (b, c) = (step.block, step.inner);
    let (x0, x1) = w.inner;
    loop {
        let at = inputs(w.bases);
        let live = step.live.get(w.out - step.out..).unwrap_or(&[]);
        for o in 0..b / c {
            if live.get(o) == Some(&false) {
                continue;
            }
            let mut acc = 0.0;
            for e in o * c + x0..o * c + x1 {
                acc += at.product(w.bases, values, e, 1.0);
            }
            values[w.out + o] = acc;
        }
        if !w.advance(step) {
            return;
        }
    }
}

/// Gives `step`'s message inputs their adjoints (per visited clique entry, the output's
/// adjoint times the other inputs' product) and the summed variable its joint with the
/// evidence (the output's adjoint times every input's product).
fn backward(step: &Step, values: &[f64], adjoint: &mut [f64], marg: &mut [f64], w: &mut Window<'_>) {
    let pass = Pass { step, values, adjoint, marg };
    match step.factors.len() {
        1 => backward_with(pass, w, |b| Fixed::<1>::new(step, b)),
        2 => backward_with(pass, w, |b| Fixed::<2>::new(step, b)),
        3 => backward_with(pass, w, |b| Fixed::<3>::new(step, b)),
        4 => backward_with(pass, w, |b| Fixed::<4>::new(step, b)),
        _ => backward_with(pass, w, |_| Any { offsets: &step.offsets, block: step.block }),
    }
}

/// Finishes the reverse pass of a step with more than `FIXED_MAX` inputs, whose messages
/// hold the projection of the clique's joint (`Any::spread`): the adjoint is that divided
/// by the message (Hugin's update). Every joint term has the message as a factor, and where
/// the message is 0 every term is, so 0 is exact there.
fn divide(step: &Step, values: &[f64], adjoint: &mut [f64]) {
    if step.factors.len() <= FIXED_MAX {
        return;
    }
    for &(off, len) in &step.message_tables {
        for (a, &v) in adjoint[off..off + len].iter_mut().zip(&values[off..off + len]) {
            if *a != 0.0 {
                *a /= v;
            }
        }
    }
}

/// What one step's reverse pass reads and writes.
struct Pass<'a> {
    step: &'a Step,
    values: &'a [f64],
    adjoint: &'a mut [f64],
    marg: &'a mut [f64],
}

fn backward_with<I: Inputs>(pass: Pass<'_>, w: &mut Window<'_>, inputs: impl Fn(&[usize]) -> I) {
    let Pass { step, values, adjoint, marg } = pass;
    let (b, c, m) = (step.block, step.inner, step.producers.len());
    let (x0, x1) = w.inner;
    loop {
        let at = inputs(w.bases);
        for o in 0..b / c {
            // A 0 output is a sum of nonnegative products that are all 0: none reaches the
            // marginals, and what it would add to an input's adjoint lands on an entry that
            // is itself 0 (the factor that made the product 0), whose adjoint is only ever
            // multiplied by that 0. Dead outputs are 0, and so are many live ones under
            // evidence.
            let g = adjoint[w.out + o];
            if g == 0.0 || values[w.out + o] == 0.0 {
                continue;
            }
            for (x, mx) in (x0..x1).zip(&mut marg[x0..x1]) {
                let e = o * c + x;
                *mx += at.spread(w.bases, values, adjoint, Entry { e, m, g });
            }
        }
        if !w.advance(step) {
            return;
        }
    }
}
