//! Belief exploration from slice 0: concrete evidence traces that witness a decision.
//!
//! Level by level up to the mission's horizon, every belief of the frontier is stepped
//! with every evidence of an alphabet (f64 filter; equal beliefs merged). When a level
//! holds more than `MAX_FRONTIER` beliefs, the search keeps, for each decision state not
//! yet witnessed, the beliefs that predict it most (a beam), and is no longer exhaustive:
//! it can still find witnesses, but not finding one proves nothing. Every witness is
//! replayed in exact rationals before it is returned (on plans too large for exact
//! arithmetic, its f64 decision had a wide margin instead; see `Cx::exact_ok`).

use super::context::{Cx, Evidence, Joint, Verdict};
use crate::compiled::decide::Held;
use crate::model::Q;
use num_traits::Zero;
use std::collections::HashSet;

/// Beliefs per level before the search becomes a beam.
pub const MAX_FRONTIER: usize = 4096;
/// Beliefs kept per sought state once it is a beam.
const BEAM: usize = 3;

/// A concrete trace from slice 0 and the decision at its last slice.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// Per slice, the evidence.
    pub evidence: Vec<Evidence>,
    /// The decision at the last slice.
    pub decision: u16,
}

#[derive(Clone)]
struct Node {
    belief: Option<Vec<f64>>,
    trace: Vec<Evidence>,
    /// The decision state after `trace` (hysteresis and dwell).
    held: Held,
}

/// The search's state, for its report.
pub struct Explorer<'c, 'm> {
    cx: &'c Cx<'m>,
    /// Beliefs stepped so far.
    pub steps: u64,
    /// Whether some level was cut to a beam.
    pub beam: bool,
    /// The deepest level searched.
    pub depth: u32,
}

impl<'c, 'm> Explorer<'c, 'm> {
    /// A search over `cx`'s slices.
    pub fn new(cx: &'c Cx<'m>) -> Explorer<'c, 'm> {
        Explorer { cx, steps: 0, beam: false, depth: 0 }
    }

    /// One line on what was searched.
    pub fn summary(&self) -> String {
        let how = if self.beam {
            format!("a beam of {BEAM} beliefs per state past {MAX_FRONTIER}")
        } else {
            "exhaustive".into()
        };
        format!("{} steps to depth {}, {how}", self.steps, self.depth)
    }

    /// The joint at a belief (`None`: slice 0) and the next belief (`None` if impossible).
    /// Whether the search has spent its work budget (it then stops, not exhaustive).
    fn spent(&mut self) -> bool {
        let spent = !self.cx.affordable(2 * self.steps);
        self.beam |= spent;
        spent
    }

    fn step(&mut self, belief: Option<&[f64]>, ev: &[Option<u16>]) -> (Joint<f64>, Option<Vec<f64>>) {
        self.steps += 1;
        let cx = self.cx;
        let sp = if belief.is_some() { &cx.transition } else { &cx.initial };
        let (joint, values) = cx.joint_and_values(&sp.plan, &sp.f, ev, belief.unwrap_or(&[]));
        if joint.total <= 0.0 {
            return (joint, None);
        }
        let next = sp.plan.outputs.iter().map(|&k| values[k as usize] / joint.total).collect();
        (joint, Some(next))
    }

    /// The decision at a joint of the slice with evidence `last` after `prefix`: the failure
    /// rule first when `failure_rule`, then the network's (exact when f64 is too close to
    /// call; `None` if impossible). The trace is passed in two parts so that the search need
    /// not build it for every candidate step.
    fn decide(&self, prefix: &[Evidence], last: &Evidence, joint: &Joint<f64>, failure_rule: bool) -> Option<u16> {
        let cx = self.cx;
        if joint.total <= 0.0 {
            return None;
        }
        if failure_rule && super::evidence::observed_failure(cx, last).is_some() {
            return Some(cx.emergency);
        }
        match cx.decide_f64(joint) {
            Verdict::Decided(d) => Some(d),
            Verdict::Impossible => None,
            _ if !cx.exact_ok() => None,
            verdict => {
                let belief = replay_belief(cx, prefix)?;
                cx.settle(verdict, belief.as_deref(), last)
            }
        }
    }

