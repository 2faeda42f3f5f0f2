//! Verdicts over a credible region: does a proved claim hold for every table whose learned
//! entries lie in their intervals (`sortie learn --report`), not only for the estimate?
//!
//! The robustness analysis of `robust`, run on a box per entry: the slice plans with every
//! CPT entry a parameter of its own (`compile::compile_learning`), each learned entry the
//! interval of its report (widened to hold the written value), every other entry its
//! value. Interval arithmetic through the forward and adjoint passes bounds every joint
//! over the box (ignoring that rows stay normalised: sound, conservative). When the box
//! does not decide, a table inside it that breaks the claim is searched for (coordinate
//! descent over the learned rows at the failing belief and evidence) and confirmed by the
//! claim's own exact check on the spec with those rows; else the verdict is `unknown`
//! and names the rows whose intervals are too wide.

use super::context::{Cx, Evidence, Joint, Vertex};
use super::robust::{Iv, robustly_decides};
use super::{Kind, Obligation, Options, Report, Status};
use crate::compile::{EntrySite, Plan, SliceKind, compile_learning};
use crate::model::num::to_f64;
use crate::model::{CptKey, Model, Network, Q, SpanTable};
use serde_json::{Value, json};
use std::collections::BTreeMap;

/// The credible region: per learned row, one interval per child state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Region {
    /// (table, declared row) -> per state (lo, hi).
    pub rows: BTreeMap<(CptKey, usize), Vec<(f64, f64)>>,
}

/// Why a report does not describe a spec. `table` is the index in the report's `tables`.
#[derive(Clone, Debug, PartialEq)]
pub enum RegionError {
    /// No `tables` array: not a `sortie learn --report` file.
    NoTables,
    /// A table names a variable the spec's network lacks.
    UnknownVariable { table: usize, name: String },
    /// A table's `slice` is neither `initial` nor `transition`.
    Slice { table: usize, got: Option<String> },
    /// The variable has no table of that slice.
    NoTable { table: usize, name: String, initial: bool },
    /// The table has no such row.
    NoRow { table: usize, name: String, row: usize },
    /// A state lacks its probability or interval.
    Lacks { table: usize, name: String, row: usize, state: String },
    /// The report's probability is not the spec's: the report is of another spec.
    Differs { table: usize, name: String, row: usize, state: String, report: f64, spec: f64 },
    /// An interval outside [0, 1] or upside down.
    Interval { table: usize, name: String, row: usize, state: String },
}

impl std::fmt::Display for RegionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RegionError::NoTables => {
                f.write_str("the report has no `tables` array (is it a `sortie learn --report` file?)")
            }
            RegionError::UnknownVariable { table, name } => {
                write!(f, "tables[{table}]: `{name}` is not a variable of the spec's network")
            }
            RegionError::Slice { table, got } => {
                write!(f, "tables[{table}]: `slice` must be \"initial\" or \"transition\", got {got:?}")
            }
            RegionError::NoTable { table, name, initial } => {
                let slice = if *initial { "initial" } else { "transition" };
                write!(f, "tables[{table}]: `{name}` has no {slice} table")
            }
            RegionError::NoRow { table, name, row } => write!(f, "tables[{table}]: `{name}` has no row {row}"),
            RegionError::Lacks { table, name, row, state } => {
                write!(f, "tables[{table}]: `{name}` row {row} lacks `{state}` in its distribution or interval")
            }
            RegionError::Differs { table, name, row, state, report, spec } => write!(
                f,
                "tables[{table}]: `{name}` row {row} has {state} {report} in the report but {spec} in the spec \
                 (is the report of another spec, or the spec edited since?)"
            ),
            RegionError::Interval { table, name, row, state } => {
                write!(f, "tables[{table}]: `{name}` row {row}: the interval of {state} is not within [0, 1]")
            }
        }
    }
}

impl std::error::Error for RegionError {}

