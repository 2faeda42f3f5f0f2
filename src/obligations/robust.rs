//! Robustness of the proved decision claims: the largest epsilon (a sound lower bound,
//! searched by bisection) such that the claim still holds when every DBN CPT entry, 0 and
//! 1 included, moves by up to epsilon.
//!
//! Interval arithmetic through the plan compiled with every entry as a parameter
//! (`compile_unfolded`): each parameter p becomes [max(0, p - eps), min(1, p + eps)], and
//! the forward and adjoint passes run on intervals with outward rounding. Every value in
//! the circuit is non-negative, so an interval product is the product of the bounds. The
//! intervals ignore that rows stay normalised, a superset of the perturbations asked for,
//! so the bound is sound and conservative. Perturbed zeros can make every interface state
//! reachable, so su_on_failure is re-checked at a point mass on every interface state.

use super::Robustness;
use super::context::{Cx, Evidence, Joint, Vertex};
use crate::compile::{Plan, SliceKind, compile_unfolded};
use crate::compiled::Num;

/// A closed interval of non-negative reals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iv {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl Num for Iv {
    fn zero() -> Iv {
        Iv { lo: 0.0, hi: 0.0 }
    }
    fn one() -> Iv {
        Iv { lo: 1.0, hi: 1.0 }
    }
    fn add(self, o: Iv) -> Iv {
        Iv { lo: (self.lo + o.lo).next_down().max(0.0), hi: (self.hi + o.hi).next_up() }
    }
    fn mul(self, o: Iv) -> Iv {
        let lo = if self.lo == 0.0 || o.lo == 0.0 { 0.0 } else { (self.lo * o.lo).next_down().max(0.0) };
        let hi = if self.hi == 0.0 || o.hi == 0.0 { 0.0 } else { (self.hi * o.hi).next_up() };
        Iv { lo, hi }
    }
}

/// Bisection steps: 2^-k for k in 1..=40 first, then within the octave.
const OCTAVES: u32 = 40;
const REFINE: u32 = 6;

pub struct Unfolded {
    initial: (Plan, Vec<f64>),
    transition: (Plan, Vec<f64>),
}

impl Unfolded {
    /// The network's slice plans with one parameter per CPT entry (built once per check:
    /// every witness trace reads the same plans).
    pub fn new(cx: &Cx<'_>) -> Unfolded {
        let plan = |kind| {
            let p = compile_unfolded(cx.net, kind);
            let f = p.param_values();
            (p, f)
        };
        Unfolded { initial: plan(SliceKind::Initial), transition: plan(SliceKind::Transition) }
    }

    fn params(values: &[f64], eps: f64) -> Vec<Iv> {
        values
            .iter()
            .map(|&p| Iv { lo: (p - eps).max(0.0).next_down().max(0.0), hi: (p + eps).min(1.0).next_up() })
            .collect()
    }
}

/// Whether the network decides `s` for every joint within the intervals.
pub(super) fn robustly_decides(cx: &Cx<'_>, j: &Joint<Iv>, s: u16) -> bool {
    let p = &j.by_state;
    let not_fire = |k: usize| {
        let (t, at) = cx.thresholds[k];
        p[t as usize].hi < at * j.total.lo
    };
    let fires = |k: usize| {
        let (t, at) = cx.thresholds[k];
        p[t as usize].lo >= at * j.total.hi
    };
    for k in 0..cx.thresholds.len() {
        if cx.thresholds[k].0 == s && fires(k) {
            return true;
        }
        if !not_fire(k) {
            return false;
        }
    }
    let precedes = |a: u16, b: u16| (cx.priority[a as usize], a) < (cx.priority[b as usize], b);
    (0..cx.n_states() as u16).filter(|&o| o != s).all(|o| {
        let (x, y) = (p[s as usize].lo, p[o as usize].hi);
        if precedes(s, o) { x >= y } else { x > y }
    })
}

/// The largest epsilon at which `holds` still does, by bisection (`holds` is monotone).
fn search(mut holds: impl FnMut(f64) -> bool) -> Robustness {
    let mut k = 1;
    while k <= OCTAVES && !holds(0.5f64.powi(k as i32)) {
        k += 1;
    }
    if k > OCTAVES {
        return Robustness { epsilon: 0.0, note: Some(format!("does not survive a perturbation of 2^-{OCTAVES}")) };
    }
    let (mut good, mut bad) = (0.5f64.powi(k as i32), 0.5f64.powi(k as i32 - 1));
    for _ in 0..REFINE {
        let mid = 0.5 * (good + bad);
        if holds(mid) { good = mid } else { bad = mid }
    }
    Robustness { epsilon: good, note: None }
}