    /// A trace within `horizon` slices whose last slice has evidence from `last` and a
    /// network decision satisfying `pred`; transitions use the completions of the evidence
    /// and the empty evidence.
    pub fn find(&mut self, horizon: u32, last: &[Evidence], pred: impl Fn(u16) -> bool) -> Option<Trace> {
        let alphabet = transitions(self.cx);
        let mut frontier = vec![Node { belief: None, trace: Vec::new(), held: Held::default() }];
        for depth in 0..horizon.max(1) {
            self.depth = depth;
            for node in &frontier {
                if self.spent() {
                    return None;
                }
                for ev in last {
                    let (joint, _) = self.step(node.belief.as_deref(), ev);
                    if let Some(d) = self.decide(&node.trace, ev, &joint, false).filter(|&d| pred(d)) {
                        let trace = extended(&node.trace, ev);
                        if !self.cx.exact_ok() || replay_exact(self.cx, &trace, false) == Some(d) {
                            return Some(Trace { evidence: trace, decision: d });
                        }
                    }
                }
            }
            if depth + 1 >= horizon {
                break;
            }
            frontier = self.expand(&frontier, &alphabet);
        }
        None
    }

    /// For every decision state, a trace within `horizon` that decides it (failure rule,
    /// hysteresis and dwell included), over `alphabet`. A node is a belief and the decision
    /// state it was reached with; equal nodes are merged.
    pub fn reach(&mut self, horizon: u32, alphabet: &[Evidence]) -> Vec<Option<Trace>> {
        let n = self.cx.n_states();
        let mut found: Vec<Option<Trace>> = vec![None; n];
        let mut frontier = vec![Node { belief: None, trace: Vec::new(), held: Held::default() }];
        for depth in 0..horizon.max(1) {
            self.depth = depth;
            let mut next = Vec::new();
            let mut seen = HashSet::new();
            for node in &frontier {
                if self.spent() {
                    return found;
                }
                for ev in alphabet {
                    let (joint, nb) = self.step(node.belief.as_deref(), ev);
                    let mut held = node.held;
                    let flown =
                        self.decide(&node.trace, ev, &joint, true).map(|d| self.flown(&mut held, d, ev, &joint));
                    if let Some(d) = flown
                        && found[d as usize].is_none()
                    {
                        let trace = extended(&node.trace, ev);
                        if !self.cx.exact_ok() || replay_exact(self.cx, &trace, true) == Some(d) {
                            found[d as usize] = Some(Trace { evidence: trace, decision: d });
                        }
                    }
                    let Some(nb) = nb else { continue };
                    if flown.is_none() && self.cx.holds.any {
                        // The decision state past an undecided slice is unknown: not exhaustive.
                        self.beam = true;
                        continue;
                    }
                    if seen.insert((nb.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), held)) {
                        next.push(Node { belief: Some(nb), trace: extended(&node.trace, ev), held });
                    }
                }
            }
            let wanted: Vec<u16> = (0..n as u16).filter(|&s| found[s as usize].is_none()).collect();
            if wanted.is_empty() || depth + 1 >= horizon || next.is_empty() {
                break;
            }
            frontier = self.cut(next, &wanted);
        }
        found
    }

    /// A trace within `horizon` on which the flown scenario switches more than `at_most`
    /// times within some `window` consecutive slices (the failure rule, hysteresis and dwell
    /// included), over `alphabet`, replayed exactly. A node is a belief, the decision state,
    /// the scenario flown last and which of the last slices switched; equal nodes are merged.
    /// `None` with `self.beam` unset: no such trace exists.
    pub fn chatter(&mut self, horizon: u32, alphabet: &[Evidence], (at_most, window): (u32, u32)) -> Option<Trace> {
        // W slices hold W - 1 switches: the flags of the last W - 1 slices.
        let mask = (1u64 << (window.clamp(2, 64) - 1)) - 1;
        let start = Node { belief: None, trace: Vec::new(), held: Held::default() };
        let mut frontier: Vec<(Node, Option<u16>, u64)> = vec![(start, None, 0)];
        for depth in 0..horizon.max(1) {
            self.depth = depth;
            let (mut next, mut seen) = (Vec::new(), HashSet::new());
            for (node, last, recent) in &frontier {
                if self.spent() {
                    return None;
                }
                for ev in alphabet {
                    let (joint, nb) = self.step(node.belief.as_deref(), ev);
                    let mut held = node.held;
                    let Some(flown) =
                        self.decide(&node.trace, ev, &joint, true).map(|d| self.flown(&mut held, d, ev, &joint))
                    else {
                        // A possible slice the search could not decide: the count past it is unknown.
                        self.beam |= nb.is_some();
                        continue;
                    };
                    let recent = ((recent << 1) | u64::from(last.is_some_and(|l| l != flown))) & mask;
                    if recent.count_ones() > at_most {
                        let trace = extended(&node.trace, ev);
                        if !self.cx.exact_ok() || exceeds(&replay_flown(self.cx, &trace)?, at_most, window) {
                            return Some(Trace { evidence: trace, decision: flown });
                        }
                    }
                    let Some(nb) = nb else { continue };
                    if seen.insert((nb.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), held, flown, recent)) {
                        next.push((
                            Node { belief: Some(nb), trace: extended(&node.trace, ev), held },
                            Some(flown),
                            recent,
                        ));
                    }
                }
            }
            if depth + 1 >= horizon || next.is_empty() {
                break;
            }
            if next.len() > MAX_FRONTIER {
                // Past the frontier's size, the nodes that switched most lately go on.
                self.beam = true;
                next.sort_by_key(|(_, _, recent)| std::cmp::Reverse(recent.count_ones()));
                next.truncate(MAX_FRONTIER / 16);
            }
            frontier = next;
        }
        None
    }

    /// The decision flown after `proposed`, with hysteresis and dwell when the spec has them.
    fn flown(&self, held: &mut Held, proposed: u16, ev: &[Option<u16>], joint: &Joint<f64>) -> u16 {
        if !self.cx.holds.any {
            return proposed;
        }
        self.cx.hold_f64(held, proposed, ev, &joint.posterior())
    }

    fn expand(&mut self, frontier: &[Node], alphabet: &[Evidence]) -> Vec<Node> {
        let mut next = Vec::new();
        let mut seen = HashSet::new();
        for node in frontier {
            if self.spent() {
                break;
            }
            for ev in alphabet {
                let (_, nb) = self.step(node.belief.as_deref(), ev);
                if let Some(nb) = nb
                    && seen.insert(nb.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                {
                    let mut trace = node.trace.clone();
                    trace.push(ev.clone());
                    next.push(Node { belief: Some(nb), trace, held: node.held });
                }
            }
        }
        let all: Vec<u16> = (0..self.cx.n_states() as u16).collect();
        self.cut(next, &all)
    }

    /// Keeps every belief, or past `MAX_FRONTIER` the `BEAM` that predict each wanted
    /// state most (P(S_t+1 = s | belief) with no evidence).
    fn cut(&mut self, next: Vec<Node>, wanted: &[u16]) -> Vec<Node> {
        if next.len() <= MAX_FRONTIER {
            return next;
        }
        self.beam = true;
        if !self.cx.affordable(2 * (self.steps + next.len() as u64)) {
            return next.into_iter().take(BEAM).collect();
        }
        let none = vec![None; self.cx.net.vars.len()];
        let predicted: Vec<Vec<f64>> =
            next.iter().map(|node| self.step(node.belief.as_deref(), &none).0.posterior()).collect();
        let mut keep = vec![false; next.len()];
        for &s in wanted {
            let mut order: Vec<usize> = (0..next.len()).collect();
            // A node whose challenger is `s` is closer to deciding it than its prediction says.
            let score = |k: usize| predicted[k][s as usize] + f64::from(u8::from(next[k].held.challenger == Some(s)));
            order.sort_by(|&a, &b| score(b).total_cmp(&score(a)).then(a.cmp(&b)));
            for &k in order.iter().take(BEAM) {
                keep[k] = true;
            }
        }
        next.into_iter().zip(keep).filter(|(_, k)| *k).map(|(n, _)| n).collect()
    }
}