/// How far a report's distribution may be from the spec's row: the spec writes 9 or more
/// decimals of it.
const SAME_ROW: f64 = 1e-8;

impl Region {
    /// The region of a `sortie learn` report, checked against the spec's DBN: every row it
    /// names exists, and the spec holds the report's distribution there (else the report
    /// is of another spec, or stale).
    pub fn from_report(net: &Network, report: &Value) -> Result<Region, RegionError> {
        let Some(tables) = report.get("tables").and_then(Value::as_array) else {
            return Err(RegionError::NoTables);
        };
        let mut region = Region::default();
        for (k, t) in tables.iter().enumerate() {
            let name = t.get("variable").and_then(Value::as_str).unwrap_or("");
            let Some(var) = net.var_index(name) else {
                return Err(RegionError::UnknownVariable { table: k, name: name.into() });
            };
            let initial = match t.get("slice").and_then(Value::as_str) {
                Some("initial") => true,
                Some("transition") => false,
                other => {
                    return Err(RegionError::Slice { table: k, got: other.map(str::to_string) });
                }
            };
            let cpt = if initial { &net.initial[var] } else { &net.cpt[var] };
            let Some(cpt) = cpt else {
                return Err(RegionError::NoTable { table: k, name: name.into(), initial });
            };
            let row = t.get("row").and_then(Value::as_u64).unwrap_or(u64::MAX) as usize;
            let Some(spec_row) = cpt.rows.get(row) else {
                return Err(RegionError::NoRow { table: k, name: name.into(), row });
            };
            let states = &net.vars[var].states;
            let mut boxes = Vec::with_capacity(states.len());
            for (s, state) in states.iter().enumerate() {
                let written = to_f64(&spec_row.probs[s]);
                let p = t["distribution"][state].as_f64();
                let iv =
                    t["interval"][state].as_array().and_then(|a| Some((a.first()?.as_f64()?, a.get(1)?.as_f64()?)));
                let (Some(p), Some((lo, hi))) = (p, iv) else {
                    return Err(RegionError::Lacks { table: k, name: name.into(), row, state: state.clone() });
                };
                if (p - written).abs() > SAME_ROW {
                    let (name, state) = (name.into(), state.clone());
                    return Err(RegionError::Differs { table: k, name, row, state, report: p, spec: written });
                }
                if !(0.0 <= lo && lo <= hi && hi <= 1.0) {
                    return Err(RegionError::Interval { table: k, name: name.into(), row, state: state.clone() });
                }
                boxes.push((lo.min(written), hi.max(written)));
            }
            region.rows.insert((CptKey { net: crate::model::NetId::Dbn, var, initial }, row), boxes);
        }
        Ok(region)
    }
}

/// An obligation's verdict over the region.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionVerdict {
    /// Proved for every table in the region, refuted by one in it, or undecided.
    pub status: Status,
    /// One line for people.
    pub message: String,
    /// The rows an `unknown` is about (their intervals are too wide for the analysis).
    pub rows: Vec<(CptKey, usize)>,
    /// A refuting table: the changed rows, and the claim's own counterexample on it.
    pub witness: Option<Value>,
}

impl RegionVerdict {
    fn same(o: &Obligation, why: &str) -> RegionVerdict {
        RegionVerdict { status: o.status, message: why.into(), rows: Vec::new(), witness: None }
    }
}

/// The slice plans with every entry a parameter, and the region as parameter boxes.
struct Boxed {
    initial: (Plan, Vec<Option<EntrySite>>),
    transition: (Plan, Vec<Option<EntrySite>>),
}

impl Boxed {
    fn new(net: &Network) -> Boxed {
        let all = |_: EntrySite| true;
        Boxed {
            initial: compile_learning(net, SliceKind::Initial, &all),
            transition: compile_learning(net, SliceKind::Transition, &all),
        }
    }

    fn plan(&self, v: Vertex) -> &(Plan, Vec<Option<EntrySite>>) {
        if v == Vertex::Initial { &self.initial } else { &self.transition }
    }

