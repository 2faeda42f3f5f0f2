//! The decision claims: su_on_failure, su_reachable, scenario_reachable.
//!
//! su_on_failure: at every belief over the reachable support and every slice evidence in
//! which a declared failure is observed (P(e) > 0), the network's own decision is the
//! emergency scenario. Three backends discharge it:
//! - structural: with only the failure observed, no non-emergency state has probability
//!   above 0 at any vertex (exact, in the boolean semiring); more evidence only removes
//!   mass, so the emergency state is the only one left;
//! - exact: every vertex times every completion of the evidence (every other observed
//!   variable in one of its states). Complete without threshold rules: the emergency's
//!   region is then an intersection of half-spaces, so a counterexample belief exists iff
//!   one exists at a vertex, and an unobserved variable's joint is the sum of its
//!   completions' joints, so a decision held by every completion holds for their sum;
//! - z3: one QF_LRA query per evidence (completions without rules, every partial evidence
//!   with rules) over a symbolic belief.
//!
//! Counterexamples are re-checked in exact rationals, then searched for a concrete trace
//! from slice 0 (`explore`).

use super::context::{Cx, Evidence, Joint, Vertex};
use super::evidence::MAX_EVIDENCE;
use super::evidence::{describe, failure_evidence};
use super::explore::{Explorer, Trace};
#[cfg(feature = "verify")]
use super::smt;
use super::{Backend, Discharge, Kind, Obligation, Options, SmtQuery, Status, Witness};
use crate::model::num::show;
use crate::model::{Site, SpanTable};
use serde_json::{Value, json};
use std::time::Instant;

fn state_name<'a>(cx: &'a Cx<'_>, s: u16) -> &'a str {
    &cx.net.vars[cx.decision].states[s as usize]
}

fn posterior_json(cx: &Cx<'_>, joint: &Joint<crate::model::Q>) -> Value {
    let post = joint.posterior();
    let m: serde_json::Map<String, Value> = post
        .iter()
        .enumerate()
        .map(|(s, p)| {
            (state_name(cx, s as u16).to_string(), json!({"exact": show(p), "f64": crate::model::num::to_f64(p)}))
        })
        .collect();
    Value::Object(m)
}

/// A re-checked counterexample to su_on_failure: the belief, the evidence, the decision.
struct Counter {
    vertex: Vertex,
    belief: Option<Vec<crate::model::Q>>,
    evidence: Evidence,
    decision: u16,
}

fn counter_json(cx: &Cx<'_>, c: &Counter) -> Value {
    let posterior = if cx.exact_ok() {
        posterior_json(cx, &cx.joint_exact(c.belief.as_deref(), &c.evidence))
    } else {
        json!(cx.joint_f64(c.vertex, &c.evidence).posterior())
    };
    let belief = match &c.belief {
        None => json!("slice 0 (no incoming belief)"),
        Some(b) => {
            let m: serde_json::Map<String, Value> = b
                .iter()
                .enumerate()
                .filter(|(_, p)| !num_traits::Zero::is_zero(*p))
                .map(|(i, p)| (cx.describe_state(i as u32), json!(show(p))))
                .collect();
            Value::Object(m)
        }
    };
    json!({
        "slice": if c.vertex == Vertex::Initial { "initial" } else { "transition" },
        "belief": belief,
        "evidence": cx.describe_evidence(&c.evidence),
        "decision": state_name(cx, c.decision),
        "posterior": posterior,
        "emergency": state_name(cx, cx.emergency),
    })
}

/// Structural: with only failure `f` observed, no non-emergency state has mass anywhere.
fn structural(cx: &Cx<'_>) -> bool {
    if !cx.affordable(2 * (cx.vertices().len() * cx.net.failures.len()) as u64) {
        return false;
    }
    // A zero threshold would fire for a state with posterior 0.
    let zero_rule = cx.thresholds_q.iter().any(|(s, p)| *s != cx.emergency && num_traits::Zero::is_zero(p));
    !zero_rule
        && cx.net.failures.iter().all(|&(v, s)| {
            let mut ev = vec![None; cx.net.vars.len()];
            ev[v] = Some(s as u16);
            cx.vertices().into_iter().all(|vx| {
                let j = cx.joint_bool(vx, &ev);
                j.by_state.iter().enumerate().all(|(k, &nz)| !nz || k == cx.emergency as usize)
            })
        })
}