/// The transition alphabet of `find`: every completion of the observed variables and the
/// empty evidence.
/// `prefix` followed by `last`.
fn extended(prefix: &[Evidence], last: &Evidence) -> Vec<Evidence> {
    let mut trace = Vec::with_capacity(prefix.len() + 1);
    trace.extend_from_slice(prefix);
    trace.push(last.clone());
    trace
}

pub(super) fn transitions(cx: &Cx<'_>) -> Vec<Evidence> {
    let mut a = super::evidence::evidence_space(cx, false).unwrap_or_default();
    a.push(vec![None; cx.net.vars.len()]);
    a
}

/// The exact belief after `prefix` (`Some(None)` for the empty prefix: slice 0 comes
/// next); `None` when some slice's evidence is impossible.
fn replay_belief(cx: &Cx<'_>, prefix: &[Evidence]) -> Option<Option<Vec<Q>>> {
    let mut belief: Option<Vec<Q>> = None;
    for ev in prefix {
        belief = Some(cx.next_belief_exact(belief.as_deref(), ev)?);
    }
    Some(belief)
}

/// Replays `trace` in exact rationals; the decision at its last slice (failure rule first,
/// then hysteresis and dwell from slice 0, when `failure_rule`), `None` when some slice's
/// evidence is impossible.
pub fn replay_exact(cx: &Cx<'_>, trace: &[Evidence], failure_rule: bool) -> Option<u16> {
    if failure_rule && cx.holds.any {
        return replay_held(cx, trace);
    }
    let (last, prefix) = trace.split_last()?;
    let belief = replay_belief(cx, prefix)?;
    let joint = cx.joint_exact(belief.as_deref(), last);
    let d = cx.decide_exact(&joint)?;
    if failure_rule && super::evidence::observed_failure(cx, last).is_some() {
        return Some(cx.emergency);
    }
    Some(d)
}

