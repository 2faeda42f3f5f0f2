//! placement_fits: every scenario that can be decided, the fallback and the emergency
//! scenario has a feasible placement for every combination of the MCDM's external factors
//! (each observed in one of its states or unobserved), and the engine's choice is one.
//!
//! Feasibility is `model::placement::fit_loaded` (exact resources; the SW schedule exact
//! behind LPT), the same function the engine decides with; the choice is the engine's
//! `Decider`. With reconfigurable regions the check runs in every configuration of the
//! regions reachable from take-off by the chosen placements (any checked scenario may
//! follow any other), so a placement that fits except for a load is refuted with the
//! (loaded, chosen) transition and the choices that loaded it.

use super::{Backend, Discharge, Kind, Obligation, Status};
use crate::decide::Decider;
use crate::model::num::show;
use crate::model::placement::Infeasible;
use crate::model::regions::{Configurations, describe as describe_loaded};
use crate::model::{Model, Site, SpanTable, VarKind};
use serde_json::{Value, json};
use std::time::Instant;

/// Every combination of the MCDM's externals, each observed or not, as MCDM evidence.
fn external_space(model: &Model) -> Vec<Vec<Option<u16>>> {
    let Some(m) = &model.mcdm else { return vec![Vec::new()] };
    let ext: Vec<usize> = (0..m.vars.len()).filter(|&v| m.vars[v].kind == VarKind::External).collect();
    let mut out = vec![vec![None; m.vars.len()]];
    for &v in &ext {
        out = out
            .into_iter()
            .flat_map(|ev| {
                (0..=m.vars[v].states.len()).map(move |k| {
                    let mut e = ev.clone();
                    e[v] = k.checked_sub(1).map(|s| s as u16);
                    e
                })
            })
            .collect();
    }
    out
}

fn reason_json(r: &Infeasible) -> Value {
    match r {
        Infeasible::Overrun { resource, used, capacity } => {
            json!({"resource": resource.name(), "used": show(used), "capacity": capacity, "overrun": show(&(used - crate::model::Q::from_integer((*capacity).into())))})
        }
        Infeasible::Deadline { latency_ms, deadline_ms, load_ms, .. } => {
            let mut v = json!({"resource": "latency_ms", "used": show(latency_ms), "capacity": show(deadline_ms), "overrun": show(&(latency_ms - deadline_ms))});
            if !num_traits::Zero::is_zero(load_ms) {
                v["load_ms"] = json!(show(load_ms));
            }
            v
        }
        other => json!({"reason": other.to_string()}),
    }
}

/// How the regions came to hold a configuration: the choices from take-off, each
/// (scenario, placement name).
type Path = Vec<(String, String)>;

/// The refutation: scenario `name` (index `s`) has no feasible placement under the
/// external evidence `ev` when the regions hold the decider's configuration (reached by
/// `path`); why each alternative fails.
#[allow(clippy::too_many_arguments)]
fn no_placement(
    model: &Model,
    spans: &SpanTable,
    dec: &Decider,
    (name, s): (&str, u16),
    emergency: Option<usize>,
    ev: &[Option<u16>],
    path: &Path,
    discharge: Discharge,
) -> Obligation {
    let dbn = &model.dbn;
    let factors: serde_json::Map<String, Value> = model
        .mcdm
        .iter()
        .flat_map(|m| {
            ev.iter()
                .enumerate()
                .filter_map(|(v, o)| o.map(|o| (m.vars[v].name.clone(), json!(m.vars[v].states[o as usize]))))
        })
        .collect();
    let alternatives: Vec<Value> = dec
        .alternatives(s)
        .iter()
        .map(|a| json!({"placement": a.name, "reasons": a.fit.reasons.iter().map(reason_json).collect::<Vec<_>>(), "eu": a.eu}))
        .collect();
    let why = dec
        .alternatives(s)
        .iter()
        .map(|a| {
            format!("{}: {}", a.name, a.fit.infeasible().unwrap_or_else(|| "the MCDM rules the factors out".into()))
        })
        .collect::<Vec<_>>();
    let role = if Some(s as usize) == emergency {
        " (the emergency scenario)"
    } else if dbn.fallback == Some(s as usize) {
        " (the fallback)"
    } else {
        ""
    };
    let site = model.scenarios.iter().position(|sc| sc.id == *name).map_or(Site::Platform, Site::Scenario);
    let mut counterexample = json!({"scenario": name, "factors": factors, "alternatives": alternatives});
    let configs = Configurations::of(model);
    let loaded = describe_loaded(model, &configs.decode(dec.config()));
    let (held, after) = if model.platform.regions.is_empty() {
        (String::new(), String::new())
    } else {
        let flown: Vec<String> = path.iter().map(|(s, p)| format!("{s} ({p})")).collect();
        let after =
            if flown.is_empty() { "at take-off".to_string() } else { format!("after {}", flown.join(", then ")) };
        counterexample["loaded"] = json!(loaded);
        counterexample["path"] = path.iter().map(|(s, p)| json!({"scenario": s, "placement": p})).collect();
        (format!(" while the regions hold {loaded}"), format!(" ({after})"))
    };
    Obligation {
        id: "placement_fits:mission".into(),
        kind: Kind::PlacementFits,
        status: Status::Refuted,
        message: format!(
            "`{name}`{role} has no feasible placement{held}{after}{}: {} (the decision core's reservation is {})",
            if factors.is_empty() { String::new() } else { " with the factors observed as given".into() },
            if why.is_empty() { "it has no placement alternatives".into() } else { why.join("; ") },
            model.decision_core_source
        ),
        span: spans.get(site),
        counterexample: Some(counterexample),
        discharge,
    }
}

