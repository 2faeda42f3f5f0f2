//! Forward filtering against enumeration of the unrolled network, on random 2TBNs: per
//! slice, every filtered marginal, the log-likelihood and the one-step prediction of the
//! decision variable agree to 1e-12; evidence the model rules out fails safe.

mod common;

use proptest::prelude::*;
use sortie::engine::Engine;
use sortie::learn::smooth::Smoother;
use sortie::model::expand::decode;
use sortie::model::{Cpt, CptRow, Network, Parent, Q, RowMatch, Var, VarKind};

/// A random 2TBN: per variable its cardinality, in-slice parents (earlier variables), lag-1
/// parents (any variable), and weight rows for its initial and transition CPTs.
#[derive(Debug, Clone)]
struct Dbn {
    cards: Vec<usize>,
    now: Vec<Vec<usize>>,
    lag: Vec<Vec<usize>>,
    initial_w: Vec<Vec<Vec<u32>>>,
    transition_w: Vec<Vec<Vec<u32>>>,
    evidence: Vec<Vec<Option<usize>>>,
}

fn rows(cards: &[usize], parents: &[usize], k: usize) -> impl Strategy<Value = Vec<Vec<u32>>> + use<> {
    let n_rows: usize = parents.iter().map(|&p| cards[p]).product();
    // Weights from 0 make impossible evidence reachable, which the fail-safe must handle.
    prop::collection::vec(prop::collection::vec(0u32..20, k), n_rows)
}

fn dbn() -> impl Strategy<Value = Dbn> {
    (2usize..=4, 1usize..=4).prop_flat_map(|(n, t)| {
        let adj = prop::collection::vec(prop::collection::vec(any::<bool>(), n), n);
        let lag = prop::collection::vec(prop::collection::vec(prop::bool::weighted(0.4), n), n);
        (prop::collection::vec(2usize..=3, n), adj, lag).prop_flat_map(move |(cards, adj, lag)| {
            let now: Vec<Vec<usize>> = (0..n).map(|v| (0..v).filter(|&u| adj[v][u]).take(2).collect()).collect();
            let lag: Vec<Vec<usize>> = (0..n).map(|v| (0..n).filter(|&u| lag[v][u]).take(2).collect()).collect();
            // Keep the unrolled joint small enough to enumerate (one extra slice for the prediction).
            let per_slice: usize = cards.iter().product();
            let mut t = t;
            while t > 1 && per_slice.pow(t as u32 + 1) > 30_000 {
                t -= 1;
            }
            let initial_w: Vec<_> = (0..n).map(|v| rows(&cards, &now[v], cards[v])).collect();
            let transition_w: Vec<_> = (0..n)
                .map(|v| {
                    let mut ps = now[v].clone();
                    ps.extend(&lag[v]);
                    rows(&cards, &ps, cards[v])
                })
                .collect();
            let evidence: Vec<_> =
                (0..t).map(|_| cards.iter().map(|&c| prop::option::weighted(0.4, 0..c)).collect::<Vec<_>>()).collect();
            (Just(cards.clone()), Just(now), Just(lag), initial_w, transition_w, evidence).prop_map(
                |(cards, now, lag, initial_w, transition_w, evidence)| Dbn {
                    cards,
                    now,
                    lag,
                    initial_w,
                    transition_w,
                    evidence,
                },
            )
        })
    })
}

fn cpt(parents: Vec<Parent>, cards: &[usize], weights: &[Vec<u32>]) -> Cpt {
    let pcards: Vec<usize> = parents.iter().map(|p| cards[p.var]).collect();
    common::weighted_cpt(parents, &pcards, weights)
}