/// The flown decision at the last slice of `trace`, replayed exactly with the decision state.
fn replay_held(cx: &Cx<'_>, trace: &[Evidence]) -> Option<u16> {
    replay_flown(cx, trace)?.last().copied()
}

/// The scenario flown at every slice of `trace`, replayed exactly (the failure rule, then
/// hysteresis and dwell from slice 0); `None` when some slice's evidence is impossible.
pub fn replay_flown(cx: &Cx<'_>, trace: &[Evidence]) -> Option<Vec<u16>> {
    let (mut belief, mut held, mut flown) = (None::<Vec<Q>>, Held::default(), Vec::new());
    for ev in trace {
        let joint = cx.joint_exact(belief.as_deref(), ev);
        let proposed = match super::evidence::observed_failure(cx, ev) {
            Some(_) if !joint.total.is_zero() => cx.emergency,
            _ => cx.decide_exact(&joint)?,
        };
        flown.push(if cx.holds.any { cx.hold_exact(&mut held, proposed, ev, &joint.posterior()) } else { proposed });
        belief = Some(cx.next_belief_exact(belief.as_deref(), ev)?);
    }
    Some(flown)
}

/// Whether `flown` switches more than `at_most` times within some `window` consecutive slices.
pub fn exceeds(flown: &[u16], at_most: u32, window: u32) -> bool {
    let switched: Vec<bool> = flown.windows(2).map(|w| w[0] != w[1]).collect();
    // Slices t - window + 1 ..= t hold the switches into slices t - window + 2 ..= t.
    let span = (window as usize).saturating_sub(1).max(1);
    switched.windows(span.min(switched.len()).max(1)).any(|w| w.iter().filter(|&&s| s).count() > at_most as usize)
}
