//! Parameter estimation: exact counts where a table is fully observed, EM elsewhere.
//!
//! A table is *counted* when every slice that uses it observes its child and all its
//! parents: each row's estimate is then its integer counts plus the prior, computed once.
//! Every other learned row is estimated by EM, whose E-step is the exact smoother over
//! each flight (expected counts, `smooth::Smoother::pass`), started from the spec's tables
//! (counted tables already at their estimates), so hidden states keep their meaning.
//! The M-step is the posterior mean under the prior, (n + a) / (N + sum a), which is the
//! maximum a posteriori under Dirichlet(a + 1) (with no prior, the maximum likelihood), so
//! the log-likelihood plus sum a ln theta never decreases; each iteration checks it.
//!
//! Structural zeros stay zero (a zero entry's prior is 0 and EM cannot move it) unless the
//! prior is positive and a fully observed slice uses the entry: then its row is learned
//! from its counts and the outcome says so. Deterministic rows are kept likewise, and so
//! are the tables of `fixed` variables, of variables the data does not bear on (neither
//! they nor a descendant have a column), and rows no slice uses.

use super::data::Data;
use super::smooth::{Impossible, SliceView, Smoother};
use crate::compile::EntrySite;
use crate::model::expand::{expand, parent_cards};
use crate::model::{Cpt, CptKey, NetId, Network};
use num_traits::{ToPrimitive, Zero};
use std::collections::HashMap;

/// The prior of every learned row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Prior {
    /// Maximum likelihood (intervals from the uniform Dirichlet).
    None,
    /// `a` pseudo-counts per entry.
    Dirichlet(f64),
    /// BDeu with this equivalent sample size, spread evenly over a table's configurations
    /// and states.
    Bdeu(f64),
}

/// What to learn and when to stop.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The prior.
    pub prior: Prior,
    /// Largest number of EM iterations.
    pub iterations: u32,
    /// Stop when an iteration gains less log-likelihood than this.
    pub tolerance: f64,
    /// Variables whose tables are kept as written.
    pub fixed: Vec<usize>,
    /// Worker threads for the E-step (at least 1).
    pub threads: usize,
}

impl Default for Options {
    fn default() -> Options {
        Options { prior: Prior::None, iterations: 100, tolerance: 1e-6, fixed: Vec::new(), threads: 1 }
    }
}

/// How a row was estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// From exact counts (every slice using its table observes the whole family).
    Counted,
    /// By EM from expected counts.
    Em,
}

/// One learned row.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Its table.
    pub table: CptKey,
    /// Its index among the table's declared rows.
    pub row: usize,
    /// How it was estimated.
    pub method: Method,
    /// The spec's distribution.
    pub start: Vec<f64>,
    /// The learned distribution.
    pub probs: Vec<f64>,
    /// Per state, the (expected) count the estimate rests on.
    pub counts: Vec<f64>,
    /// Per state, the exact count of a counted row.
    pub exact: Option<Vec<u64>>,
    /// Per state, its prior pseudo-count.
    pub prior: Vec<f64>,
    /// Per state, whether the spec had 0 there and the data used it (learned under a
    /// positive prior).
    pub contradicted: Vec<bool>,
}

impl Row {
    /// Total (expected) count.
    pub fn count(&self) -> f64 {
        self.counts.iter().sum()
    }
}

/// The result of learning.
#[derive(Clone, Debug, PartialEq)]
pub struct Learned {
    /// The learned rows, by table then row.
    pub rows: Vec<Row>,
    /// The log-likelihood of the data under the starting tables and after each iteration.
    pub history: Vec<f64>,
    /// Iterations after which the objective (log-likelihood plus the log prior) decreased.
    pub decreased: Vec<usize>,
    /// Whether EM stopped on the tolerance rather than the iteration limit.
    pub converged: bool,
    /// Whether some flight was smoothed with checkpoints.
    pub checkpointed: bool,
}

