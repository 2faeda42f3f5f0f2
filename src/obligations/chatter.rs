//! switches_bounded: where the spec asks (`switches K in W`), the flown scenario switches at
//! most K times in any W consecutive slices, on every evidence trace within the mission's
//! horizon (the failure rule, hysteresis and dwell included; placement fallback not).
//!
//! Proved structurally when the dwells allow no more (`structural_bound`: a scenario that
//! waits for a dwell of d is entered at least d slices after the switch before); else
//! refuted by a trace (replayed exactly) from belief exploration, or proved when that
//! exploration stayed exhaustive up to the horizon without finding one; otherwise unknown.

use super::context::Cx;
use super::explore::{Explorer, replay_flown};
use super::{Backend, Discharge, Kind, Obligation, Status, Witness};
use crate::model::{Site, SpanTable};
use serde_json::json;
use std::time::Instant;

/// The most switches any W slices can hold whatever the evidence, from the decision rules
/// alone. A switch into a scenario that bypasses the holds (the emergency, an `immediate`
/// rule's) may come at any slice; a switch into any other scenario comes at least its dwell
/// after the switch before (the dwell counts slices in which it leads the held scenario, and
/// every switch starts the count again). With the emergency the only bypass, two switches
/// into it are never adjacent (leaving it is a switch into another). Maximised over the
/// W - 1 slice boundaries by dynamic programming.
pub fn structural_bound(cx: &Cx<'_>, window: u32) -> u32 {
    let n = cx.n_states() as u16;
    let bypass: Vec<u16> = (0..n)
        .filter(|&s| s == cx.emergency || cx.net.thresholds.iter().any(|t| t.immediate && t.state == s as usize))
        .collect();
    let dwell = (0..n)
        .filter(|s| !bypass.contains(s))
        .map(|s| cx.model.hold_of(s as usize).dwell.unwrap_or(1).max(1))
        .min()
        .unwrap_or(u32::MAX);
    max_switches(window, dwell, bypass.len())
}

/// The most switches `window` consecutive slices can hold when every scenario but
/// `bypasses` of them waits at least `dwell` slices in a row to be entered (the dwell DP of
/// `structural_bound`; one bypass scenario is never entered twice in a row).
pub fn max_switches(window: u32, dwell: u32, bypasses: usize) -> u32 {
    let d = dwell.clamp(1, window.max(1)) as usize;
    let slots = window.saturating_sub(1) as usize;
    let lone_bypass = bypasses <= 1;
    // best[gap][kind]: most switches so far, `gap` boundaries since the last one (capped at
    // d; d for none yet), the last one a bypass (1) or not (0).
    const NONE: i64 = i64::MIN / 2;
    let mut best = vec![[NONE; 2]; d + 1];
    best[d][0] = 0;
    for _ in 0..slots {
        let mut next = vec![[NONE; 2]; d + 1];
        for (gap, row) in best.iter().enumerate() {
            for (kind, &b) in row.iter().enumerate() {
                if b == NONE {
                    continue;
                }
                let later = (gap + 1).min(d);
                next[later][kind] = next[later][kind].max(b);
                if gap + 1 >= d {
                    next[0][0] = next[0][0].max(b + 1);
                }
                // Two switches into the one bypass scenario in a row are one stay.
                if !(bypasses == 0 || (lone_bypass && kind == 1)) {
                    next[0][1] = next[0][1].max(b + 1);
                }
            }
        }
        best = next;
    }
    best.iter().flatten().copied().max().unwrap_or(0).max(0) as u32
}

/// The obligation, when the network declares `switches K in W`.
pub fn switches_bounded(cx: &Cx<'_>, spans: &SpanTable) -> Option<Obligation> {
    let limit = cx.net.switch_limit?;
    let start = Instant::now();
    let (k, w) = (limit.at_most, limit.window);
    let bound = structural_bound(cx, w);
    if bound <= k {
        let msg = format!(
            "on every trace, at most {bound} switch(es) in any {w} slices: the dwells allow no more (at most {k} asked)"
        );
        let discharge = Discharge { backend: Some(Backend::Structural), ..Discharge::timed(start) };
        return Some(obligation(spans, Status::Proved, msg, None, discharge));
    }
    let horizon = cx.model.mission.horizon;
    // A narrow search first (completions and no evidence): it reaches deep cheaply, which
    // is what a refutation needs; then every partial evidence, which can prove.
    let mut narrow = Explorer::new(cx);
    let mut found = narrow.chatter(horizon, &super::explore::transitions(cx), (k, w));
    let mut explorer = Explorer::new(cx);
    if found.is_none() {
        let (alphabet, full) = super::reach::alphabet(cx);
        found = explorer.chatter(horizon, &alphabet, (k, w));
        explorer.beam |= !full;
    }
    explorer.steps += narrow.steps;
    let states = &cx.net.vars[cx.decision].states;
    let mut discharge =
        Discharge { backend: Some(Backend::Exact), query_size: explorer.steps, ..Discharge::timed(start) };
    let (status, message, counterexample) = match found {
        Some(trace) => {
            let flown = replay_flown(cx, &trace.evidence).unwrap_or_default();
            let names: Vec<&str> = flown.iter().map(|&s| states[s as usize].as_str()).collect();
            let switches = flown.windows(2).filter(|p| p[0] != p[1]).count();
            discharge.witnesses.push(Witness { name: "switches_bounded".into(), trace: trace.evidence });
            let msg = format!(
                "a trace of {} slice(s) flies {} ({switches} switch(es)): more than {k} in {w} slices",
                names.len(),
                names.join(" ")
            );
            (Status::Refuted, msg, Some(json!({"flown": names, "at_most": k, "window": w})))
        }
        None if !explorer.beam => (
            Status::Proved,
            format!(
                "on every trace within the horizon of {horizon} slice(s), at most {k} switch(es) in any {w} slices ({})",
                explorer.summary()
            ),
            None,
        ),
        None => (
            Status::Unknown,
            format!(
                "no trace with more than {k} switch(es) in {w} slices found ({}); the search is not exhaustive, and the dwells alone allow {bound}",
                explorer.summary()
            ),
            None,
        ),
    };
    discharge.elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    Some(obligation(spans, status, message, counterexample, discharge))
}

fn obligation(
    spans: &SpanTable,
    status: Status,
    message: String,
    counterexample: Option<serde_json::Value>,
    discharge: Discharge,
) -> Obligation {
    Obligation {
        id: "switches_bounded:dbn".into(),
        kind: Kind::SwitchesBounded,
        status,
        message,
        span: spans.get(Site::Switches),
        counterexample,
        discharge,
    }
}