/// Exact: vertices times completions. Returns the first counterexample and the count.
fn exact(cx: &Cx<'_>, evidence: &[Evidence]) -> (Option<Counter>, u64) {
    let mut n = 0u64;
    for vertex in cx.vertices() {
        for ev in evidence {
            n += 1;
            if cx.decide_at(vertex, ev).is_some_and(|d| d != cx.emergency) {
                // Re-checked in exact rationals before it is called a counterexample.
                let belief = cx.point_mass_exact(vertex);
                if let Some(d) = cx.decide_exact(&cx.joint_exact(belief.as_deref(), ev)).filter(|&d| d != cx.emergency)
                {
                    return (Some(Counter { vertex, belief, evidence: ev.clone(), decision: d }), n);
                }
            }
        }
    }
    (None, n)
}

/// z3: one query per slice kind and evidence. `Err` when z3 could not decide a query or
/// its belief does not re-check in exact rationals (then the claim is `unknown`).
#[cfg(feature = "verify")]
fn z3(
    cx: &Cx<'_>,
    evidence: &[Evidence],
    smt: &mut Vec<SmtQuery>,
    id: &str,
    emit: bool,
) -> Result<(Option<Counter>, u64), String> {
    let mut n = 0u64;
    let kinds: Vec<Vertex> =
        if cx.support.is_empty() { vec![Vertex::Initial] } else { vec![Vertex::Initial, Vertex::State(0)] };
    for at in kinds {
        for ev in evidence {
            let answer = smt::query(cx, at, ev, cx.emergency, false);
            n += answer.size as u64;
            if emit {
                smt.push(SmtQuery { name: format!("{id}.{}", smt.len()), text: answer.smt2.clone(), sat: answer.sat });
            }
            if answer.unknown {
                return Err(format!("z3 answered unknown on {}", describe(cx, ev)));
            }
            if answer.sat {
                // Re-check the solver's belief exactly before calling it a counterexample.
                let belief = answer.belief.clone();
                let joint = cx.joint_exact(belief.as_deref(), ev);
                return match cx.decide_exact(&joint).filter(|&d| d != cx.emergency) {
                    Some(d) => Ok((Some(Counter { vertex: at, belief, evidence: ev.clone(), decision: d }), n)),
                    None => Err(format!("z3's belief for {} does not re-check in exact rationals", describe(cx, ev))),
                };
            }
        }
    }
    Ok((None, n))
}

/// A build without the `verify` feature has no z3: the claims it would decide stay `unknown`.
#[cfg(not(feature = "verify"))]
fn z3(_: &Cx<'_>, _: &[Evidence], _: &mut Vec<SmtQuery>, _: &str, _: bool) -> Result<(Option<Counter>, u64), String> {
    Err("not decided: this build of sortie has no z3 (the `verify` feature)".into())
}

/// Discharges every decision claim of the model.
/// `su_on_failure` (z3) and the reachability search (exact) do not depend on each other, so
/// they run on two threads.
pub fn check_decisions(cx: &Cx<'_>, spans: &SpanTable, opts: &Options, smt: &mut Vec<SmtQuery>) -> Vec<Obligation> {
    let (su, reached) = std::thread::scope(|s| {
        let su = s.spawn(|| {
            let mut queries = Vec::new();
            (su_on_failure(cx, spans, opts, &mut queries), queries)
        });
        let mut explorer = Explorer::new(cx);
        let reached = super::reach::scenario_reachable(cx, spans, opts, &mut explorer);
        (su.join().unwrap_or_else(|e| std::panic::resume_unwind(e)), reached)
    });
    let ((su, queries), mut out) = (su, Vec::new());
    smt.extend(queries);
    let su_proved = su.status == Status::Proved;
    let su_eps = su.discharge.robustness.clone();
    out.push(su);
    out.push(su_reachable(cx, spans, su_proved, su_eps));
    out.extend(reached);
    out
}