/// Why tables could not be learned.
#[derive(Clone, Debug, PartialEq)]
pub enum LearnError {
    /// A flight has probability 0 under the current tables.
    Impossible {
        /// Index into `Data::flights`.
        flight: usize,
        /// The first impossible slice.
        t: usize,
        /// Whether these are the starting tables (else an iteration's).
        at_start: bool,
    },
    /// A fully observed slice uses a structural zero and the prior is none.
    Contradiction {
        /// The table.
        table: CptKey,
        /// The row.
        row: usize,
        /// The child's state.
        state: usize,
        /// The first flight and slice that uses it.
        flight: usize,
        /// The slice.
        t: usize,
    },
    /// The data set has no slice.
    NoData,
}

impl std::fmt::Display for LearnError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LearnError::Impossible { t, at_start: true, .. } => {
                write!(f, "the flight is impossible under the spec's tables: slice t = {t} has probability 0")
            }
            LearnError::Impossible { t, .. } => write!(f, "slice t = {t} became impossible during EM"),
            LearnError::Contradiction { t, .. } => {
                write!(f, "slice t = {t} uses a probability the spec sets to 0 (a structural zero)")
            }
            LearnError::NoData => write!(f, "the data has no slices"),
        }
    }
}

impl std::error::Error for LearnError {}

/// A table of the network and the slices that use it.
struct Table {
    key: CptKey,
    cards: Vec<usize>,
    /// Per parent configuration, its row.
    row_of: Vec<usize>,
}

fn cpt_of(net: &Network, key: CptKey) -> &Cpt {
    let c = if key.initial { &net.initial[key.var] } else { &net.cpt[key.var] };
    c.as_ref().expect("a table that exists")
}

fn tables(net: &Network) -> Vec<Table> {
    let mut out = Vec::new();
    for v in 0..net.vars.len() {
        for initial in [true, false] {
            let key = CptKey { net: NetId::Dbn, var: v, initial };
            let exists = if initial { net.initial[v].is_some() } else { net.cpt[v].is_some() };
            if exists {
                let cpt = cpt_of(net, key);
                let row_of = expand(net, cpt).row_of.into_iter().map(|r| r.unwrap_or(0)).collect();
                out.push(Table { key, cards: parent_cards(net, cpt), row_of });
            }
        }
    }
    out
}

/// The table in force for `var` at slice `t`.
fn table_at(net: &Network, var: usize, t: usize) -> Option<CptKey> {
    let initial = t == 0 && net.initial[var].is_some();
    let c = if initial { &net.initial[var] } else { &net.cpt[var] };
    c.as_ref().map(|_| CptKey { net: NetId::Dbn, var, initial })
}

/// The exact counts of every table and whether it is counted (fully observed wherever used).
struct Counts {
    counted: HashMap<CptKey, bool>,
    /// (table, row) -> per state count.
    exact: HashMap<(CptKey, usize), Vec<u64>>,
    /// (table, row, state) -> first (flight, t) that used it.
    first: HashMap<(CptKey, usize, usize), (usize, usize)>,
}

fn count(net: &Network, tables: &[Table], data: &Data) -> Counts {
    let by_key: HashMap<CptKey, &Table> = tables.iter().map(|t| (t.key, t)).collect();
    let mut c = Counts {
        counted: tables.iter().map(|t| (t.key, true)).collect(),
        exact: HashMap::new(),
        first: HashMap::new(),
    };
    let n = data.n_vars;
    for (fi, flight) in data.flights.iter().enumerate() {
        for t in 0..flight.len() {
            let now = flight.slice(t, n);
            let before = (t > 0).then(|| flight.slice(t - 1, n));
            for v in 0..n {
                let Some(key) = table_at(net, v, t) else { continue };
                let table = by_key[&key];
                let cpt = cpt_of(net, key);
                let mut config = 0usize;
                let mut observed = now[v].is_some();
                for (p, &card) in cpt.parents.iter().zip(&table.cards) {
                    let s = if p.lag == 0 { now[p.var] } else { before.and_then(|b| b[p.var]) };
                    match s {
                        Some(s) => config = config * card + s as usize,
                        None => observed = false,
                    }
                }
                if !observed {
                    c.counted.insert(key, false);
                    continue;
                }
                let row = table.row_of[config];
                let state = now[v].unwrap_or(0) as usize;
                let k = net.vars[v].states.len();
                c.exact.entry((key, row)).or_insert_with(|| vec![0; k])[state] += 1;
                c.first.entry((key, row, state)).or_insert((fi, t));
            }
        }
    }
    c
}

