//! Compiles a model's network into a `Plan`: the one artifact every backend reads.
//!
//! A plan answers one slice: given evidence indicators (and, after slice 0, the belief
//! over the previous slice's interface) it computes the unnormalised joint over the
//! current interface (`outputs`) and its sum (`root`). For a static network the interface
//! is empty and `root` is P(e). A prediction plan takes the belief alone and outputs the
//! next slice's distribution of one variable. Parameters keep the exact decimal beside
//! their f64.

mod builder;
pub mod dump;
pub mod factor;
pub mod order;
pub mod range;
mod ve;

use crate::compiled::{self, EvalError, Inputs, Node};
use crate::model::expand::expand;
use crate::model::num::{show, to_f64};
use crate::model::{Cpt, CptKey, NetId, Network, Q};
use builder::Builder;
use num_traits::{One, Zero};
use std::collections::HashMap;
use ve::Factor;

/// A CPT parameter: its exact value (as the spec wrote it) and nearest f64.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// Nearest double.
    pub value: f64,
    /// Exact decimal or `num/den`.
    pub exact: String,
}

/// Which slice a plan computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SliceKind {
    /// The one-step prediction of one variable from the belief (no evidence).
    Prediction,
    /// A static network (or slice 0 of a DBN with no interface kept): P(e) and marginals.
    Static,
    /// Slice 0 of a DBN: initial CPTs where declared.
    Initial,
    /// Slices t >= 1: transition CPTs, with the belief over the previous interface as input.
    Transition,
}

/// A compiled slice.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// What the plan computes.
    pub kind: SliceKind,
    /// The circuit, in topological order.
    pub nodes: Vec<Node>,
    /// The parameter table (distinct values other than 0 and 1).
    pub params: Vec<Param>,
    /// Per variable, the index of its first indicator; indicator (v, s) is `offset[v] + s`.
    pub indicator_offset: Vec<u32>,
    /// Per indicator, its node (absent when the state has probability 0 everywhere).
    pub indicator_node: Vec<Option<u32>>,
    /// Number of belief inputs (the previous interface's joint size; 0 at slice 0).
    pub n_belief: u32,
    /// The variables of the outputs, last fastest: the interface for a slice plan, the
    /// predicted variable for a prediction plan, none for a static plan.
    pub output_vars: Vec<usize>,
    /// One node per joint state of `output_vars`: the unnormalised joint with the evidence.
    pub outputs: Vec<u32>,
    /// The sum of the outputs: P(e) (times the incoming belief's mass).
    pub root: u32,
}

impl Param {
    /// The exact value.
    pub fn exact_value(&self) -> Q {
        match self.exact.split_once('/') {
            Some((n, d)) => match (n.parse(), d.parse()) {
                (Ok(n), Ok(d)) => Q::new(n, d),
                _ => Q::zero(),
            },
            None => crate::model::num::parse_decimal(&self.exact).unwrap_or_else(|_| Q::zero()),
        }
    }
}

struct Params<'a> {
    table: Vec<Param>,
    index: HashMap<String, u32>,
    /// Fold 0 and 1 into constants (the default); off, every CPT entry is a parameter.
    fold: bool,
    /// Learning plans: the rows whose nonzero entries get a parameter each (see
    /// `compile_learning`), and per parameter the entry it stands for.
    own: Option<&'a dyn Fn(EntrySite) -> bool>,
    sites: Vec<Option<EntrySite>>,
}

/// The CPT entry a learning plan's parameter stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EntrySite {
    /// The table (`CptKey::initial` for a declared slice-0 table).
    pub table: CptKey,
    /// The declared row.
    pub row: usize,
    /// The child's state.
    pub state: usize,
}

impl Params<'_> {
    /// The node of entry `site` whose value is `q`: a parameter of its own when the
    /// learning plan's `own` asks for one, else a shared value.
    fn entry(&mut self, b: &mut Builder, q: &Q, site: EntrySite) -> u32 {
        if !self.own.is_some_and(|own| own(site)) {
            return self.node(b, q);
        }
        let k = self.table.len() as u32;
        self.table.push(Param { value: to_f64(q), exact: show(q) });
        self.sites.push(Some(site));
        b.node(Node::Param(k))
    }

    fn node(&mut self, b: &mut Builder, q: &Q) -> u32 {
        if self.fold && q.is_zero() {
            return b.zero();
        }
        if self.fold && q.is_one() {
            return b.one();
        }
        let exact = show(q);
        let next = self.table.len() as u32;
        let k = *self.index.entry(exact.clone()).or_insert(next);
        if k == next {
            self.table.push(Param { value: to_f64(q), exact });
            self.sites.push(None);
        }
        b.node(Node::Param(k))
    }
}