    /// Parameter intervals: boxed rows (all of `only`, if given) from the region, the rest
    /// their values.
    fn params(&self, v: Vertex, region: &Region, only: Option<(CptKey, usize)>) -> Vec<Iv> {
        let (plan, sites) = self.plan(v);
        plan.params
            .iter()
            .zip(sites)
            .map(|(p, site)| {
                let boxed = site.and_then(|s| {
                    let key = (s.table, s.row);
                    if only.is_some_and(|o| o != key) {
                        return None;
                    }
                    region.rows.get(&key).map(|b| b[s.state])
                });
                match boxed {
                    Some((lo, hi)) => Iv { lo: lo.next_down().max(0.0), hi: hi.next_up().min(1.0) },
                    None => Iv { lo: p.value, hi: p.value },
                }
            })
            .collect()
    }

    /// Point values with the region's rows replaced by `rows`.
    fn values(&self, v: Vertex, rows: &BTreeMap<(CptKey, usize), Vec<f64>>) -> Vec<f64> {
        let (plan, sites) = self.plan(v);
        plan.params
            .iter()
            .zip(sites)
            .map(|(p, site)| site.and_then(|s| rows.get(&(s.table, s.row)).map(|r| r[s.state])).unwrap_or(p.value))
            .collect()
    }
}

/// The region verdict of every obligation of `report`, in its order.
pub fn verdicts(model: &Model, spans: &SpanTable, report: &Report, region: &Region) -> Vec<RegionVerdict> {
    let cx = Cx::new(model).ok();
    let boxed = Boxed::new(&model.dbn);
    let su_region = report.obligations.iter().find(|o| o.kind == Kind::SuOnFailure).zip(cx.as_ref()).map(|(o, cx)| {
        if o.status == Status::Proved { su_on_failure(cx, model, spans, &boxed, region) } else { point(o) }
    });
    let all_reachable =
        report.obligations.iter().filter(|o| o.kind == Kind::ScenarioReachable).all(|o| o.status == Status::Proved);
    report
        .obligations
        .iter()
        .map(|o| match (o.kind, cx.as_ref()) {
            (Kind::SuOnFailure, Some(_)) => su_region.clone().unwrap_or_else(|| point(o)),
            (Kind::SuReachable, Some(cx)) => su_reachable(cx, o, su_region.as_ref(), &boxed, region),
            (Kind::ScenarioReachable, Some(cx)) if o.status == Status::Proved => {
                scenario_reachable(cx, o, &boxed, region)
            }
            (Kind::ScenarioReachable, _) => point(o),
            (Kind::PlacementFits, _) if !all_reachable => RegionVerdict {
                status: Status::Unknown,
                message: "a scenario unreachable at the estimate may be reachable in the region, and its placement \
                          is not checked"
                    .into(),
                rows: Vec::new(),
                witness: None,
            },
            (Kind::PlacementFits, _) => {
                RegionVerdict::same(o, "every scenario is reachable; placement reads the MCDM, not the learned rows")
            }
            (Kind::FixedPointSound, _) => RegionVerdict::same(o, "about the tables as written, which the core runs"),
            (Kind::UtilitiesDistinguish | Kind::InterfaceBounded, _) => {
                RegionVerdict::same(o, "does not read the learned entries")
            }
            _ => RegionVerdict::same(o, "about the tables as written (every table of the region is normalised)"),
        })
        .collect()
}

/// The verdict at the estimate, which is a table of the region: a refutation carries over.
fn point(o: &Obligation) -> RegionVerdict {
    match o.status {
        Status::Refuted => RegionVerdict::same(o, "refuted at the estimate, a table of the region"),
        Status::Unknown => RegionVerdict::same(o, "undecided at the estimate"),
        Status::Proved => RegionVerdict::same(o, "proved at the estimate"),
    }
}