/// The last variable is the decision variable, so the prediction is exercised.
fn network(d: &Dbn) -> Network {
    let n = d.cards.len();
    let vars = (0..n)
        .map(|v| Var {
            name: format!("x{v}"),
            kind: if v == n - 1 { VarKind::Decision } else { VarKind::Chance },
            states: (0..d.cards[v]).map(|k| format!("s{k}")).collect(),
            reads: None,
            weight: None,
            utility: vec![],
            above: None,
            derived: None,
            meta: Default::default(),
        })
        .collect();
    let now = |v: usize| d.now[v].iter().map(|&p| Parent { var: p, lag: 0 }).collect::<Vec<_>>();
    let initial = (0..n).map(|v| Some(cpt(now(v), &d.cards, &d.initial_w[v]))).collect();
    let transition = (0..n)
        .map(|v| {
            let mut ps = now(v);
            ps.extend(d.lag[v].iter().map(|&p| Parent { var: p, lag: 1 }));
            Some(cpt(ps, &d.cards, &d.transition_w[v]))
        })
        .collect();
    Network { vars, cpt: transition, initial, ..Network::default() }
}

/// P(x_t = s | x_t's parents) straight from the rows, by pattern.
fn prob(c: &Cpt, v: usize, slice: &[usize], before: Option<&[usize]>) -> f64 {
    let row = c
        .rows
        .iter()
        .find(|r| match &r.key {
            RowMatch::Pattern(pat) => pat.iter().zip(&c.parents).all(|(m, par)| {
                let x = if par.lag == 0 { slice[par.var] } else { before.expect("lag arcs after slice 0")[par.var] };
                m.is_none_or(|m| m == x)
            }),
            RowMatch::Otherwise => true,
        })
        .expect("rows cover");
    sortie::model::num::to_f64(&row.probs[slice[v]])
}

/// The unrolled network's probability of a joint assignment of slices 0..k.
fn unrolled(net: &Network, slices: &[&[usize]]) -> f64 {
    let mut p = 1.0;
    for (k, slice) in slices.iter().enumerate() {
        for v in 0..net.vars.len() {
            p *= if k == 0 {
                prob(net.initial[v].as_ref().unwrap(), v, slice, None)
            } else {
                prob(net.cpt[v].as_ref().unwrap(), v, slice, Some(slices[k - 1]))
            };
        }
    }
    p
}

/// The oracle, written for clarity: every assignment of slices 0..=last, weighted by the
/// unrolled network, evidence applied to slices 0..=t. Returns P(e_0..t), the marginals at
/// slice t given e_0..t, and (when last = t + 1) the decision variable at t + 1.
fn enumerate(net: &Network, evidence: &[Vec<Option<usize>>], t: usize, last: usize) -> (f64, Vec<Vec<f64>>, Vec<f64>) {
    let cards: Vec<usize> = net.vars.iter().map(|v| v.states.len()).collect();
    let n = cards.len();
    let all_cards: Vec<usize> = (0..=last).flat_map(|_| cards.iter().copied()).collect();
    let total: usize = all_cards.iter().product();
    let mut p_e = 0.0;
    let mut marg: Vec<Vec<f64>> = cards.iter().map(|&c| vec![0.0; c]).collect();
    let mut pred = vec![0.0; cards[n - 1]];
    for idx in 0..total {
        let x = decode(idx, &all_cards);
        let slices: Vec<&[usize]> = x.chunks(n).collect();
        if (0..=t).any(|k| evidence[k].iter().zip(slices[k]).any(|(e, &xv)| e.is_some_and(|e| e != xv))) {
            continue;
        }
        let p = unrolled(net, &slices);
        p_e += p;
        for v in 0..n {
            marg[v][slices[t][v]] += p;
        }
        if last > t {
            pred[slices[last][n - 1]] += p;
        }
    }
    let norm = |xs: Vec<f64>| xs.into_iter().map(|j| j / p_e).collect::<Vec<_>>();
    (p_e, marg.into_iter().map(norm).collect(), norm(pred))
}