/// Compiles one slice of `net`. The model is valid (every configuration covered, temporal
/// arcs of lag 1 only). `kind` must not be `Prediction` (see `compile_prediction`).
pub fn compile(net: &Network, kind: SliceKind) -> Plan {
    let interface = if kind == SliceKind::Static { Vec::new() } else { net.interface() };
    let all = vec![true; net.vars.len()];
    build(net, kind, &all, true, &interface, true, None).0
}

/// As `compile`, but each entry `own` names is a parameter of its own, never shared with an
/// equal value nor folded: the plan learning reads expected counts from (the adjoint of an
/// entry's parameter times its value is the probability, with the evidence, that the slice
/// used that entry). Returns the plan and, per parameter, its entry.
pub fn compile_learning(
    net: &Network,
    kind: SliceKind,
    own: &dyn Fn(EntrySite) -> bool,
) -> (Plan, Vec<Option<EntrySite>>) {
    let interface = if kind == SliceKind::Static { Vec::new() } else { net.interface() };
    let all = vec![true; net.vars.len()];
    build(net, kind, &all, true, &interface, true, Some(own))
}

/// As `compile`, but every CPT entry, 0 and 1 included, is a parameter of its own value:
/// the plan a perturbation analysis moves every entry in (`obligations::robust`).
pub fn compile_unfolded(net: &Network, kind: SliceKind) -> Plan {
    let interface = if kind == SliceKind::Static { Vec::new() } else { net.interface() };
    let all = vec![true; net.vars.len()];
    build(net, kind, &all, true, &interface, false, None).0
}

/// Compiles the one-step prediction P(var_t+1 | e_0..t) from the belief over slice t's
/// interface. Only `var` and its in-slice ancestors enter: every other variable of slice
/// t+1 is unobserved and sums out to 1 (barren), so it would only add work.
pub fn compile_prediction(net: &Network, var: usize) -> Plan {
    let mut relevant = vec![false; net.vars.len()];
    let mut stack = vec![var];
    while let Some(v) = stack.pop() {
        if std::mem::replace(&mut relevant[v], true) {
            continue;
        }
        if let Some(cpt) = &net.cpt[v] {
            stack.extend(cpt.parents.iter().filter(|p| p.lag == 0).map(|p| p.var));
        }
    }
    build(net, SliceKind::Prediction, &relevant, false, &[var], true, None).0
}

fn build(
    net: &Network,
    kind: SliceKind,
    relevant: &[bool],
    indicators: bool,
    keep: &[usize],
    fold: bool,
    own: Option<&dyn Fn(EntrySite) -> bool>,
) -> (Plan, Vec<Option<EntrySite>>) {
    let n = net.vars.len();
    let temporal = matches!(kind, SliceKind::Transition | SliceKind::Prediction);
    let interface = if temporal { net.interface() } else { Vec::new() };
    // Symbolic variables: the current slice 0..n, then previous copies of the interface.
    let mut cards: Vec<usize> = net.vars.iter().map(|v| v.states.len()).collect();
    let prev_cards: Vec<usize> = interface.iter().map(|&v| cards[v]).collect();
    cards.extend(prev_cards);
    let prev_copy = |v: usize| n + interface.iter().position(|&i| i == v).unwrap_or(0);
    let mut b = Builder::default();
    let mut params = Params { table: Vec::new(), index: HashMap::new(), fold, own, sites: Vec::new() };
    let mut indicator_offset = Vec::with_capacity(n);
    let mut n_ind = 0u32;
    for v in &net.vars {
        indicator_offset.push(n_ind);
        n_ind += v.states.len() as u32;
    }
    let mut factors = Vec::new();
    for v in (0..n).filter(|&v| relevant[v]) {
        // A static query reads slice 0, so a DBN answered statically never sees `[t-1]`.
        let cpt = if temporal { net.cpt[v].as_ref() } else { net.cpt_at_start(v) };
        let table = CptKey { net: NetId::Dbn, var: v, initial: !temporal && net.initial[v].is_some() };
        let Some(cpt): Option<&Cpt> = cpt else {
            // No CPT: an MCDM input or decision, set by evidence (a do(), not an
            // observation), so it contributes its indicators alone.
            let entries = (0..cards[v] as u32).map(|s| b.node(Node::Indicator(indicator_offset[v] + s))).collect();
            factors.push(Factor { scope: vec![v], entries });
            continue;
        };
        let mut scope: Vec<usize> =
            cpt.parents.iter().map(|p| if p.lag == 0 { p.var } else { prev_copy(p.var) }).collect();
        scope.push(v);
        let ind = indicators.then_some(indicator_offset[v]);
        let entries = cpt_entries(net, cpt, table, ind, &mut b, &mut params);
        factors.push(Factor { scope, entries });
    }
    let n_belief = if temporal && !interface.is_empty() {
        let scope: Vec<usize> = (0..interface.len()).map(|k| n + k).collect();
        let size: usize = scope.iter().map(|&v| cards[v]).product();
        let entries = (0..size as u32).map(|k| b.node(Node::Belief(k))).collect();
        factors.push(Factor { scope, entries });
        size as u32
    } else {
        0
    };
    let out = ve::eliminate(&mut b, factors, &cards, keep);
    let root = b.sum(&out.entries);
    let (nodes, new_index) = by_level(&b.nodes);
    let outputs: Vec<u32> = out.entries.iter().map(|&k| new_index[k as usize]).collect();
    let root = new_index[root as usize];
    let mut indicator_node = vec![None; n_ind as usize];
    for (k, node) in nodes.iter().enumerate() {
        if let Node::Indicator(i) = node {
            indicator_node[*i as usize] = Some(k as u32);
        }
    }
    let plan = Plan {
        kind,
        nodes,
        params: params.table,
        indicator_offset,
        indicator_node,
        n_belief,
        output_vars: keep.to_vec(),
        outputs,
        root,
    };
    (plan, params.sites)
}