pub(super) fn su_on_failure(cx: &Cx<'_>, spans: &SpanTable, opts: &Options, smt: &mut Vec<SmtQuery>) -> Obligation {
    let start = Instant::now();
    let id = "su_on_failure:dbn".to_string();
    let span = cx
        .net
        .failures
        .first()
        .map_or(spans.get(Site::Network(crate::model::NetId::Dbn)), |_| spans.get(Site::Failure(0)));
    let su = state_name(cx, cx.emergency).to_string();
    let mk = |status, message: String, counterexample, discharge| Obligation {
        id: id.clone(),
        kind: Kind::SuOnFailure,
        status,
        message,
        span,
        counterexample,
        discharge,
    };
    if cx.net.failures.is_empty() {
        let d = Discharge { backend: Some(Backend::Structural), ..Discharge::timed(start) };
        return mk(Status::Proved, "no `failure` is declared (vacuous)".into(), None, d);
    }
    let rules = !cx.thresholds.is_empty();
    let backend = opts.backend.resolve(|| structural(cx), rules);
    let evidence = match backend {
        Backend::Structural => Some(Vec::new()),
        Backend::Exact => failure_evidence(cx, false),
        Backend::Z3 => failure_evidence(cx, rules),
    };
    let Some(evidence) = evidence else {
        let d = Discharge { backend: Some(backend), ..Discharge::timed(start) };
        return mk(Status::Unknown, format!("more than {MAX_EVIDENCE} evidence combinations"), None, d);
    };
    let passes = match backend {
        Backend::Structural => cx.net.failures.len() as u64,
        Backend::Exact => evidence.len() as u64,
        Backend::Z3 => evidence.len() as u64 * cx.n_states() as u64 / cx.vertices().len().max(1) as u64,
    };
    if !cx.affordable(passes.saturating_mul(2 * cx.vertices().len() as u64)) {
        let d = Discharge { backend: Some(backend), ..Discharge::timed(start) };
        return mk(Status::Unknown, too_large(cx, evidence.len()), None, d);
    }
    let (counter, size) = match backend {
        Backend::Structural => {
            if structural(cx) {
                (None, (cx.vertices().len() * cx.net.failures.len()) as u64)
            } else {
                let d = Discharge { backend: Some(backend), ..Discharge::timed(start) };
                return mk(Status::Unknown, "the structural argument does not apply".into(), None, d);
            }
        }
        Backend::Exact => exact(cx, &evidence),
        Backend::Z3 => match z3(cx, &evidence, smt, &id, opts.emit_smt) {
            Ok(r) => r,
            Err(why) => {
                let d = Discharge { backend: Some(backend), ..Discharge::timed(start) };
                return mk(Status::Unknown, why, None, d);
            }
        },
    };
    let Some(counter) = counter else {
        let robustness = opts.robustness.then(|| super::robust::su_on_failure(cx));
        let what = match backend {
            Backend::Structural => {
                "with a failure observed only the emergency state has probability above 0".to_string()
            }
            _ => format!("{} belief vertices x {} evidence combinations", cx.vertices().len(), evidence.len()),
        };
        let d = Discharge { backend: Some(backend), query_size: size, robustness, ..Discharge::timed(start) };
        return mk(Status::Proved, proved_message(cx, &su, &what), None, d);
    };
    let base = || Discharge { backend: Some(backend), query_size: size, ..Discharge::timed(start) };
    su_counterexample(cx, &counter, rules, &id, &base, &mk)
}

/// su_on_failure's message when proved. Hysteresis and dwell never hold the emergency back
/// (`compiled::decide::Holds`), so the network's decision is flown whatever the decision state.
fn proved_message(cx: &Cx<'_>, su: &str, what: &str) -> String {
    let held = if cx.holds.any { "; hysteresis and dwell never hold it back" } else { "" };
    format!("an observed failure makes the network decide {su} ({what}){held}")
}

/// Why su_on_failure is unknown when its passes exceed the work budget.
fn too_large(cx: &Cx<'_>, n_evidence: usize) -> String {
    format!(
        "too large to decide here: {} belief vertices x {} evidence combination(s) over a plan of {} nodes exceeds the budget of {} node evaluations",
        cx.vertices().len(),
        n_evidence.max(cx.net.failures.len()),
        cx.transition.plan.nodes.len(),
        super::context::MAX_WORK
    )
}