fn close(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-12)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn filtering_equals_unrolled_enumeration(d in dbn()) {
        let net = network(&d);
        let mut engine = Engine::for_network(&net, 1 << 16).unwrap();
        let n = net.vars.len();
        for t in 0..d.evidence.len() {
            let ev: Vec<Option<u16>> = d.evidence[t].iter().map(|e| e.map(|s| s as u16)).collect();
            let (p_e, marg, pred) = enumerate(&net, &d.evidence, t, t + 1);
            let step = engine.step(&ev).unwrap();
            if p_e == 0.0 {
                // The model rules the evidence out: the slice fails safe; the oracle's story ends.
                prop_assert!(step.fail_safe.is_some(), "slice {} has P(e) = 0 but did not fail safe", t);
                break;
            }
            prop_assert!(step.fail_safe.is_none(), "slice {} failed safe with P(e) = {}", t, p_e);
            let ll = step.log_likelihood;
            prop_assert!((ll - p_e.ln()).abs() <= 1e-12 * p_e.ln().abs().max(1.0), "t={} loglik {} vs {}", t, ll, p_e.ln());
            prop_assert!(close(step.prediction, &pred), "t={} prediction {:?} vs {:?}", t, step.prediction, pred);
            prop_assert!(close(step.posterior, &marg[n - 1]), "t={} decision posterior", t);
            for (v, want) in marg.iter().enumerate() {
                prop_assert!(close(engine.marginal(v), want), "t={} x{}: {:?} vs {:?}", t, v, engine.marginal(v), want);
            }
        }
    }
}

/// A two-state HMM small enough to check by hand: rain persists with 0.7, the umbrella is
/// seen with 0.9 when it rains and 0.2 when it does not; prior 0.5. The filtered values
/// after two umbrella days are the textbook's 0.818 and 0.883 (Russell & Norvig, 15.2.1).
#[test]
fn umbrella_world_matches_the_textbook() {
    let half = Q::new(1.into(), 2.into());
    let q = |n: i64, d: i64| Q::new(n.into(), d.into());
    let row = |pat: Vec<Option<usize>>, probs: Vec<Q>| CptRow { key: RowMatch::Pattern(pat), probs, written_sum: None };
    let var = common::plain_var;
    let rain_t = Cpt {
        parents: vec![Parent { var: 0, lag: 1 }],
        rows: vec![row(vec![Some(0)], vec![q(7, 10), q(3, 10)]), row(vec![Some(1)], vec![q(3, 10), q(7, 10)])],
    };
    let umbrella = Cpt {
        parents: vec![Parent { var: 0, lag: 0 }],
        rows: vec![row(vec![Some(0)], vec![q(9, 10), q(1, 10)]), row(vec![Some(1)], vec![q(2, 10), q(8, 10)])],
    };
    // Slice 0 is the first observed day: its prior is the 0.5/0.5 pushed through one transition.
    let rain_0 = Cpt { parents: vec![], rows: vec![row(vec![], vec![half.clone(), half])] };
    let net = Network {
        vars: vec![var("rain", VarKind::Decision, &["yes", "no"]), var("umbrella", VarKind::Sensor, &["yes", "no"])],
        cpt: vec![Some(rain_t), Some(umbrella.clone())],
        initial: vec![Some(rain_0), Some(umbrella)],
        ..Network::default()
    };
    let mut engine = Engine::for_network(&net, 16).unwrap();
    let seen = [None, Some(0)];
    let p1 = engine.step(&seen).unwrap().posterior[0];
    let p2 = engine.step(&seen).unwrap().posterior[0];
    assert!((p1 - 0.818).abs() < 5e-4, "day 1: {p1}");
    assert!((p2 - 0.883).abs() < 5e-4, "day 2: {p2}");
}