fn f64_of(q: &crate::model::Q) -> f64 {
    q.to_f64().unwrap_or(0.0)
}

/// The rows to learn, with their priors: of the variables the data bears on
/// (`informative`), not fixed, and not deterministic unless the data contradicts a zero;
/// an observed count on a zero without a positive prior is an error.
fn learned_rows(
    net: &Network,
    tables: &[Table],
    counts: &Counts,
    informative: &[bool],
    opts: &Options,
) -> Result<Vec<Row>, LearnError> {
    let positive = match opts.prior {
        Prior::None => false,
        Prior::Dirichlet(a) | Prior::Bdeu(a) => a > 0.0,
    };
    let mut rows: Vec<Row> = Vec::new();
    for table in tables {
        let key = table.key;
        if opts.fixed.contains(&key.var) || !informative[key.var] {
            continue;
        }
        let cpt = cpt_of(net, key);
        let counted = counts.counted[&key];
        let n_configs = table.row_of.len().max(1);
        for (r, row) in cpt.rows.iter().enumerate() {
            let start: Vec<f64> = row.probs.iter().map(f64_of).collect();
            let k = start.len();
            let exact = counts.exact.get(&(key, r));
            let zero_used: Vec<bool> =
                (0..k).map(|s| row.probs[s].is_zero() && counted && exact.is_some_and(|e| e[s] > 0)).collect();
            if let Some(s) = zero_used.iter().position(|&z| z)
                && !positive
            {
                let (flight, t) = counts.first[&(key, r, s)];
                return Err(LearnError::Contradiction { table: key, row: r, state: s, flight, t });
            }
            let deterministic = start.iter().filter(|&&p| p > 0.0).count() <= 1;
            if deterministic && !zero_used.contains(&true) {
                continue;
            }
            let m = table.row_of.iter().filter(|&&x| x == r).count();
            let prior: Vec<f64> = (0..k)
                .map(|s| {
                    if start[s] == 0.0 && !zero_used[s] {
                        return 0.0;
                    }
                    match opts.prior {
                        Prior::None => 0.0,
                        Prior::Dirichlet(a) => a,
                        Prior::Bdeu(ess) => ess * m as f64 / (n_configs * k) as f64,
                    }
                })
                .collect();
            rows.push(Row {
                table: key,
                row: r,
                method: if counted { Method::Counted } else { Method::Em },
                probs: start.clone(),
                start,
                counts: vec![0.0; k],
                exact: counted.then(|| exact.cloned().unwrap_or_else(|| vec![0; k])),
                prior,
                contradicted: zero_used,
            });
        }
    }
    Ok(rows)
}

/// Counted rows: their estimates once, before EM starts.
fn estimate_counted(rows: &mut [Row]) {
    for row in rows.iter_mut().filter(|r| r.method == Method::Counted) {
        let exact = row.exact.clone().unwrap_or_default();
        row.counts = exact.iter().map(|&c| c as f64).collect();
        let counts = row.counts.clone();
        estimate(row, &counts);
    }
}