/// A belief that decides other than Su on a failure: refuted when a trace from slice 0
/// reaches it (the witness), unknown when none within the horizon does.
fn su_counterexample(
    cx: &Cx<'_>,
    counter: &Counter,
    rules: bool,
    id: &str,
    base: &dyn Fn() -> Discharge,
    mk: &dyn Fn(Status, String, Option<Value>, Discharge) -> Obligation,
) -> Obligation {
    let su = state_name(cx, cx.emergency);
    // A counterexample belief; is it reachable? Search a trace from slice 0.
    let mut cex = counter_json(cx, counter);
    let failure_sets = failure_evidence(cx, rules).or_else(|| failure_evidence(cx, false)).unwrap_or_default();
    let mut explorer = Explorer::new(cx);
    let found = explorer.find(cx.model.mission.horizon, &failure_sets, |d| d != cx.emergency);
    let decided = state_name(cx, counter.decision).to_string();
    match found {
        Some(trace) => {
            cex["trace"] = trace_json(cx, &trace);
            let d = Discharge {
                witnesses: vec![Witness { name: id.to_string(), trace: trace.evidence.clone() }],
                ..base()
            };
            let msg = format!(
                "with {} the network decides {} at slice {}, not {su} (witness trace of {} slice(s))",
                describe(cx, trace.evidence.last().map_or(&[][..], |e| e.as_slice())),
                state_name(cx, trace.decision),
                trace.evidence.len() - 1,
                trace.evidence.len()
            );
            mk(Status::Refuted, msg, Some(cex), d)
        }
        None => {
            let d = base();
            let msg = format!(
                "a belief over the reachable support decides {decided} on a failure, but no trace within the horizon \
                 of {} slice(s) reaches it ({}); over-approximation: every belief over the interface states that can \
                 carry mass",
                cx.model.mission.horizon,
                explorer.summary()
            );
            mk(Status::Unknown, msg, Some(cex), d)
        }
    }
}

/// A trace as JSON: one object of observations per slice.
pub fn trace_json(cx: &Cx<'_>, trace: &Trace) -> Value {
    Value::Array(trace.evidence.iter().map(|ev| Value::Object(cx.describe_evidence(ev))).collect())
}

/// su_reachable: from every reachable belief some evidence leads to the emergency. Holds
/// when su_on_failure does and, from every vertex, some declared failure can be observed
/// (P > 0, exactly): any belief puts mass on a vertex, so that failure is possible there too.
fn su_reachable(cx: &Cx<'_>, spans: &SpanTable, su_proved: bool, eps: Option<super::Robustness>) -> Obligation {
    let start = Instant::now();
    let su = state_name(cx, cx.emergency).to_string();
    let span = spans.get(Site::Scenario(cx.model.scenarios.iter().position(|s| s.emergency).unwrap_or(0)));
    let mk = |status, message, counterexample, discharge| Obligation {
        id: "su_reachable:dbn".into(),
        kind: Kind::SuReachable,
        status,
        message,
        span,
        counterexample,
        discharge,
    };
    if !su_proved {
        let d = Discharge { backend: Some(Backend::Exact), ..Discharge::timed(start) };
        return mk(Status::Unknown, "follows from su_on_failure, which does not hold".into(), None, d);
    }
    let vertices = cx.vertices();
    if !cx.affordable(2 * (vertices.len() * cx.net.failures.len()) as u64) {
        let d = Discharge { backend: Some(Backend::Exact), ..Discharge::timed(start) };
        return mk(Status::Unknown, "too many belief vertices to check here".into(), None, d);
    }
    for &vx in &vertices {
        let possible = cx.net.failures.iter().any(|&(v, s)| {
            let mut ev = vec![None; cx.net.vars.len()];
            ev[v] = Some(s as u16);
            cx.joint_bool(vx, &ev).total
        });
        if !possible {
            let at = match vx {
                Vertex::Initial => "slice 0".to_string(),
                Vertex::State(i) => format!("the interface state {}", cx.describe_state(i)),
            };
            let d = Discharge { backend: Some(Backend::Exact), ..Discharge::timed(start) };
            let msg = format!("from {at} no declared failure can be observed, so nothing is known to lead to {su}");
            return mk(Status::Unknown, msg, Some(json!({"from": at})), d);
        }
    }
    // Under a perturbation below the smallest positive entry no possible failure becomes
    // impossible, so the claim survives as long as su_on_failure does and that holds.
    let smallest = cx.initial.f.iter().chain(&cx.transition.f).copied().filter(|&p| p > 0.0).fold(1.0f64, f64::min);
    let robustness = eps.map(|r| {
        if r.epsilon < smallest {
            r
        } else {
            super::Robustness {
                epsilon: smallest.next_down(),
                note: Some("bounded by the smallest positive CPT entry".into()),
            }
        }
    });
    let d = Discharge {
        backend: Some(Backend::Exact),
        query_size: (vertices.len() * cx.net.failures.len()) as u64,
        robustness,
        ..Discharge::timed(start)
    };
    let msg =
        format!("from each of the {} belief vertices a declared failure is possible and decides {su}", vertices.len());
    mk(Status::Proved, msg, None, d)
}
