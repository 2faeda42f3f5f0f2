//! The fixed-point core against the exact (f64) one: the case study's bundle built in
//! `Q<N>`, in f64 and in the error analysis `Tracked<N>`, stepped through the same
//! `Mission::step` over the shipped traces and a long sampled one. On every slice the
//! fixed-point posterior is within the derived bound of the f64 posterior, and wherever the
//! exact margin between the top two scenarios exceeds twice the bound, the fixed-point
//! core decides the same scenario and placement.

mod common;

use approx::assert_abs_diff_eq;
use sortie::bundle::build_as;
use sortie::compiled::bundle::Bundle;
use sortie::compiled::fixed::{Q, Tracked};
use sortie::compiled::{Num, Real};
use sortie::engine::sample::Sampler;
use sortie::engine::trace::TraceReader;
use sortie::model::Model;
use sortie::vectors::Slices;

type Trace = Vec<Vec<Option<u16>>>;

fn shipped(model: &Model, path: &str) -> Trace {
    let src = std::fs::read_to_string(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let net = &model.dbn;
    let mut reader = TraceReader::new(net, model.mcdm.as_ref(), &src).unwrap();
    let (mut ev, mut mcdm) = (vec![None; net.vars.len()], vec![None; model.mcdm.as_ref().map_or(0, |m| m.vars.len())]);
    let mut out = Vec::new();
    while let Some(row) = reader.next_row(net, model.mcdm.as_ref(), &mut ev, &mut mcdm) {
        row.unwrap();
        out.push(ev.clone());
    }
    out
}

fn bytes_of<T: Real + bytemuck::Pod>(model: &Model) -> sortie::bundle::AlignedBytes {
    build_as::<T>(model, None, [0; 32]).unwrap()
}

fn sampled(model: &Model, seed: u64, n: usize) -> Trace {
    let net = &model.dbn;
    let observed = net.observed();
    let mut sampler = Sampler::new(net, seed);
    (0..n)
        .map(|_| {
            let mut ev = vec![None; net.vars.len()];
            sampler.next_evidence(&observed, 0.1, &mut ev);
            ev
        })
        .collect()
}

/// Per slice of `trace`, in Q1.N: the slice starts from the fixed-point core's own belief
/// (exactly representable), and the exact core (f64) and the analysis (`Tracked`, error 0
/// on that belief) run the same slice from it. Returns the largest bound seen (infinite
/// ones excluded: slices whose evidence mass is below its own bound) and the number of
/// slices whose margin was too small to compare.
fn check<const N: u32>(model: &Model, trace: &Trace) -> (f64, usize) {
    let (be, bq, bt) = (bytes_of::<f64>(model), bytes_of::<Q<N>>(model), bytes_of::<Tracked<N>>(model));
    let mut exact = Slices::<f64>::new(&be).unwrap();
    let mut fixed = Slices::<Q<N>>::new(&bq).unwrap();
    let mut tracked = Slices::<Tracked<N>>::new(&bt).unwrap();
    let (mut worst, mut close) = (0.0f64, 0);
    let mut start: Vec<Q<N>> = Vec::new();
    for (t, ev) in trace.iter().enumerate() {
        let as_f64: Vec<f64> = start.iter().map(|q| q.to_f64()).collect();
        let as_tracked: Vec<Tracked<N>> = as_f64.iter().map(|&x| Tracked { x, e: 0.0 }).collect();
        let t = u64::from(t > 0);
        let e = exact.slice(t, &as_f64, (ev, &[]), Default::default());
        let q = fixed.slice(t, &start, (ev, &[]), Default::default());
        let b = tracked.slice(t, &as_tracked, (ev, &[]), Default::default());
        start = q.2.clone();
        let bound = b.1.iter().map(|x| x.e).fold(0.0, f64::max);
        if bound.is_finite() {
            worst = worst.max(bound);
        }
        for (s, ((x, y), z)) in e.1.iter().zip(&q.1).zip(&b.1).enumerate() {
            assert!((z.x - x).abs() <= 1e-12, "Q1.{N} slice {t}: the analysis tracks another value");
            let err = (y.to_f64() - x).abs();
            assert!(err <= z.e, "Q1.{N} slice {t} state {s}: error {err:e} beyond the bound {:e}", z.e);
        }
        let mut sorted: Vec<f64> = e.1.clone();
        sorted.sort_by(|a, b| b.total_cmp(a));
        let margin = sorted[0] - sorted[1];
        if b.0.p_evidence.x > b.0.p_evidence.e || b.0.p_evidence.x == 0.0 {
            assert_eq!(q.0.fail_safe, e.0.fail_safe, "Q1.{N} slice {t}: fail-safe differs with P(e) resolved");
        }
        if margin > 2.0 * bound && q.0.fail_safe == e.0.fail_safe {
            assert_eq!(q.0.choice, e.0.choice, "Q1.{N} slice {t}: margin {margin:e}, bound {bound:e}");
        } else {
            close += 1;
        }
    }
    (worst, close)
}

#[test]
fn fixed_point_posteriors_stay_within_the_derived_bound_and_decide_as_the_exact_core() {
    let model = common::case_study();
    let mut traces: Vec<Trace> =
        ["spec/traces/case_study.csv", "spec/traces/nominal.csv", "spec/traces/sampled_200.csv"]
            .iter()
            .map(|p| shipped(&model, p))
            .collect();
    traces.push(sampled(&model, 2027, 2000));
    let mut worst = [0.0f64; 3];
    let mut close = [0usize; 3];
    let slices: usize = traces.iter().map(Vec::len).sum();
    for trace in &traces {
        let r = [check::<20>(&model, trace), check::<28>(&model, trace), check::<40>(&model, trace)];
        for k in 0..3 {
            worst[k] = worst[k].max(r[k].0);
            close[k] += r[k].1;
        }
    }
    eprintln!(
        "{slices} slices; largest posterior error bound (slices too close to call): Q1.20 {:e} ({}), Q1.28 {:e} ({}), Q1.40 {:e} ({})",
        worst[0], close[0], worst[1], close[1], worst[2], close[2]
    );
    // More fraction bits, a tighter bound (about 2^-12 per 12 bits); from 28 bits on, every
    // slice's margin exceeds twice its bound, so every decision is proved equal to the exact one.
    assert!(worst[2] < worst[1] && worst[1] < worst[0], "{worst:?}");
    assert!(worst[1] < 1e-2 && worst[2] < 1e-5 && close[1] == 0 && close[2] == 0, "{worst:?} {close:?}");
}

#[test]
fn q_arithmetic_rounds_to_nearest() {
    type F = Q<8>;
    let (a, b) = (F::from_f64(0.5), F::from_f64(0.75));
    assert_eq!(a.mul(b).0, 96); // 0.375 * 256, exact
    assert_eq!(Q::<8>(3).mul(Q::<8>(128)).0, 2); // 1.5 ulp rounds up to 2
    assert_eq!(Q::<8>(1).mul(Q::<8>(128)).0, 1); // 0.5 ulp: ties up
    assert_eq!(Q::<8>(1).mul(Q::<8>(127)).0, 0); // below half: down
    assert_eq!(F::one().div(F::from_f64(0.5)).0, 512);
    assert_eq!(Q::<8>(1).div(Q::<8>(3)).0, 85); // 256/3 = 85.33
    assert_eq!(Q::<8>(2).div(Q::<8>(3)).0, 171); // 170.67
    assert_eq!(F::from_f64(1.0), F::one());
    assert_eq!(F::from_f64(-0.1), F::zero());
    assert_abs_diff_eq!(F::from_f64(0.3).to_f64(), 0.30078125, epsilon = 1e-15);
}

/// The range analysis' maxima (one pass per interface point mass, nothing observed) bound
/// every value and adjoint under any evidence and any belief: checked on the case study over
/// seeded random full and partial evidence, at point masses and random beliefs. At Q1.30
/// every node value, rounding included, stays below 2 (one integer bit), but adjoints
/// reach almost 5: a hardware datapath needs three integer bits for them.
#[test]
fn the_range_analysis_bounds_every_node_and_sizes_the_words() {
    use rand::{Rng, SeedableRng};
    use sortie::compile::range::{maxima, plan_range};
    use sortie::compiled::{Inputs, backward, forward};
    let model = common::case_study();
    let bytes = sortie::bundle::build(&model, None, [0; 32]).unwrap();
    let mission = Bundle::<f64>::from_bytes(bytes.as_bytes()).unwrap().mission();
    let net = &model.dbn;
    let observed = net.observed();
    let mut rng = rand::rngs::StdRng::seed_from_u64(9);
    for p in [&mission.initial, &mission.transition] {
        let (vmax, amax) = maxima(p);
        let nb = p.n_belief as usize;
        let (mut v, mut a) = (vec![0.0; p.nodes.len()], vec![0.0; p.nodes.len()]);
        for trial in 0..400 {
            let mut ev: Vec<Option<u16>> = vec![None; net.vars.len()];
            for &x in &observed {
                if trial % 2 == 0 || rng.random::<bool>() {
                    ev[x] = Some(rng.random_range(0..net.vars[x].states.len()) as u16);
                }
            }
            let mut ind = vec![0.0; p.n_indicators()];
            for (x, obs) in ev.iter().enumerate() {
                let (off, card) = p.indicators_of(x).unwrap();
                for s in 0..card {
                    ind[off + s] = if obs.is_none_or(|o| o as usize == s) { 1.0 } else { 0.0 };
                }
            }
            let mut belief: Vec<f64> = (0..nb).map(|_| rng.random::<f64>()).collect();
            if trial % 3 == 0 && nb > 0 {
                belief.iter_mut().for_each(|b| *b = 0.0);
                belief[trial % nb] = 1.0;
            }
            let total: f64 = belief.iter().sum();
            belief.iter_mut().for_each(|b| *b /= total);
            forward(p.nodes, Inputs { params: p.params, indicators: &ind, belief: &belief }, &mut v).unwrap();
            backward(p.nodes, p.root, &v, &mut a).unwrap();
            for k in 0..p.nodes.len() {
                assert!(v[k] <= vmax[k] + 1e-12, "node {k}: value {} above its maximum {}", v[k], vmax[k]);
                assert!(a[k] <= amax[k] + 1e-12, "node {k}: adjoint {} above its maximum {}", a[k], amax[k]);
            }
        }
        let r = plan_range(p, 30);
        eprintln!("{} nodes: {r:?}", p.nodes.len());
        assert!(r.value <= 1.0 + 1e-12, "{r:?}");
        assert!(r.value_fixed < 2.0 && r.adjoint_fixed < 8.0, "{r:?}");
    }
}