/// The obligation over `scenarios` (indices into the decision states: the decidable ones).
pub fn placement_fits(model: &Model, spans: &SpanTable, decidable: &[u16]) -> Obligation {
    let start = Instant::now();
    let dbn = &model.dbn;
    let states: Vec<String> = dbn.decision().map_or_else(Vec::new, |d| dbn.vars[d].states.clone());
    let mut dec = Decider::new(model);
    let mut targets: Vec<u16> = decidable.to_vec();
    let emergency = states.iter().position(|s| model.scenarios.iter().any(|sc| sc.id == *s && sc.emergency));
    targets.extend(dbn.fallback.iter().chain(emergency.as_ref()).map(|&s| s as u16));
    targets.sort_unstable();
    targets.dedup();
    let combos = external_space(model);
    let mut checked = 0u64;
    let mut lpt_differs = Vec::new();
    // Breadth first over the configurations the chosen placements reach from take-off.
    let mut paths: Vec<Option<Path>> = vec![None; dec.n_configs()];
    paths[0] = Some(Vec::new());
    let mut queue = std::collections::VecDeque::from([0usize]);
    while let Some(c) = queue.pop_front() {
        dec.set_config(c);
        let path = paths[c].clone().unwrap_or_default();
        for &s in &targets {
            for alt in dec.alternatives(s) {
                let entry = format!("{} {}", states[s as usize], alt.name);
                if alt.fit.lpt_ms.is_some() && !lpt_differs.contains(&entry) {
                    lpt_differs.push(entry);
                }
            }
            for ev in &combos {
                checked += 1;
                let Some(k) = dec.place(s, ev) else {
                    let discharge =
                        Discharge { backend: Some(Backend::Exact), query_size: checked, ..Discharge::timed(start) };
                    let scenario = (states[s as usize].as_str(), s);
                    return no_placement(model, spans, &dec, scenario, emergency, ev, &path, discharge);
                };
                let alt = &dec.alternatives(s)[k];
                if paths[alt.next].is_none() {
                    let mut longer = path.clone();
                    longer.push((states[s as usize].clone(), alt.name.clone()));
                    paths[alt.next] = Some(longer);
                    queue.push_back(alt.next);
                }
            }
        }
    }
    let reached = paths.iter().filter(|p| p.is_some()).count();
    let regions = if model.platform.regions.is_empty() {
        String::new()
    } else {
        format!(" x {reached} reachable configuration(s) of the regions (of {})", dec.n_configs())
    };
    let note = if lpt_differs.is_empty() {
        String::new()
    } else {
        format!("; the exact SW schedule fits where LPT does not for {}", lpt_differs.join(", "))
    };
    Obligation {
        id: "placement_fits:mission".into(),
        kind: Kind::PlacementFits,
        status: Status::Proved,
        message: format!(
            "{} scenario(s) x {} external-factor combination(s){regions}: a feasible placement exists and is the one chosen{note}; the decision core's reservation is {}",
            targets.len(),
            combos.len(),
            model.decision_core_source
        ),
        span: spans.get(Site::Platform),
        counterexample: None,
        discharge: Discharge { backend: Some(Backend::Exact), query_size: checked, ..Discharge::timed(start) },
    }
}