/// A row named for people: `hm_alarm | health=failed (transition)`.
pub fn row_name(net: &Network, key: (CptKey, usize)) -> String {
    let (table, row) = key;
    let cpt = if table.initial { &net.initial[table.var] } else { &net.cpt[table.var] };
    let var = &net.vars[table.var].name;
    let slice = if table.initial { "initial" } else { "transition" };
    let Some(cpt) = cpt else { return format!("{var} row {row}") };
    let key = match &cpt.rows[row].key {
        crate::model::RowMatch::Pattern(pat) if pat.is_empty() => String::new(),
        crate::model::RowMatch::Pattern(pat) => {
            let parts: Vec<String> = cpt
                .parents
                .iter()
                .zip(pat)
                .map(|(p, m)| {
                    let name = &net.vars[p.var].name;
                    let name = if p.lag == 0 { name.clone() } else { format!("{name}[t-1]") };
                    format!("{name}={}", m.map_or("*", |s| net.vars[p.var].states[s].as_str()))
                })
                .collect();
            format!(" | {}", parts.join(", "))
        }
        crate::model::RowMatch::Otherwise => " | otherwise".into(),
    };
    format!("{var}{key} ({slice})")
}

/// The margin by which `s` wins a boxed joint (negative: it may not).
fn margin(cx: &Cx<'_>, j: &Joint<Iv>, s: u16) -> f64 {
    (0..cx.n_states() as u16)
        .filter(|&o| o != s)
        .map(|o| j.by_state[s as usize].lo - j.by_state[o as usize].hi)
        .fold(f64::INFINITY, f64::min)
}

/// Whether a boxed joint decides the emergency for every table: the evidence is impossible,
/// no other state has probability above 0 (wherever the evidence is possible, only the
/// emergency is), or the emergency wins by the intervals.
fn su_decided(cx: &Cx<'_>, j: &Joint<Iv>) -> bool {
    let others_impossible = j.by_state.iter().enumerate().all(|(o, p)| o == cx.emergency as usize || p.hi == 0.0);
    j.total.hi == 0.0 || others_impossible || robustly_decides(cx, j, cx.emergency)
}

/// Names of rows for a message: the first five, and how many more.
fn listed(net: &Network, rows: &[(CptKey, usize)]) -> String {
    let mut names: Vec<String> = rows.iter().take(5).map(|&r| row_name(net, r)).collect();
    if rows.len() > 5 {
        names.push(format!("{} more", rows.len() - 5));
    }
    names.join("; ")
}

/// The failing (vertex, evidence) pairs of su_on_failure over the region, first first.
fn su_failing(cx: &Cx<'_>, boxed: &Boxed, region: &Region, evidence: &[Evidence]) -> Option<(Vertex, Evidence)> {
    let n_iface = boxed.transition.0.n_belief;
    let vertices = std::iter::once(Vertex::Initial).chain((0..n_iface).map(Vertex::State));
    let mut params: [Option<Vec<Iv>>; 2] = [None, None];
    for v in vertices {
        let slot = usize::from(v != Vertex::Initial);
        let p = params[slot].get_or_insert_with(|| boxed.params(v, region, None));
        let mass = cx.point_mass::<Iv>(v);
        for ev in evidence {
            let j = cx.joint_num(&boxed.plan(v).0, p, ev, &mass);
            if !su_decided(cx, &j) {
                return Some((v, ev.clone()));
            }
        }
    }
    None
}

