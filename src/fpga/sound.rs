//! fixed_point_sound: the FPGA decision core's fixed-point words never overflow, so the
//! narrow datapath computes exactly what `Mission::<Q<N>>::step` computes.
//!
//! The argument: the range analysis (`compile::range`) gives, exactly, the largest node value
//! V and adjoint T of both plans for every input in range, plus the global rounding error;
//! the word is W = N + I bits with V, T and T x V below 2^I. Then no operation class wraps
//! in W bits for any operands within those bounds: products of values, products of an
//! adjoint and a value, and sums. Each is monotone in its operands, so the largest operands
//! decide, in exact integer arithmetic; the tests check that verdict against z3's reading of
//! the same operations as bit-vectors (a query per class took 0.2-0.3 s, most of `check`). The normalisation needs no query: the outputs sum exactly to P(e) (sums are
//! exact), so out <= root, and with inv = round(2^2N / root) <= (2^2N + root / 2) / root,
//! round(out * inv / 2^N) <= (2^2N + root / 2 + 2^(N-1)) / 2^N < 2^N + 2 for root <= 2^(N+1):
//! a belief word is at most 1 + 1 ulp (checked exhaustively at N = 8 by the tests), and a
//! marginal is stored as at most 1. Alongside, the smallest N whose error bound proves every golden vector's
//! decision equal to the exact one (margin between the top two scenarios above twice the
//! bound), searched by bisection (the bound shrinks as N grows).

use crate::compile::range::{Word, word_bits};
use crate::compiled::bundle::Bundle;
use crate::model::{Model, Site, SpanTable};
use crate::obligations::{Backend, Discharge, Kind, Obligation, Status};
use serde_json::json;
use std::time::Instant;

/// The format the obligation is about: the generators' default.
pub const FRAC_BITS: u32 = 30;

/// One operation class: `None` when no operands within the bounds make it wrap, else the
/// operands that do.
struct Wrap {
    what: &'static str,
    witness: Option<(u64, u64)>,
}

/// Products `(a * b + half) >> N` with a <= `amax`, b <= `bmax`: do they fit `w` bits?
/// The product, the rounding and the shift are monotone in each operand, so some operands
/// within the bounds wrap exactly when the largest do (the tests check this against z3's
/// bit-vector reading of the datapath).
fn product_wraps(what: &'static str, amax: u64, bmax: u64, n: u32, w: u32) -> Wrap {
    let p = (u128::from(amax) * u128::from(bmax) + (1u128 << (n - 1))) >> n;
    Wrap { what, witness: (p >= 1u128 << w).then_some((amax, bmax)) }
}

/// Sums a + b of two `w`-bit words with a + b <= `max` (a node's value or adjoint, or a
/// partial sum of one): the adder carries out exactly when `max` reaches 2^w.
fn sum_wraps(max: u64, w: u32) -> Wrap {
    let top = (1u64 << w) - 1;
    let witness = (max > top).then(|| (top, (max - top).min(top)));
    Wrap { what: "sum", witness }
}

/// Integer units of a bound in Q1.N, rounded up.
fn units(x: f64, n: u32) -> u64 {
    libm::ceil(libm::ldexp(x, n as i32)) as u64
}

/// The smallest fraction width whose bound proves every golden vector's decision.
fn smallest_proving(model: &Model) -> Option<u32> {
    let proves = |n: u32| crate::vectors::proves_bits(model, n) == Some(true);
    let (mut lo, mut hi) = (*crate::compiled::fixed::FRAC_BITS.start(), *crate::compiled::fixed::FRAC_BITS.end());
    if !proves(hi) {
        return None;
    }
    while lo < hi {
        let mid = (lo + hi) / 2;
        if proves(mid) { hi = mid } else { lo = mid + 1 }
    }
    Some(lo)
}