/// The smoothing oracle: every assignment of slices 0..T-1 with all the evidence applied.
/// Returns P(e), per slice the marginals given all the evidence, and the most probable
/// assignment with its probability and the runner-up's.
#[allow(clippy::type_complexity)]
fn enumerate_all(net: &Network, evidence: &[Vec<Option<usize>>]) -> (f64, Vec<Vec<Vec<f64>>>, Vec<usize>, f64, f64) {
    let cards: Vec<usize> = net.vars.iter().map(|v| v.states.len()).collect();
    let n = cards.len();
    let len = evidence.len();
    let all_cards: Vec<usize> = (0..len).flat_map(|_| cards.iter().copied()).collect();
    let total: usize = all_cards.iter().product();
    let mut p_e = 0.0;
    let mut marg: Vec<Vec<Vec<f64>>> = (0..len).map(|_| cards.iter().map(|&c| vec![0.0; c]).collect()).collect();
    let (mut best, mut best_p, mut second_p) = (Vec::new(), 0.0, 0.0);
    for idx in 0..total {
        let x = decode(idx, &all_cards);
        let slices: Vec<&[usize]> = x.chunks(n).collect();
        if (0..len).any(|k| evidence[k].iter().zip(slices[k]).any(|(e, &xv)| e.is_some_and(|e| e != xv))) {
            continue;
        }
        let p = unrolled(net, &slices);
        p_e += p;
        for (k, slice) in slices.iter().enumerate() {
            for v in 0..n {
                marg[k][v][slice[v]] += p;
            }
        }
        if p > best_p {
            second_p = best_p;
            best_p = p;
            best = x.clone();
        } else if p > second_p {
            second_p = p;
        }
    }
    for m in marg.iter_mut().flatten().flatten() {
        *m /= p_e;
    }
    (p_e, marg, best, best_p, second_p)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    /// Smoothing and the most probable history against enumeration of the unrolled network;
    /// the last slice's smoothed marginals are the filter's.
    #[test]
    fn smoothing_and_viterbi_equal_unrolled_enumeration(d in dbn()) {
        let net = network(&d);
        let n = net.vars.len();
        let (p_e, marg, best, best_p, second_p) = enumerate_all(&net, &d.evidence);
        let evidence: Vec<Option<u16>> = d.evidence.iter().flatten().map(|e| e.map(|s| s as u16)).collect();
        let smoother = Smoother::new(&net);
        let smoothed = smoother.smooth(&evidence);
        let Ok(smoothed) = smoothed else {
            prop_assert!(p_e == 0.0, "smoothing refused evidence of probability {}", p_e);
            return Ok(());
        };
        prop_assert!(p_e > 0.0);
        prop_assert!((smoothed.log_likelihood - p_e.ln()).abs() <= 1e-12 * p_e.ln().abs().max(1.0));
        let offsets = &smoother.initial.plan.indicator_offset;
        for (t, want) in marg.iter().enumerate() {
            for (v, want) in want.iter().enumerate() {
                let start = t * smoother.n_indicators() + offsets[v] as usize;
                let got = &smoothed.marginals[start..start + want.len()];
                prop_assert!(close(got, want), "t={} x{}: {:?} vs {:?}", t, v, got, want);
            }
        }
        // Checkpointed every other slice, the same numbers.
        let again = Smoother::new(&net).checkpoint_every(2).smooth(&evidence).unwrap();
        prop_assert!(close(&again.marginals, &smoothed.marginals));
        // The last slice: the filter's marginals.
        let mut engine = Engine::for_network(&net, 1 << 16).unwrap();
        for ev in evidence.chunks(n) {
            engine.step(ev).unwrap();
        }
        let last = d.evidence.len() - 1;
        for (v, want) in marg[last].iter().enumerate() {
            prop_assert!(close(engine.marginal(v), want), "filter at the last slice, x{}", v);
        }
        let (states, log_p) = smoother.viterbi(&evidence).unwrap();
        prop_assert!((log_p - best_p.ln()).abs() <= 1e-12 * best_p.ln().abs().max(1.0), "viterbi {} vs {}", log_p, best_p.ln());
        if second_p < best_p * (1.0 - 1e-9) {
            let got: Vec<usize> = states.iter().map(|&s| s as usize).collect();
            prop_assert_eq!(got, best);
        }
    }
}
