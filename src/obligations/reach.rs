//! scenario_reachable: every scenario is the decision at some slice of some evidence trace
//! within the mission's horizon (the failure rule, hysteresis and dwell included,
//! placement fallback not).
//!
//! Proved by a witness trace from belief exploration (replayed exactly). Refuted when the
//! exploration stayed exhaustive up to the horizon without deciding the scenario, or
//! structurally: the scenario has probability 0 at every belief vertex with no evidence
//! (so with any evidence), and no zero threshold can pick it. Otherwise unknown.

use super::context::Cx;
use super::evidence::evidence_space;
use super::explore::Explorer;
use super::{Backend, Discharge, Kind, Obligation, Options, Status, Witness};
use crate::model::{Site, SpanTable};
use serde_json::json;
use std::time::Instant;

/// The largest evidence alphabet explored with unobserved cells; above it, completions
/// and the empty evidence only.
const MAX_ALPHABET: usize = 8192;

/// The alphabet: every partial evidence when small enough (then `true`: it is every
/// evidence), else every completion plus the empty evidence and each single observation
/// (then a search over it is not exhaustive).
pub(super) fn alphabet(cx: &Cx<'_>) -> (Vec<super::context::Evidence>, bool) {
    if let Some(a) = evidence_space(cx, true).filter(|a| a.len() <= MAX_ALPHABET) {
        return (a, true);
    }
    let mut a = evidence_space(cx, false).filter(|a| a.len() <= MAX_ALPHABET).unwrap_or_default();
    let none = vec![None; cx.net.vars.len()];
    for &v in &cx.observed {
        for s in 0..cx.net.vars[v].states.len() as u16 {
            let mut ev = none.clone();
            ev[v] = Some(s);
            a.push(ev);
        }
    }
    a.push(none);
    (a, false)
}

/// Per decision state, true when it has probability 0 at every vertex with no evidence
/// and no zero threshold names it: it is never decided. All false when too large to check.
fn structurally_dead(cx: &Cx<'_>) -> Vec<bool> {
    let n = cx.n_states();
    let vertices = cx.vertices();
    if !cx.affordable(2 * vertices.len() as u64) {
        return vec![false; n];
    }
    let none = vec![None; cx.net.vars.len()];
    let mut alive = vec![false; n];
    for v in vertices {
        let j = cx.joint_bool(v, &none);
        alive.iter_mut().zip(&j.by_state).for_each(|(a, &b)| *a |= b);
    }
    (0..n as u16)
        .map(|s| {
            let zero_rule = cx.thresholds_q.iter().any(|(t, p)| *t == s && num_traits::Zero::is_zero(p));
            let failure_su = s == cx.emergency && !cx.net.failures.is_empty();
            !zero_rule && !failure_su && !alive[s as usize]
        })
        .collect()
}

/// The verdict on a scenario no trace reached: refuted when it is structurally dead or the
/// search was exhaustive, else unknown.
fn unreached(
    name: &str,
    dead: bool,
    explorer: &Explorer<'_, '_>,
    horizon: u32,
    discharge: &mut Discharge,
) -> (Status, String, Option<serde_json::Value>) {
    if dead {
        discharge.backend = Some(Backend::Structural);
        let msg = format!("`{name}` has probability 0 at every belief, so no evidence makes it the decision");
        return (
            Status::Refuted,
            msg,
            Some(json!({"scenario": name, "reason": "probability 0 at every reachable belief"})),
        );
    }
    if !explorer.beam {
        let msg =
            format!("no trace within the horizon of {horizon} slice(s) decides `{name}` ({})", explorer.summary());
        return (
            Status::Refuted,
            msg,
            Some(json!({"scenario": name, "horizon": horizon, "search": explorer.summary()})),
        );
    }
    let msg = format!("no witness found for `{name}` ({}); the search is not exhaustive", explorer.summary());
    (Status::Unknown, msg, None)
}

/// The robustness of each witness's decision (`None` where no witness was found), the
/// witnesses shared out over the machine's cores: each is independent, and together they
/// are a third of the search's time.
fn witness_robustness(cx: &Cx<'_>, found: &[Option<super::explore::Trace>]) -> Vec<Option<super::Robustness>> {
    let with: Vec<usize> = (0..found.len()).filter(|&s| found[s].is_some()).collect();
    // Under hysteresis or dwell a witness's decision rests on its whole trace's decision
    // state, which the interval filter does not carry: no figure rather than a wrong one.
    if with.is_empty() || cx.holds.any {
        return vec![None; found.len()];
    }
    let u = super::robust::Unfolded::new(cx);
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(with.len());
    let mut out = vec![None; found.len()];
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let (u, with) = (&u, &with);
                scope.spawn(move || {
                    let mine = with.iter().skip(w).step_by(workers);
                    mine.map(|&s| {
                        let trace = found[s].as_ref().expect("found");
                        (s, super::robust::trace_decision(cx, u, &trace.evidence, s as u16))
                    })
                    .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            for (s, r) in h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)) {
                out[s] = Some(r);
            }
        }
    });
    out
}

/// One obligation per decision state.
pub fn scenario_reachable(
    cx: &Cx<'_>,
    spans: &SpanTable,
    opts: &Options,
    explorer: &mut Explorer<'_, '_>,
) -> Vec<Obligation> {
    let start = Instant::now();
    let horizon = cx.model.mission.horizon;
    let (alphabet, full) = alphabet(cx);
    let found = explorer.reach(horizon, &alphabet);
    // A reduced alphabet leaves evidence unexplored: not finding a witness proves nothing.
    explorer.beam |= !full;
    let dead = structurally_dead(cx);
    let elapsed = start.elapsed().as_secs_f64() * 1e3 / cx.n_states().max(1) as f64;
    let states = &cx.net.vars[cx.decision].states;
    let mut robustness = if opts.robustness { witness_robustness(cx, &found) } else { Vec::new() };
    (0..cx.n_states() as u16)
        .map(|s| {
            let name = &states[s as usize];
            let site = cx
                .model
                .scenarios
                .iter()
                .position(|sc| sc.id == *name)
                .map_or(Site::Var(crate::model::NetId::Dbn, cx.decision), Site::Scenario);
            let mut discharge = Discharge {
                backend: Some(Backend::Exact),
                query_size: explorer.steps,
                elapsed_ms: elapsed,
                ..Discharge::default()
            };
            let (status, message, counterexample) = match &found[s as usize] {
                Some(trace) => {
                    discharge.robustness = robustness.get_mut(s as usize).and_then(Option::take);
                    discharge
                        .witnesses
                        .push(Witness { name: format!("scenario_reachable.{name}"), trace: trace.evidence.clone() });
                    let msg = format!(
                        "decided at slice {} of a witness trace ({})",
                        trace.evidence.len() - 1,
                        super::evidence::describe(cx, trace.evidence.last().map_or(&[][..], |e| e.as_slice()))
                    );
                    (Status::Proved, msg, None)
                }
                None => unreached(name, dead[s as usize], explorer, horizon, &mut discharge),
            };
            Obligation {
                id: format!("scenario_reachable:{name}"),
                kind: Kind::ScenarioReachable,
                status,
                message,
                span: spans.get(site),
                counterexample,
                discharge,
            }
        })
        .collect()
}