/// Learns the tables of `net` from `data`.
pub fn learn(net: &Network, data: &Data, opts: &Options) -> Result<Learned, LearnError> {
    if data.slices() == 0 {
        return Err(LearnError::NoData);
    }
    let tables = tables(net);
    let counts = count(net, &tables, data);
    let mut rows = learned_rows(net, &tables, &counts, &informative(net, &data.has_column), opts)?;
    estimate_counted(&mut rows);
    let index: HashMap<(CptKey, usize), usize> = rows.iter().enumerate().map(|(i, r)| ((r.table, r.row), i)).collect();
    let own = |site: EntrySite| {
        index
            .get(&(site.table, site.row))
            .is_some_and(|&i| rows[i].start[site.state] > 0.0 || rows[i].contradicted[site.state])
    };
    let mut smoother = Smoother::learning(net, &own);
    // Per learned parameter of each plan, its dense entry (row base + state).
    let mut base = Vec::with_capacity(rows.len());
    let mut n_entries = 0usize;
    for r in &rows {
        base.push(n_entries);
        n_entries += r.probs.len();
    }
    let entry_of = |site: &EntrySite| base[index[&(site.table, site.row)]] + site.state;
    let slots: [Vec<usize>; 2] = [
        smoother.initial.learned.iter().map(|(_, _, s)| entry_of(s)).collect(),
        smoother.transition.learned.iter().map(|(_, _, s)| entry_of(s)).collect(),
    ];
    let em_rows = rows.iter().any(|r| r.method == Method::Em);
    let patterns = smoother.independent().then(|| patterns(data));
    let set_params = |smoother: &mut Smoother, rows: &[Row]| {
        for (sp, slots) in [(&mut smoother.initial, &slots[0]), (&mut smoother.transition, &slots[1])] {
            for (&(_, p, site), _) in sp.learned.iter().zip(slots) {
                sp.params[p as usize] = rows[index[&(site.table, site.row)]].probs[site.state];
            }
        }
    };
    set_params(&mut smoother, &rows);
    let e_step = |smoother: &Smoother, at_start: bool| -> Result<(f64, Vec<f64>, bool), LearnError> {
        e_step(smoother, data, patterns.as_deref(), &slots, n_entries, opts.threads.max(1))
            .map_err(|(flight, t)| LearnError::Impossible { flight, t, at_start })
    };
    let (mut ll, mut expected, mut checkpointed) = e_step(&smoother, true)?;
    let mut history = vec![ll];
    let mut decreased = Vec::new();
    let mut converged = !em_rows;
    let mut objective = ll + log_prior(&rows);
    for it in 0..opts.iterations {
        if !em_rows {
            break;
        }
        for (i, row) in rows.iter_mut().enumerate() {
            if row.method == Method::Em {
                let counts = expected[base[i]..base[i] + row.probs.len()].to_vec();
                row.counts = counts.clone();
                estimate(row, &counts);
            }
        }
        set_params(&mut smoother, &rows);
        let (next, next_expected, cp) = e_step(&smoother, false)?;
        checkpointed |= cp;
        history.push(next);
        let next_objective = next + log_prior(&rows);
        if next_objective < objective - 1e-9 * objective.abs().max(1.0) {
            decreased.push(it as usize + 1);
        }
        let gain = next - ll;
        ll = next;
        objective = next_objective;
        expected = next_expected;
        if gain.abs() < opts.tolerance {
            converged = true;
            break;
        }
    }
    Ok(Learned { rows, history, decreased, converged, checkpointed })
}

/// Per variable, whether the data bears on its tables: it or a descendant (through arcs
/// within and across slices) has a column. The tables of the others are kept: EM would
/// leave them unchanged without a prior, and with one would only move them to the prior.
pub fn informative(net: &Network, has_column: &[bool]) -> Vec<bool> {
    let n = net.vars.len();
    let mut out: Vec<bool> = (0..n).map(|v| has_column.get(v).copied().unwrap_or(false)).collect();
    let mut stack: Vec<usize> = (0..n).filter(|&v| out[v]).collect();
    while let Some(child) = stack.pop() {
        for cpt in [&net.cpt[child], &net.initial[child]].into_iter().flatten() {
            for p in &cpt.parents {
                if !std::mem::replace(&mut out[p.var], true) {
                    stack.push(p.var);
                }
            }
        }
    }
    out
}

/// The posterior mean of a row from its counts. A row no slice used keeps the spec's
/// values: the prior alone is no reason to change them.
fn estimate(row: &mut Row, counts: &[f64]) {
    if counts.iter().sum::<f64>() <= 0.0 {
        return;
    }
    let total: f64 = counts.iter().zip(&row.prior).map(|(c, a)| c + a).sum();
    if total > 0.0 {
        row.probs = counts.iter().zip(&row.prior).map(|(c, a)| (c + a) / total).collect();
    }
}

fn log_prior(rows: &[Row]) -> f64 {
    rows.iter().flat_map(|r| r.prior.iter().zip(&r.probs)).filter(|(a, _)| **a > 0.0).map(|(a, p)| a * p.ln()).sum()
}