/// The obligation for `model` (a mission with scenarios), in Q1.`FRAC_BITS`.
pub fn fixed_point_sound(model: &Model, spans: &SpanTable) -> Option<Obligation> {
    let start = Instant::now();
    let bytes = crate::bundle::build(model, None, [0; 32]).ok()?;
    let bundle = Bundle::<f64>::from_bytes(bytes.as_bytes()).ok()?;
    let m = bundle.mission();
    m.scenarios?;
    let n = FRAC_BITS;
    // The `decision_core` block, or the platform the core runs on when the spec has none.
    let span = spans.0.get(&Site::DecisionCore).copied().unwrap_or_else(|| spans.get(Site::Platform));
    let plans = [&m.initial, &m.transition];
    let work = crate::compile::range::work(&plans);
    if work > crate::compile::range::MAX_WORK {
        return Some(Obligation {
            id: "fixed_point_sound:decision_core".into(),
            kind: Kind::FixedPointSound,
            status: Status::Unknown,
            message: format!(
                "not decided: the range analysis needs {work} node evaluations (one pass per interface state), over the budget of {}; `sortie fpga` refuses this spec too",
                crate::compile::range::MAX_WORK
            ),
            span,
            counterexample: None,
            discharge: Discharge { backend: Some(Backend::Exact), query_size: work, ..Discharge::timed(start) },
        });
    }
    let Word { bits: w, value, adjoint } = word_bits(&plans, n);
    let (vi, ti) = (units(value, n), units(adjoint, n));
    let queries = [
        product_wraps("value_product", vi, vi, n, w),
        product_wraps("adjoint_product", ti, vi, n, w),
        sum_wraps(vi.max(ti), w),
    ];
    let smallest = smallest_proving(model);
    let discharge =
        Discharge { backend: Some(Backend::Exact), query_size: queries.len() as u64, ..Discharge::timed(start) };
    if let Some(q) = queries.iter().find(|q| q.witness.is_some()) {
        let (a, b) = q.witness.unwrap_or_default();
        return Some(Obligation {
            id: "fixed_point_sound:decision_core".into(),
            kind: Kind::FixedPointSound,
            status: Status::Refuted,
            message: format!("in Q1.{n} with {w}-bit words, a {} wraps: operands {a:#x} and {b:#x}", q.what),
            span,
            counterexample: Some(json!({"frac_bits": n, "word_bits": w, "operation": q.what, "a": a, "b": b})),
            discharge,
        });
    }
    let proving = match smallest {
        Some(s) => format!("every golden vector's decision is proved equal to the exact one from Q1.{s}"),
        None => format!(
            "no width up to Q1.{} proves every golden vector's decision",
            crate::compiled::fixed::FRAC_BITS.end()
        ),
    };
    Some(Obligation {
        id: "fixed_point_sound:decision_core".into(),
        kind: Kind::FixedPointSound,
        status: Status::Proved,
        message: format!(
            "in Q1.{n}, {w}-bit words hold every node value (at most {value:.4}) and adjoint (at most {adjoint:.4}) for every input in range; no product or sum wraps (each is monotone in its operands, so the largest decide) and a normalised word is at most 1 + 1 ulp; {proving}"
        ),
        span,
        counterexample: None,
        discharge,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "verify")]
    use z3::ast::BV;
    #[cfg(feature = "verify")]
    use z3::{SatResult, Solver};

    #[cfg(feature = "verify")]
    fn bv(x: u64, w: u32) -> BV {
        BV::from_u64(x, w)
    }

    #[cfg(feature = "verify")]
    fn sat(solver: &Solver) -> bool {
        solver.check() == SatResult::Sat
    }

    #[cfg(feature = "verify")]
    /// z3's reading: do some `w`-bit operands within the bounds make the product wrap?
    fn z3_product_wraps(amax: u64, bmax: u64, n: u32, w: u32) -> bool {
        let wide = 2 * w + 2;
        let solver = crate::obligations::smt::solver();
        let (a, b) = (BV::new_const("a", w), BV::new_const("b", w));
        solver.assert(a.bvule(bv(amax, w)));
        solver.assert(b.bvule(bv(bmax, w)));
        let p = a
            .zero_ext(wide - w)
            .bvmul(b.zero_ext(wide - w))
            .bvadd(bv(1 << (n - 1), wide))
            .bvlshr(bv(u64::from(n), wide));
        solver.assert(p.bvuge(bv(1u64 << w, wide)));
        sat(&solver)
    }

    #[cfg(feature = "verify")]
    /// z3's reading of the adder: two `w`-bit words summing to at most `max` that carry out.
    fn z3_sum_wraps(max: u64, w: u32) -> bool {
        let solver = crate::obligations::smt::solver();
        let (a, b) = (BV::new_const("a", w), BV::new_const("b", w));
        let s = a.zero_ext(1).bvadd(b.zero_ext(1));
        solver.assert(s.bvule(bv(max, w + 1)));
        solver.assert(s.extract(w, w).eq(bv(1, 1)));
        sat(&solver)
    }

    /// The monotone shortcut gives z3's verdict on a grid of small words, either side of
    /// the boundary, and its witnesses do wrap.
    #[test]
    #[cfg(feature = "verify")]
    fn the_exact_verdicts_agree_with_z3_bit_vectors() {
        for w in [6u32, 9, 12] {
            for n in [2u32, 4, w - 2] {
                let top = (1u64 << w) - 1;
                for amax in [1, top / 3, top / 2 + 1, top] {
                    for bmax in [1, 1 << n, top / 2, top] {
                        let exact = product_wraps("p", amax, bmax, n, w);
                        assert_eq!(
                            exact.witness.is_some(),
                            z3_product_wraps(amax, bmax, n, w),
                            "{amax} {bmax} {n} {w}"
                        );
                        if let Some((a, b)) = exact.witness {
                            assert!((u128::from(a) * u128::from(b) + (1 << (n - 1))) >> n >= 1 << w);
                        }
                    }
                }
            }
            for max in [0, 1 << (w - 1), (1 << w) - 1, 1 << w, (1 << (w + 1)) - 2] {
                let exact = sum_wraps(max, w);
                assert_eq!(exact.witness.is_some(), z3_sum_wraps(max, w), "sum {max} {w}");
                if let Some((a, b)) = exact.witness {
                    assert!(a + b >= 1 << w && a + b <= max && a < 1 << w && b < 1 << w, "{a} + {b}");
                }
            }
        }
    }

    #[test]
    fn the_wrap_checks_find_a_wrap_when_there_is_one() {
        assert!(sum_wraps(7 << 30, 33).witness.is_none());
        assert!(sum_wraps(1 << 33, 33).witness.is_some());
        let one = 1u64 << 30;
        assert!(product_wraps("p", 7 * one, one + 100, 30, 33).witness.is_none());
        let (a, b) =
            product_wraps("p", (1 << 33) - 1, one + one / 2, 30, 33).witness.expect("8 x 1.5 needs a fourth bit");
        assert!((u128::from(a) * u128::from(b) + (1 << 29)) >> 30 >= 1 << 33);
    }

    /// The normalisation lemma (module docs), every root and output at N = 8.
    #[test]
    fn a_normalised_belief_word_is_at_most_one_plus_one_ulp() {
        let n = 8u32;
        for root in 1u64..=1 << (n + 1) {
            let inv = ((1u64 << (2 * n)) + (root >> 1)) / root;
            for out in 0..=root {
                assert!((out * inv + (1 << (n - 1))) >> n <= (1 << n) + 1, "root {root} out {out}");
            }
        }
    }
}
