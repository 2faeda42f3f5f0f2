//! Well-formedness obligations, decided by exhaustive exact checks over the model.

use super::{Kind, Obligation, Report, Status};
use crate::model::acyclic::find_cycle;
use crate::model::expand::{describe_config, expand};
use crate::model::num::{Q, show};
use crate::model::{Cpt, CptKey, Model, NetId, Network, RowMatch, Site, SpanTable, VarKind};
use crate::spec::Diagnostic;
use crate::spec::codes;
use num_traits::{One, Signed, Zero};
use serde_json::json;

/// Runs every well-formedness obligation.
pub fn check_wellformed(model: &Model, spans: &SpanTable) -> Report {
    let tol = model.mission.tolerance.clone().unwrap_or_else(Q::zero);
    check_networks(&model.dbn, model.mcdm.as_ref(), &tol, model.mission.interface_limit(), spans)
}

/// The well-formedness obligations of a DBN and its MCDM: a mission's, or a network
/// file's (with no tolerance and the default interface limit).
pub fn check_networks(
    dbn: &Network,
    mcdm: Option<&Network>,
    tol: &Q,
    interface_limit: u64,
    spans: &SpanTable,
) -> Report {
    let mut report = Report::default();
    let mut nets = vec![(NetId::Dbn, dbn)];
    if let Some(m) = mcdm {
        nets.push((NetId::Mcdm, m));
    }
    for (net_id, net) in &nets {
        for var in 0..net.vars.len() {
            // A derived variable's table is synthesized (its state is entered as evidence),
            // not written: there is no row of the spec to check.
            if net.vars[var].derived.is_some() {
                continue;
            }
            for initial in [true, false] {
                let cpt = if initial { &net.initial[var] } else { &net.cpt[var] };
                if let Some(cpt) = cpt {
                    let key = CptKey { net: *net_id, var, initial };
                    let cx = CptCx { net, cpt, key, spans };
                    report.obligations.push(cx.normalized(tol));
                    report.obligations.push(cx.unit_interval());
                    report.obligations.push(cx.rows_cover(&mut report.warnings));
                }
            }
        }
        report.obligations.extend(acyclic(*net_id, net, spans));
        report.obligations.push(temporal_lag(*net_id, net, spans));
    }
    report.obligations.push(interface_bounded(dbn, interface_limit, spans));
    if let Some(m) = mcdm {
        report.obligations.push(utilities_distinguish(m, spans));
    }
    report
}

/// The engine carries the interface joint; say how large it is, and refuse above the limit.
fn interface_bounded(net: &Network, limit: u64, spans: &SpanTable) -> Obligation {
    let checked = net.check_interface(limit);
    let size = net.interface_size();
    let vars: Vec<String> =
        net.interface().iter().map(|&v| format!("{} {}", net.vars[v].name, net.vars[v].states.len())).collect();
    let shape = if vars.is_empty() { "no temporal arcs".to_string() } else { vars.join(" x ") };
    let fits = checked.is_ok();
    Obligation {
        id: "interface_bounded:dbn".into(),
        kind: Kind::InterfaceBounded,
        status: if fits { Status::Proved } else { Status::Refuted },
        message: if fits {
            format!("interface joint {size} states ({shape}), limit {limit}")
        } else {
            format!(
                "interface joint {size} states ({shape}) exceeds the limit {limit}; \
                 set `interface_limit` in the mission block or cut temporal arcs"
            )
        },
        span: spans.get(Site::Network(NetId::Dbn)),
        counterexample: (!fits).then(|| serde_json::json!({"states": size.to_string(), "limit": limit})),
        discharge: Default::default(),
    }
}

fn net_name(n: NetId) -> &'static str {
    match n {
        NetId::Dbn => "dbn",
        NetId::Mcdm => "mcdm",
    }
}

struct CptCx<'a> {
    net: &'a Network,
    cpt: &'a Cpt,
    key: CptKey,
    spans: &'a SpanTable,
}