fn su_on_failure(cx: &Cx<'_>, model: &Model, spans: &SpanTable, boxed: &Boxed, region: &Region) -> RegionVerdict {
    let mk = |status, message: String, rows, witness| RegionVerdict { status, message, rows, witness };
    if cx.net.failures.is_empty() {
        return mk(Status::Proved, "no `failure` is declared (vacuous)".into(), Vec::new(), None);
    }
    let partial = !cx.thresholds.is_empty();
    let Some(evidence) = super::evidence::evidence_space(cx, partial) else {
        return mk(Status::Unknown, "too many evidence combinations".into(), Vec::new(), None);
    };
    let evidence: Vec<Evidence> =
        evidence.into_iter().filter(|ev| super::evidence::observed_failure(cx, ev).is_some()).collect();
    let n_iface = boxed.transition.0.n_belief as u64;
    let work =
        (n_iface + 1).saturating_mul(evidence.len() as u64).saturating_mul(2 * boxed.transition.0.nodes.len() as u64);
    if work > super::context::MAX_WORK {
        return mk(Status::Unknown, "too large for the work budget".into(), Vec::new(), None);
    }
    let Some((v, ev)) = su_failing(cx, boxed, region, &evidence) else {
        let msg = format!(
            "for every table within the intervals of the {} learned rows ({} belief vertices x {} failure evidence)",
            region.rows.len(),
            n_iface + 1,
            evidence.len()
        );
        return mk(Status::Proved, msg, Vec::new(), None);
    };
    let at = describe_vertex(cx, v);
    let seen = super::evidence::describe(cx, &ev);
    if let Some(w) = refute(cx, model, spans, boxed, region, v, &ev) {
        return w;
    }
    let rows = too_wide(boxed, region, v, |p| {
        let j = cx.joint_num(&boxed.plan(v).0, p, &ev, &cx.point_mass::<Iv>(v));
        (su_decided(cx, &j), margin(cx, &j, cx.emergency))
    });
    let msg = format!(
        "not decided over the region: from {at} with {seen} the intervals of {} are too wide to show the network \
         decides {} for every table in them, and no table found in them decides otherwise",
        listed(cx.net, &rows),
        cx.net.vars[cx.decision].states[cx.emergency as usize]
    );
    mk(Status::Unknown, msg, rows, None)
}

fn describe_vertex(cx: &Cx<'_>, v: Vertex) -> String {
    match v {
        Vertex::Initial => "slice 0".into(),
        Vertex::State(i) => format!("the interface state {}", cx.describe_state(i)),
    }
}

/// The learned rows that matter at `v`, each boxed alone: those whose interval alone
/// keeps `holds` from holding, or the three with the smallest margins.
fn too_wide(boxed: &Boxed, region: &Region, v: Vertex, holds: impl Fn(&[Iv]) -> (bool, f64)) -> Vec<(CptKey, usize)> {
    let mut scored: Vec<((CptKey, usize), bool, f64)> = region
        .rows
        .keys()
        .map(|&key| {
            let (ok, m) = holds(&boxed.params(v, region, Some(key)));
            (key, ok, m)
        })
        .collect();
    scored.sort_by(|a, b| a.2.total_cmp(&b.2));
    let failing: Vec<(CptKey, usize)> = scored.iter().filter(|s| !s.1).map(|s| s.0).collect();
    if !failing.is_empty() {
        return failing;
    }
    scored.into_iter().take(3).map(|s| s.0).collect()
}

