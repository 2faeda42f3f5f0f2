//! Range analysis of a mission's slice plans for fixed-point words: the largest value and
//! adjoint any node can take for any input in range, and the largest each can reach in
//! Q1.N once rounding errors are added; hence whether 32-bit words (values below 4 at
//! N = 30) can hold them.
//!
//! Why it is exact. Every node is a polynomial with nonnegative coefficients (CPT entries)
//! in the indicators and the belief, and so is every adjoint (a sum of products of node
//! values). Both are therefore nondecreasing in every indicator: over the indicator
//! patterns evidence can set (per variable all ones, or one state), the maximum is at all
//! ones (nothing observed). Both are linear in the belief (the plan is), so over the
//! simplex the maximum is at a point mass. So one forward and one adjoint pass per
//! interface state, nothing observed, give the exact maxima; `tests/fixed_point.rs`
//! checks this against every evidence pattern on the case study.
//!
//! The error bound is global: the propagation of `compiled::fixed::Tracked` with every
//! value replaced by its maximum (multiplications: M_a e_b + M_b e_a + e_a e_b + 2^-(N+1)),
//! sound for every input in range. It is what a word must hold; the posterior's own bound
//! depends on P(e) and stays per slice (`Tracked`).

use crate::compiled::filter::PlanRef;
use crate::compiled::{Inputs, Node, backward, forward};

/// The maxima of one plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanRange {
    /// The largest node value, exactly (f64).
    pub value: f64,
    /// The largest adjoint.
    pub adjoint: f64,
    /// The largest node value plus its global Q1.N error bound.
    pub value_fixed: f64,
    /// The largest adjoint plus its global error bound.
    pub adjoint_fixed: f64,
}

/// Per node, the maximum value and adjoint over every input in range (module docs).
pub fn maxima(p: &PlanRef<'_>) -> (Vec<f64>, Vec<f64>) {
    let n = p.nodes.len();
    let (mut vmax, mut amax) = (vec![0.0f64; n], vec![0.0f64; n]);
    let ind = vec![1.0; p.n_indicators()];
    let (mut v, mut a) = (vec![0.0; n], vec![0.0; n]);
    let vertices = (p.n_belief as usize).max(1);
    for i in 0..vertices {
        let mut belief = vec![0.0; p.n_belief as usize];
        if let Some(b) = belief.get_mut(i) {
            *b = 1.0;
        }
        let inputs = Inputs { params: p.params, indicators: &ind, belief: &belief };
        if forward(p.nodes, inputs, &mut v).is_err() || backward(p.nodes, p.root, &v, &mut a).is_err() {
            continue;
        }
        for k in 0..n {
            vmax[k] = vmax[k].max(v[k]);
            amax[k] = amax[k].max(a[k]);
        }
    }
    (vmax, amax)
}

/// The global Q1.N error bounds of every node value and adjoint, from their maxima.
fn errors(p: &PlanRef<'_>, vmax: &[f64], amax: &[f64], frac_bits: u32) -> (Vec<f64>, Vec<f64>) {
    let half = libm::ldexp(1.0, -(frac_bits as i32) - 1);
    let n = p.nodes.len();
    let mut e = vec![0.0f64; n];
    let round = |x: f64| x + half;
    for k in 0..n {
        e[k] = match p.nodes[k] {
            Node::Zero | Node::One | Node::Indicator(_) | Node::Belief(_) => 0.0,
            Node::Param(_) => half,
            Node::Add(a, b) => e[a as usize] + e[b as usize],
            Node::Mul(a, b) => {
                let (a, b) = (a as usize, b as usize);
                round(vmax[a] * e[b] + vmax[b] * e[a] + e[a] * e[b])
            }
        };
    }
    // The adjoint pass in the order `compiled::backward` runs it.
    let mut d = vec![0.0f64; n];
    for k in (0..=p.root as usize).rev() {
        match p.nodes[k] {
            Node::Add(a, b) => {
                d[a as usize] += d[k];
                d[b as usize] += d[k];
            }
            Node::Mul(a, b) => {
                let (a, b) = (a as usize, b as usize);
                d[a] += round(amax[k] * e[b] + vmax[b] * d[k] + d[k] * e[b]);
                d[b] += round(amax[k] * e[a] + vmax[a] * d[k] + d[k] * e[a]);
            }
            _ => {}
        }
    }
    (e, d)
}

/// The range of `p` in Q1.`frac_bits`.
pub fn plan_range(p: &PlanRef<'_>, frac_bits: u32) -> PlanRange {
    let (vmax, amax) = maxima(p);
    let (e, d) = errors(p, &vmax, &amax, frac_bits);
    let top = |xs: &[f64]| xs.iter().copied().fold(0.0, f64::max);
    let with = |m: &[f64], err: &[f64]| m.iter().zip(err).map(|(x, y)| x + y).fold(0.0, f64::max);
    PlanRange { value: top(&vmax), adjoint: top(&amax), value_fixed: with(&vmax, &e), adjoint_fixed: with(&amax, &d) }
}

/// The most node evaluations (forward and adjoint) the range analysis may spend, about a
/// second of work: one pass per interface state makes it quadratic in a large plan.
pub const MAX_WORK: u64 = 400_000_000;

/// Node evaluations `word_bits` spends on `plans`.
pub fn work(plans: &[&PlanRef<'_>]) -> u64 {
    plans.iter().map(|p| 2 * (p.n_belief as u64).max(1) * p.nodes.len() as u64).sum()
}

/// The datapath word of a mission's plans in Q1.N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Word {
    /// Bits: N fraction bits and `bits - N` integer bits.
    pub bits: u32,
    /// The largest node value of any plan, rounding and the belief's own rounding included.
    pub value: f64,
    /// The largest adjoint, likewise.
    pub adjoint: f64,
}

/// The narrowest word that holds every node value and adjoint of `plans` in
/// Q1.`frac_bits`, and any adjoint times any value (how the datapath's products are
/// bounded), with at least one integer bit for the belief's 1 + 1 ulp. The maxima are over
/// beliefs that sum to 1; a fixed-point belief sums to at most 1 + one ulp per word, and
/// every value is linear in it, so the maxima are scaled by that much.
pub fn word_bits(plans: &[&PlanRef<'_>], frac_bits: u32) -> Word {
    let ulp = libm::ldexp(1.0, -(frac_bits as i32));
    let (mut value, mut adjoint) = (1.0 + ulp, 0.0f64);
    for p in plans {
        let r = plan_range(p, frac_bits);
        let mass = 1.0 + p.n_belief as f64 * ulp;
        value = value.max(r.value_fixed * mass);
        adjoint = adjoint.max(r.adjoint_fixed * mass);
    }
    let top = value.max(adjoint).max(adjoint * value);
    let mut int_bits = 1;
    while libm::ldexp(1.0, int_bits) <= top && int_bits < 63 - frac_bits as i32 {
        int_bits += 1;
    }
    Word { bits: frac_bits + int_bits as u32, value, adjoint }
}