impl CptCx<'_> {
    fn id(&self, kind: Kind) -> String {
        let v = &self.net.vars[self.key.var].name;
        let suffix = if self.key.initial { "@initial" } else { "" };
        format!("{}:{}.{v}{suffix}", kind.name(), net_name(self.key.net))
    }

    /// `health | health[t-1]` or `initial health`.
    fn title(&self) -> String {
        let v = &self.net.vars[self.key.var].name;
        let ps: Vec<String> = self
            .cpt
            .parents
            .iter()
            .map(|p| {
                let n = &self.net.vars[p.var].name;
                if p.lag == 0 { n.clone() } else { format!("{n}[t-{}]", p.lag) }
            })
            .collect();
        let head = if ps.is_empty() { v.clone() } else { format!("{v} | {}", ps.join(", ")) };
        if self.key.initial { format!("initial {head}") } else { head }
    }

    fn row_name(&self, r: usize) -> String {
        match &self.cpt.rows[r].key {
            RowMatch::Otherwise => "otherwise".into(),
            RowMatch::Pattern(p) if p.is_empty() => "the distribution".into(),
            RowMatch::Pattern(p) => {
                let pats: Vec<String> = p
                    .iter()
                    .zip(&self.cpt.parents)
                    .map(|(m, par)| m.map_or("*".into(), |s| self.net.vars[par.var].states[s].clone()))
                    .collect();
                format!("row `{}`", pats.join(", "))
            }
        }
    }

    fn obligation(&self, kind: Kind, status: Status, message: String, site: Site) -> Obligation {
        Obligation {
            id: self.id(kind),
            kind,
            status,
            message,
            span: self.spans.get(site),
            counterexample: None,
            discharge: Default::default(),
        }
    }

    fn normalized(&self, tol: &Q) -> Obligation {
        for (r, row) in self.cpt.rows.iter().enumerate() {
            if let Some(sum) = row.off_one(tol) {
                let msg = format!("{} of `{}` sums to {}, not 1", self.row_name(r), self.title(), show(&sum));
                let mut o = self.obligation(Kind::Normalized, Status::Refuted, msg, Site::Row(self.key, r));
                o.counterexample =
                    Some(json!({"row": r, "sum": show(&sum), "sum_f64": crate::model::num::to_f64(&sum)}));
                return o;
            }
        }
        let renormalised = self.cpt.rows.iter().filter(|r| r.written_sum.is_some()).count();
        let how = match (tol.is_zero(), renormalised) {
            (true, _) => "exactly".to_string(),
            (false, 0) => format!("within {}", show(tol)),
            (false, n) => format!("within {} ({n} row(s) renormalised to exactly 1, see W0002)", show(tol)),
        };
        let msg = format!("every row of `{}` sums to 1 {how}", self.title());
        self.obligation(Kind::Normalized, Status::Proved, msg, Site::Cpt(self.key))
    }

    fn unit_interval(&self) -> Obligation {
        let child = &self.net.vars[self.key.var];
        for (r, row) in self.cpt.rows.iter().enumerate() {
            if let Some(k) = row.probs.iter().position(|p| p.is_negative() || *p > Q::one() || subnormal(p)) {
                let p = show(&row.probs[k]);
                let why = if subnormal(&row.probs[k]) {
                    "positive but below 2.2e-308, the smallest normal f64 (the engine and the bundle carry no less)"
                } else {
                    "outside [0, 1]"
                };
                let msg = format!(
                    "{} of `{}` gives `{}` the probability {p}, {why}",
                    self.row_name(r),
                    self.title(),
                    child.states[k]
                );
                let mut o = self.obligation(Kind::UnitInterval, Status::Refuted, msg, Site::Row(self.key, r));
                o.counterexample = Some(json!({"row": r, "state": child.states[k], "p": p}));
                return o;
            }
        }
        let msg = format!("every entry of `{}` is in [0, 1]", self.title());
        self.obligation(Kind::UnitInterval, Status::Proved, msg, Site::Cpt(self.key))
    }

    fn rows_cover(&self, warnings: &mut Vec<Diagnostic>) -> Obligation {
        let ex = expand(self.net, self.cpt);
        for &r in &ex.shadowed {
            let span = self.spans.get(Site::Row(self.key, r));
            warnings.push(
                Diagnostic::warning(
                    codes::W0001,
                    format!("{} of `{}` is never used", self.row_name(r), self.title()),
                    span,
                    "earlier rows cover every configuration it matches",
                )
                .with_note("rows are tried in order and the first match wins"),
            );
        }
        if let Some(cfg) = ex.first_uncovered() {
            let config = describe_config(self.net, self.cpt, cfg);
            let n_missing = ex.row_of.iter().filter(|r| r.is_none()).count();
            let msg = format!(
                "no row of `{}` covers {config} ({n_missing} configuration(s) uncovered; add a row or `otherwise`)",
                self.title()
            );
            let mut o = self.obligation(Kind::RowsCover, Status::Refuted, msg, Site::Cpt(self.key));
            o.counterexample = Some(json!({"configuration": config, "uncovered": n_missing}));
            return o;
        }
        let msg = format!(
            "each of the {} configuration(s) of `{}` has exactly one row (first match)",
            ex.row_of.len(),
            self.title()
        );
        self.obligation(Kind::RowsCover, Status::Proved, msg, Site::Cpt(self.key))
    }
}