/// A static network's slices grouped by (first slice of a flight, evidence): each distinct
/// pattern is smoothed once and weighted by how often it occurs.
type Pattern = (bool, Vec<Option<u16>>, f64);

fn patterns(data: &Data) -> Vec<Pattern> {
    let mut seen: HashMap<(bool, &[Option<u16>]), usize> = HashMap::new();
    let mut out: Vec<Pattern> = Vec::new();
    for flight in &data.flights {
        for t in 0..flight.len() {
            let ev = flight.slice(t, data.n_vars);
            let k = *seen.entry((t == 0, ev)).or_insert_with(|| {
                out.push((t == 0, ev.to_vec(), 0.0));
                out.len() - 1
            });
            out[k].2 += 1.0;
        }
    }
    out
}

/// An E-step's log-likelihood, expected counts and whether a pass checkpointed; or the
/// first impossible (flight, slice).
type EStep = Result<(f64, Vec<f64>, bool), (usize, usize)>;

/// One E-step over all flights: the log-likelihood, the expected count of every entry,
/// and whether a pass checkpointed. An impossible flight is `(flight, t)`.
fn e_step(
    smoother: &Smoother,
    data: &Data,
    patterns: Option<&[Pattern]>,
    slots: &[Vec<usize>; 2],
    n_entries: usize,
    threads: usize,
) -> EStep {
    let add = |expected: &mut [f64], t: usize, view: &SliceView<'_>, weight: f64| {
        let slots = &slots[usize::from(t > 0)];
        for (&(node, p, _), &slot) in view.plan.learned.iter().zip(slots) {
            expected[slot] += weight * view.plan.params[p as usize] * view.adjoint[node as usize] / view.mass;
        }
    };
    let jobs = patterns.map_or(data.flights.len(), <[Pattern]>::len);
    let threads = threads.min(jobs.max(1));
    let chunk = jobs.div_ceil(threads);
    let results: Vec<EStep> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|w| {
                let add = &add;
                scope.spawn(move || {
                    let mut expected = vec![0.0; n_entries];
                    let mut scratch = smoother.scratch();
                    let mut ll = 0.0;
                    let mut cp = false;
                    for job in (w * chunk)..((w + 1) * chunk).min(jobs) {
                        match patterns {
                            Some(p) => {
                                let (first, ev, weight) = &p[job];
                                let t = usize::from(!first);
                                let pass = smoother
                                    .slice_pass(t, ev, &mut scratch, &mut |view| add(&mut expected, t, view, *weight));
                                let lnp = pass.map_err(|_| first_flight_with(data, *first, ev))?;
                                ll += weight * lnp;
                            }
                            None => {
                                let flight = &data.flights[job];
                                let pass = smoother
                                    .pass(&flight.evidence, &mut |t, view| add(&mut expected, t, view, 1.0))
                                    .map_err(|Impossible { t }| (job, t))?;
                                ll += pass.log_likelihood;
                                cp |= pass.checkpointed;
                            }
                        }
                    }
                    Ok((ll, expected, cp))
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("an E-step worker does not panic")).collect()
    });
    let mut ll = 0.0;
    let mut expected = vec![0.0; n_entries];
    let mut cp = false;
    let mut first_error: Option<(usize, usize)> = None;
    for r in results {
        match r {
            Ok((l, e, c)) => {
                ll += l;
                expected.iter_mut().zip(e).for_each(|(a, b)| *a += b);
                cp |= c;
            }
            Err(e) => first_error = Some(first_error.map_or(e, |f| f.min(e))),
        }
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok((ll, expected, cp)),
    }
}

/// The first (flight, t) whose slice is this pattern.
fn first_flight_with(data: &Data, first: bool, ev: &[Option<u16>]) -> (usize, usize) {
    for (fi, flight) in data.flights.iter().enumerate() {
        for t in 0..flight.len() {
            if (t == 0) == first && flight.slice(t, data.n_vars) == ev {
                return (fi, t);
            }
        }
    }
    (0, 0)
}