/// A table's factor entries, in the order of its expanded rows: each a parameter, times the
/// child state's indicator when `indicator_offset` is given (the child's first indicator).
fn cpt_entries(
    net: &Network,
    cpt: &Cpt,
    table: CptKey,
    indicator_offset: Option<u32>,
    b: &mut Builder,
    params: &mut Params<'_>,
) -> Vec<u32> {
    let ex = expand(net, cpt);
    let mut entries = Vec::with_capacity(ex.row_of.len() * cpt.rows.first().map_or(0, |r| r.probs.len()));
    for row in &ex.row_of {
        let r = row.expect("covered");
        for (s, q) in cpt.rows[r].probs.iter().enumerate() {
            let p = params.entry(b, q, EntrySite { table, row: r, state: s });
            let entry = match indicator_offset {
                Some(first) => {
                    let ind = b.node(Node::Indicator(first + s as u32));
                    b.mul(p, ind)
                }
                None => p,
            };
            entries.push(entry);
        }
    }
    entries
}

/// Reorders a circuit by level (longest path from the inputs): inputs first, then every node
/// whose operands are all on earlier levels.
/// Consecutive nodes are then independent of each other, which lets a CPU overlap them
/// (the depth-first build order chains each node to the one before) and is the schedule a
/// hardware core shares multipliers by. Returns the nodes and old index -> new index.
fn by_level(nodes: &[Node]) -> (Vec<Node>, Vec<u32>) {
    let mut level = vec![0u32; nodes.len()];
    for (k, n) in nodes.iter().enumerate() {
        if let Node::Add(a, b) | Node::Mul(a, b) = *n {
            level[k] = 1 + level[a as usize].max(level[b as usize]);
        }
    }
    let mut order: Vec<usize> = (0..nodes.len()).collect();
    // Within a level, products before sums: long runs of one kind keep the evaluator's
    // branch on the node kind predictable.
    order.sort_by_key(|&k| (level[k], matches!(nodes[k], Node::Add(..)), k));
    let mut new_index = vec![0u32; nodes.len()];
    for (new, &old) in order.iter().enumerate() {
        new_index[old] = new as u32;
    }
    let remap = |k: u32| new_index[k as usize];
    let nodes = order
        .iter()
        .map(|&old| match nodes[old] {
            Node::Add(a, b) => Node::Add(remap(a).min(remap(b)), remap(a).max(remap(b))),
            Node::Mul(a, b) => Node::Mul(remap(a).min(remap(b)), remap(a).max(remap(b))),
            leaf => leaf,
        })
        .collect();
    (nodes, new_index)
}

impl Plan {
    /// Number of add and multiply nodes.
    pub fn n_ops(&self) -> usize {
        self.nodes.iter().filter(|n| matches!(n, Node::Add(..) | Node::Mul(..))).count()
    }

    /// Longest path from the inputs, per node (inputs are level 0).
    pub fn levels(&self) -> Vec<u32> {
        let mut lv = vec![0u32; self.nodes.len()];
        for (k, n) in self.nodes.iter().enumerate() {
            if let Node::Add(a, b) | Node::Mul(a, b) = *n {
                lv[k] = 1 + lv[a as usize].max(lv[b as usize]);
            }
        }
        lv
    }

    /// The parameter values as f64.
    pub fn param_values(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.value).collect()
    }

    /// Forward and backward passes in f64 with caller storage.
    pub fn eval_f64(
        &self,
        params: &[f64],
        indicators: &[f64],
        belief: &[f64],
        values: &mut [f64],
        adjoint: &mut [f64],
    ) -> Result<(), EvalError> {
        compiled::forward(&self.nodes, Inputs { params, indicators, belief }, values)?;
        compiled::backward(&self.nodes, self.root, values, adjoint)
    }
}
