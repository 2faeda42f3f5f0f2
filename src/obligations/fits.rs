//! placement_fits: every scenario that can be decided, the fallback and the emergency
//! scenario has a feasible placement for every combination of the MCDM's external factors
//! (each observed in one of its states or unobserved), and the engine's choice is one.
//!
//! Feasibility is `model::placement::fit` (exact resources; the SW schedule exact behind
//! LPT), the same function the engine decides with; the choice is the engine's `Decider`.

use super::{Backend, Discharge, Kind, Obligation, Status};
use crate::decide::Decider;
use crate::model::num::show;
use crate::model::placement::Infeasible;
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
        Infeasible::Deadline { latency_ms, deadline_ms, .. } => {
            json!({"resource": "latency_ms", "used": show(latency_ms), "capacity": show(deadline_ms), "overrun": show(&(latency_ms - deadline_ms))})
        }
        other => json!({"reason": other.to_string()}),
    }
}

/// The refutation: scenario `name` (index `s`) has no feasible placement under the
/// external evidence `ev`; why each alternative fails.
fn no_placement(
    model: &Model,
    spans: &SpanTable,
    dec: &Decider,
    (name, s): (&str, u16),
    emergency: Option<usize>,
    ev: &[Option<u16>],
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
    Obligation {
        id: "placement_fits:mission".into(),
        kind: Kind::PlacementFits,
        status: Status::Refuted,
        message: format!(
            "`{name}`{role} has no feasible placement{}: {} (the decision core's reservation is {})",
            if factors.is_empty() { String::new() } else { " with the factors observed as given".into() },
            if why.is_empty() { "it has no placement alternatives".into() } else { why.join("; ") },
            model.decision_core_source
        ),
        span: spans.get(site),
        counterexample: Some(json!({"scenario": name, "factors": factors, "alternatives": alternatives})),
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
    for &s in &targets {
        for alt in dec.alternatives(s) {
            if alt.fit.lpt_ms.is_some() {
                lpt_differs.push(format!("{} {}", states[s as usize], alt.name));
            }
        }
        for ev in &combos {
            checked += 1;
            if dec.place(s, ev).is_some() {
                continue;
            }
            let discharge = Discharge { backend: Some(Backend::Exact), query_size: checked, ..Discharge::timed(start) };
            return no_placement(model, spans, &dec, (&states[s as usize], s), emergency, ev, discharge);
        }
    }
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
            "{} scenario(s) x {} external-factor combination(s): a feasible placement exists and is the one chosen{note}; the decision core's reservation is {}",
            targets.len(),
            combos.len(),
            model.decision_core_source
        ),
        span: spans.get(Site::Platform),
        counterexample: None,
        discharge: Discharge { backend: Some(Backend::Exact), query_size: checked, ..Discharge::timed(start) },
    }
}