/// Searches the box for a table under which the network does not decide the emergency at
/// (`v`, `ev`), then confirms it with su_on_failure's own check on the changed spec.
fn refute(
    cx: &Cx<'_>,
    model: &Model,
    spans: &SpanTable,
    boxed: &Boxed,
    region: &Region,
    v: Vertex,
    ev: &Evidence,
) -> Option<RegionVerdict> {
    let plan = &boxed.plan(v).0;
    let mut rows: BTreeMap<(CptKey, usize), Vec<f64>> = BTreeMap::new();
    let score = |rows: &BTreeMap<(CptKey, usize), Vec<f64>>| {
        let j = cx.joint_num(plan, &boxed.values(v, rows), ev, &cx.point_mass::<f64>(v));
        let s = cx.emergency as usize;
        (0..cx.n_states()).filter(|&o| o != s).map(|o| j.by_state[s] - j.by_state[o]).fold(f64::INFINITY, f64::min)
    };
    let mut best = score(&rows);
    for _sweep in 0..3 {
        for (&key, b) in &region.rows {
            for candidate in corners(b) {
                let mut trial = rows.clone();
                trial.insert(key, candidate);
                let s = score(&trial);
                if s < best {
                    best = s;
                    rows = trial;
                }
            }
        }
        if best < 0.0 {
            break;
        }
    }
    if best >= 0.0 {
        return None;
    }
    // As few changed rows as still break it: each put back at its estimate in turn.
    for key in rows.keys().copied().collect::<Vec<_>>() {
        let mut trial = rows.clone();
        trial.remove(&key);
        if score(&trial) < 0.0 {
            rows = trial;
        }
    }
    // Exact confirmation: the spec with these rows (as the decimals a spec holds), checked.
    let mut changed = model.clone();
    let mut listed = Vec::new();
    for (&(table, row), probs) in &rows {
        let text = crate::learn::write::decimals(probs);
        let q: Vec<Q> = text.iter().map(|t| crate::model::num::parse_decimal(t).expect("decimals parse")).collect();
        let cpt = if table.initial { &mut changed.dbn.initial[table.var] } else { &mut changed.dbn.cpt[table.var] };
        if let Some(cpt) = cpt {
            cpt.rows[row].probs = q;
            cpt.rows[row].written_sum = None;
        }
        let states = &model.dbn.vars[table.var].states;
        let dist: serde_json::Map<String, Value> =
            states.iter().zip(&text).map(|(s, t)| (s.clone(), json!(t))).collect();
        listed.push(json!({"row": row_name(&model.dbn, (table, row)), "distribution": dist}));
    }
    let cx2 = Cx::new(&changed).ok()?;
    let opts = Options { robustness: false, ..Options::default() };
    let o = super::decisions::su_on_failure(&cx2, spans, &opts, &mut Vec::new());
    if o.status != Status::Refuted {
        return None;
    }
    let names: Vec<String> = rows.keys().map(|&k| row_name(&model.dbn, k)).collect();
    let msg = format!("refuted within the intervals: with {} changed inside them, {}", names.join("; "), o.message);
    Some(RegionVerdict {
        status: Status::Refuted,
        message: msg,
        rows: rows.keys().copied().collect(),
        witness: Some(json!({"rows": listed, "counterexample": o.counterexample})),
    })
}

/// Candidate distributions at the corners of a row's box: each state pushed to its upper
/// bound and, in turn, to its lower bound, the rest filled within their bounds.
fn corners(b: &[(f64, f64)]) -> Vec<Vec<f64>> {
    let fill = |fixed: usize, at: f64| -> Option<Vec<f64>> {
        let mut x: Vec<f64> = b.iter().map(|&(lo, _)| lo).collect();
        x[fixed] = at;
        let mut left = 1.0 - x.iter().sum::<f64>();
        if left < -1e-12 {
            return None;
        }
        for (k, &(lo, hi)) in b.iter().enumerate() {
            if k != fixed && left > 0.0 {
                let add = (hi - lo).min(left);
                x[k] += add;
                left -= add;
            }
        }
        (left.abs() < 1e-12).then_some(x)
    };
    (0..b.len()).flat_map(|k| [fill(k, b[k].1), fill(k, b[k].0)]).flatten().collect()
}