/// su_on_failure under perturbation: at every vertex (a point mass on every interface
/// state) and every failure evidence (completions without rules, partial with rules).
pub fn su_on_failure(cx: &Cx<'_>) -> Robustness {
    if !cx.affordable(cx.transition.plan.n_belief as u64) {
        return Robustness { epsilon: 0.0, note: Some("not computed: too large for the work budget".into()) };
    }
    let u = Unfolded::new(cx);
    let partial = !cx.thresholds.is_empty();
    let evidence: Vec<Evidence> = match super::evidence::evidence_space(cx, partial) {
        Some(all) => all.into_iter().filter(|ev| super::evidence::observed_failure(cx, ev).is_some()).collect(),
        None => return Robustness { epsilon: 0.0, note: Some("too many evidence combinations".into()) },
    };
    let n_iface = u.transition.0.n_belief;
    let work = (n_iface as u64 + 1)
        .saturating_mul(evidence.len() as u64)
        .saturating_mul(2 * u.transition.0.nodes.len() as u64);
    if work > super::context::MAX_WORK {
        return Robustness { epsilon: 0.0, note: Some("not computed: too large for the work budget".into()) };
    }
    let vertices: Vec<Vertex> = std::iter::once(Vertex::Initial).chain((0..n_iface).map(Vertex::State)).collect();
    // The claim's figure is the smallest over (vertex, evidence) pairs; each pair is first
    // tried at the figure so far (one evaluation) and searched only when it fails there.
    let holds = |eps: f64, v: Vertex, ev: &Evidence| {
        let (plan, values) =
            if v == Vertex::Initial { (&u.initial.0, &u.initial.1) } else { (&u.transition.0, &u.transition.1) };
        let params = Unfolded::params(values, eps);
        let j = cx.joint_num(plan, &params, ev, &cx.point_mass::<Iv>(v));
        j.total.hi == 0.0 || robustly_decides(cx, &j, cx.emergency)
    };
    let mut best: Option<Robustness> = None;
    for &v in &vertices {
        for ev in &evidence {
            if best.as_ref().is_some_and(|b| b.epsilon == 0.0 || holds(b.epsilon, v, ev)) {
                continue;
            }
            let r = search(|eps| holds(eps, v, ev));
            if best.as_ref().is_none_or(|b| r.epsilon < b.epsilon) {
                best = Some(r);
            }
        }
    }
    best.unwrap_or(Robustness { epsilon: 1.0, note: Some("no failure evidence is possible".into()) })
}

/// A witness trace's last decision under perturbation (interval filtering along it).
pub fn trace_decision(cx: &Cx<'_>, u: &Unfolded, trace: &[Evidence], s: u16) -> Robustness {
    let failure_rule =
        s == cx.emergency && trace.last().is_some_and(|ev| super::evidence::observed_failure(cx, ev).is_some());
    if failure_rule {
        return Robustness { epsilon: 1.0, note: Some("decided by the failure rule".into()) };
    }
    search(|eps| {
        let pi = Unfolded::params(&u.initial.1, eps);
        let pt = Unfolded::params(&u.transition.1, eps);
        let mut belief: Option<Vec<Iv>> = None;
        for (t, ev) in trace.iter().enumerate() {
            let (plan, params) = if belief.is_none() { (&u.initial.0, &pi) } else { (&u.transition.0, &pt) };
            let b = belief.clone().unwrap_or_default();
            if t + 1 == trace.len() {
                return robustly_decides(cx, &cx.joint_num(plan, params, ev, &b), s);
            }
            match next_belief(cx, plan, params, ev, &b) {
                Some(next) => belief = Some(next),
                None => return false,
            }
        }
        false
    })
}

/// One slice of interval filtering: the next belief's bounds, or `None` when the evidence
/// may be impossible (P(e) may be 0) within the intervals.
pub(super) fn next_belief(
    cx: &Cx<'_>,
    plan: &Plan,
    params: &[Iv],
    ev: &[Option<u16>],
    belief: &[Iv],
) -> Option<Vec<Iv>> {
    let ind: Vec<Iv> = cx.indicators(plan, ev, None);
    let values = cx.values(plan, params, &ind, belief);
    let root = values[plan.root as usize];
    if root.lo <= 0.0 {
        return None;
    }
    Some(
        plan.outputs
            .iter()
            .map(|&k| {
                let o = values[k as usize];
                Iv { lo: (o.lo / root.hi).next_down().max(0.0), hi: (o.hi / root.lo).next_up().min(1.0) }
            })
            .collect(),
    )
}