/// One obligation per slice kind: the same-slice arcs of slice 0 and of slices t >= 1.
fn acyclic(net_id: NetId, net: &Network, spans: &SpanTable) -> Vec<Obligation> {
    let slices: &[(bool, &str)] =
        if net_id == NetId::Dbn { &[(true, "slice 0"), (false, "slices t >= 1")] } else { &[(false, "the network")] };
    slices
        .iter()
        .map(|&(initial, label)| {
            let parents: Vec<Vec<usize>> = (0..net.vars.len())
                .map(|v| {
                    let cpt = if initial { net.cpt_at_start(v) } else { net.cpt[v].as_ref() };
                    cpt.map_or(Vec::new(), |c| c.parents.iter().filter(|p| p.lag == 0).map(|p| p.var).collect())
                })
                .collect();
            let suffix = if initial { "@initial" } else { "" };
            let id = format!("acyclic:{}{suffix}", net_name(net_id));
            match find_cycle(&parents) {
                None => Obligation {
                    id,
                    kind: Kind::Acyclic,
                    status: Status::Proved,
                    message: format!("the same-slice arcs of {label} form a DAG"),
                    span: spans.get(Site::Network(net_id)),
                    counterexample: None,
                    discharge: Default::default(),
                },
                Some(cycle) => {
                    let names: Vec<&str> = cycle.iter().map(|&v| net.vars[v].name.as_str()).collect();
                    let path = names.join(" -> ");
                    let key =
                        CptKey { net: net_id, var: cycle[0], initial: initial && net.initial[cycle[0]].is_some() };
                    Obligation {
                        id,
                        kind: Kind::Acyclic,
                        status: Status::Refuted,
                        message: format!("the same-slice arcs of {label} have the cycle {path}"),
                        span: spans.get(Site::Cpt(key)),
                        counterexample: Some(json!({"cycle": names})),
                        discharge: Default::default(),
                    }
                }
            }
        })
        .collect()
}

fn temporal_lag(net_id: NetId, net: &Network, spans: &SpanTable) -> Obligation {
    let id = format!("temporal_lag:{}", net_name(net_id));
    if let Some((v, k, p)) = net.long_lag() {
        let key = CptKey { net: net_id, var: v, initial: false };
        let name = &net.vars[p.var].name;
        return Obligation {
            id,
            kind: Kind::TemporalLag,
            status: Status::Refuted,
            message: format!(
                "`{}` depends on `{name}[t-{}]`; a 2TBN reaches back one slice only",
                net.vars[v].name, p.lag
            ),
            span: spans.get(Site::Parent(key, k)),
            counterexample: Some(json!({"child": net.vars[v].name, "parent": name, "lag": p.lag})),
            discharge: Default::default(),
        };
    }
    Obligation {
        id,
        kind: Kind::TemporalLag,
        status: Status::Proved,
        message: "every temporal arc comes from slice t-1".into(),
        span: spans.get(Site::Network(net_id)),
        counterexample: None,
        discharge: Default::default(),
    }
}