/// su_reachable over the region: su_on_failure must hold over it, and every declared
/// failure that is possible from a vertex stays possible for every table in the box
/// (positivity: an entry whose interval starts above 0).
fn su_reachable(
    cx: &Cx<'_>,
    o: &Obligation,
    su: Option<&RegionVerdict>,
    boxed: &Boxed,
    region: &Region,
) -> RegionVerdict {
    if o.status != Status::Proved {
        return point(o);
    }
    let mk = |status, message: &str| RegionVerdict { status, message: message.into(), rows: Vec::new(), witness: None };
    match su.map(|s| s.status) {
        Some(Status::Proved) => {}
        _ => return mk(Status::Unknown, "follows from su_on_failure over the region, which is not proved"),
    }
    let n_iface = boxed.transition.0.n_belief;
    for v in std::iter::once(Vertex::Initial).chain((0..n_iface).map(Vertex::State)) {
        let positive: Vec<bool> = boxed.params(v, region, None).iter().map(|iv| iv.lo > 0.0).collect();
        let possible = cx.net.failures.iter().any(|&(var, s)| {
            let mut ev = vec![None; cx.net.vars.len()];
            ev[var] = Some(s as u16);
            cx.joint_num(&boxed.plan(v).0, &positive, &ev, &cx.point_mass::<bool>(v)).total
        });
        if !possible && cx.joint_bool(v, &vec![None; cx.net.vars.len()]).total {
            return mk(
                Status::Unknown,
                &format!(
                    "from {} a table of the region may make every declared failure impossible",
                    describe_vertex(cx, v)
                ),
            );
        }
    }
    mk(Status::Proved, "su_on_failure holds over the region and every failure stays possible in it")
}

/// A reachable scenario over the region: its witness trace decides it for every table in
/// the box (interval filtering along the trace).
fn scenario_reachable(cx: &Cx<'_>, o: &Obligation, boxed: &Boxed, region: &Region) -> RegionVerdict {
    let Some(w) = o.discharge.witnesses.first() else { return point(o) };
    let name = o.id.strip_prefix("scenario_reachable:").unwrap_or("");
    let Some(s) = cx.net.vars[cx.decision].states.iter().position(|x| x == name) else { return point(o) };
    let s = s as u16;
    let rule =
        s == cx.emergency && w.trace.last().is_some_and(|ev| super::evidence::observed_failure(cx, ev).is_some());
    if rule {
        return RegionVerdict::same(o, "its witness ends in a failure, which the failure rule decides");
    }
    let decides = |only: Option<(CptKey, usize)>| trace_decides(cx, boxed, region, &w.trace, s, only);
    if decides(None).0 {
        return RegionVerdict::same(o, "its witness trace decides it for every table within the intervals");
    }
    let mut scored: Vec<((CptKey, usize), bool, f64)> = region
        .rows
        .keys()
        .map(|&k| {
            let (ok, m) = decides(Some(k));
            (k, ok, m)
        })
        .collect();
    scored.sort_by(|a, b| a.2.total_cmp(&b.2));
    let failing: Vec<(CptKey, usize)> = scored.iter().filter(|x| !x.1).map(|x| x.0).collect();
    let rows = if failing.is_empty() { scored.into_iter().take(3).map(|x| x.0).collect() } else { failing };
    RegionVerdict {
        status: Status::Unknown,
        message: format!(
            "its witness trace does not decide it for every table in the region: the intervals of {} are too wide",
            listed(cx.net, &rows)
        ),
        rows,
        witness: None,
    }
}

/// Interval filtering along a trace: whether its last slice robustly decides `s`, and the
/// margin there.
fn trace_decides(
    cx: &Cx<'_>,
    boxed: &Boxed,
    region: &Region,
    trace: &[Evidence],
    s: u16,
    only: Option<(CptKey, usize)>,
) -> (bool, f64) {
    let pi = boxed.params(Vertex::Initial, region, only);
    let pt = boxed.params(Vertex::State(0), region, only);
    let mut belief: Option<Vec<Iv>> = None;
    for (t, ev) in trace.iter().enumerate() {
        let (plan, params) = if belief.is_none() { (&boxed.initial.0, &pi) } else { (&boxed.transition.0, &pt) };
        let b = belief.clone().unwrap_or_default();
        if t + 1 == trace.len() {
            let j = cx.joint_num(plan, params, ev, &b);
            return (robustly_decides(cx, &j, s), margin(cx, &j, s));
        }
        match super::robust::next_belief(cx, plan, params, ev, &b) {
            Some(next) => belief = Some(next),
            None => return (false, f64::NEG_INFINITY),
        }
    }
    (false, f64::NEG_INFINITY)
}