/// Holds when some weighted criterion with non-constant utilities depends on the placement.
///
/// A variable depends on the placement when its CPT's distribution changes with a parent
/// that is the decision or itself depends on it (checked on the expanded tables). Constant
/// utilities everywhere is the paper's degenerate formula (MISSION-NOTES 3.1): every
/// placement then scores the sum of the weights.
fn utilities_distinguish(m: &Network, spans: &SpanTable) -> Obligation {
    let id = "utilities_distinguish:mcdm".to_string();
    // A variable derived from the placement's figures depends on the placement by definition.
    let mut sensitive: Vec<bool> = m.vars.iter().map(|v| v.kind == VarKind::Decision || v.derived.is_some()).collect();
    // Propagate to a fixed point; at most one pass per variable.
    for _ in 0..m.vars.len() {
        let mut changed = false;
        for v in 0..m.vars.len() {
            if sensitive[v] {
                continue;
            }
            if let Some(cpt) = &m.cpt[v]
                && cpt.parents.iter().enumerate().any(|(k, p)| sensitive[p.var] && varies_with(m, cpt, k))
            {
                sensitive[v] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    let criteria: Vec<usize> = (0..m.vars.len()).filter(|&v| m.vars[v].kind == VarKind::Criterion).collect();
    let informative = |v: usize| {
        let var = &m.vars[v];
        let constant = var.utility.windows(2).all(|w| w[0] == w[1]);
        let weighted = var.weight.as_ref().is_some_and(|w| !w.is_zero());
        weighted && !constant
    };
    let good: Vec<&str> =
        criteria.iter().filter(|&&v| informative(v) && sensitive[v]).map(|&v| m.vars[v].name.as_str()).collect();
    let span = spans.get(Site::Network(NetId::Mcdm));
    if !good.is_empty() {
        return Obligation {
            id,
            kind: Kind::UtilitiesDistinguish,
            status: Status::Proved,
            message: format!("criteria {} have non-constant utilities and depend on the placement", good.join(", ")),
            span,
            counterexample: None,
            discharge: Default::default(),
        };
    }
    let reason = if criteria.iter().all(|&v| !informative(v)) {
        "every criterion's utilities are constant (or its weight is 0): each placement scores the sum of the weights, the paper's degenerate formula"
    } else {
        "no criterion with non-constant utilities depends on the placement decision"
    };
    Obligation {
        id,
        kind: Kind::UtilitiesDistinguish,
        status: Status::Refuted,
        message: format!("expected utility cannot distinguish placements: {reason}"),
        span,
        counterexample: Some(json!({"criteria": criteria.iter().map(|&v| m.vars[v].name.clone()).collect::<Vec<_>>()})),
        discharge: Default::default(),
    }
}

/// True when two configurations differing only in parent `k` get different distributions.
fn varies_with(net: &Network, cpt: &Cpt, k: usize) -> bool {
    let ex = expand(net, cpt);
    let cards = crate::model::expand::parent_cards(net, cpt);
    let stride: usize = cards[k + 1..].iter().product();
    (0..ex.row_of.len()).any(|cfg| {
        let digit = (cfg / stride) % cards[k];
        digit + 1 < cards[k] && {
            let other = cfg + stride;
            match (ex.row_of[cfg], ex.row_of[other]) {
                (Some(a), Some(b)) => cpt.rows[a].probs != cpt.rows[b].probs,
                _ => false,
            }
        }
    })
}

/// Positive and below f64's smallest normal: a number the f64 engine would hold with lost
/// digits, and the bundle reader refuses (a renormalised row can make one from literals
/// that are each in range).
fn subnormal(p: &Q) -> bool {
    static MIN: std::sync::LazyLock<Q> = std::sync::LazyLock::new(|| Q::from_float(f64::MIN_POSITIVE).expect("finite"));
    p.is_positive() && *p < *MIN
}
