//! Differential tests of the compiled engine against brute-force enumeration of the joint,
//! on random DAGs (up to 10 variables, up to 4 states, joints up to 2^16 states), random CPTs and random evidence.

mod common;

use proptest::prelude::*;
use sortie::infer::{PlanForm, StaticEngine};
use sortie::model::num::to_f64;
use sortie::model::{Network, Parent, RowMatch, Var, VarKind};

/// A random network description: per variable its cardinality, its parents (earlier
/// variables) and one weight vector per parent configuration.
#[derive(Debug, Clone)]
struct Spec {
    cards: Vec<usize>,
    parents: Vec<Vec<usize>>,
    weights: Vec<Vec<Vec<u32>>>,
    evidence: Vec<Option<usize>>,
}

/// Lowers cardinalities (largest first) until the joint has at most 2^16 states, so the
/// enumeration oracle stays fast with 10 variables.
fn bounded(mut cards: Vec<usize>) -> Vec<usize> {
    while cards.iter().product::<usize>() > 1 << 16 {
        let k = (0..cards.len()).max_by_key(|&k| (cards[k], k)).unwrap();
        cards[k] -= 1;
    }
    cards
}

fn spec() -> impl Strategy<Value = Spec> {
    spec_with(100)
}

/// As `spec`, with CPT weights below `weight`: a small bound gives many zero entries, so
/// messages and joints are 0 in places (deterministic CPTs, impossible configurations).
fn spec_with(weight: u32) -> impl Strategy<Value = Spec> {
    (1usize..=10).prop_flat_map(move |n| {
        (
            prop::collection::vec(2usize..=4, n).prop_map(bounded),
            prop::collection::vec(prop::collection::vec(any::<bool>(), n), n),
        )
            .prop_flat_map(move |(cards, adj)| {
                // Parents: earlier variables, at most 3.
                let parents: Vec<Vec<usize>> =
                    (0..n).map(|v| (0..v).filter(|&u| adj[v][u]).take(3).collect()).collect();
                tables_and_evidence(cards, parents, weight)
            })
    })
}

/// A network of these cards and parents: CPT weights below `weight`, evidence on about
/// 40% of the variables.
fn tables_and_evidence(cards: Vec<usize>, parents: Vec<Vec<usize>>, weight: u32) -> impl Strategy<Value = Spec> {
    let weights = (0..cards.len())
        .map(|v| {
            let rows = parents[v].iter().map(|&p| cards[p]).product::<usize>();
            prop::collection::vec(prop::collection::vec(0u32..weight, cards[v]), rows)
        })
        .collect::<Vec<_>>();
    let evidence = cards.iter().map(|&c| prop::option::weighted(0.4, 0..c)).collect::<Vec<_>>();
    (Just(cards), Just(parents), weights, evidence).prop_map(|(cards, parents, weights, evidence)| Spec {
        cards,
        parents,
        weights,
        evidence,
    })
}

/// Pathfinder's shape: variable 0 (up to 6 states) is a parent of every other variable,
/// some of which have one more earlier parent. The leaves' messages share the hub's scope,
/// so the factor plan multiplies them in steps of their own before the hub is summed out.
fn star_with(weight: u32) -> impl Strategy<Value = Spec> {
    (3usize..=9, 2usize..=6).prop_flat_map(move |(n, hub)| {
        (prop::collection::vec(2usize..=3, n - 1), prop::collection::vec(any::<(bool, usize)>(), n)).prop_flat_map(
            move |(cards, extra)| {
                let cards: Vec<usize> = bounded(std::iter::once(hub).chain(cards).collect());
                let parents: Vec<Vec<usize>> = (0..n)
                    .map(|v| match (v, extra[v]) {
                        (0, _) => vec![],
                        (v, (true, u)) if v > 1 && u % v != 0 => vec![0, u % v],
                        _ => vec![0],
                    })
                    .collect();
                tables_and_evidence(cards, parents, weight)
            },
        )
    })
}

/// Exact rows: weights normalised as rationals (an all-zero row becomes uniform).
fn network(s: &Spec) -> Network {
    let n = s.cards.len();
    let vars = (0..n)
        .map(|v| Var {
            name: format!("x{v}"),
            kind: VarKind::Chance,
            states: (0..s.cards[v]).map(|k| format!("s{k}")).collect(),
            reads: None,
            weight: None,
            utility: vec![],
            above: None,
            derived: None,
            meta: Default::default(),
        })
        .collect();
    let cpt = (0..n)
        .map(|v| {
            let pcards: Vec<usize> = s.parents[v].iter().map(|&p| s.cards[p]).collect();
            let parents = s.parents[v].iter().map(|&p| Parent { var: p, lag: 0 }).collect();
            Some(common::weighted_cpt(parents, &pcards, &s.weights[v]))
        })
        .collect();
    Network { vars, cpt, initial: vec![None; n], ..Network::default() }
}

/// The oracle: sum the joint over every assignment, written for clarity.
fn enumerate(net: &Network, evidence: &[Option<usize>]) -> (f64, Vec<Vec<f64>>) {
    let cards: Vec<usize> = net.vars.iter().map(|v| v.states.len()).collect();
    let total: usize = cards.iter().product();
    let mut p_e = 0.0;
    let mut joint: Vec<Vec<f64>> = cards.iter().map(|&c| vec![0.0; c]).collect();
    for idx in 0..total {
        let x = sortie::model::expand::decode(idx, &cards);
        if evidence.iter().zip(&x).any(|(e, &xv)| e.is_some_and(|e| e != xv)) {
            continue;
        }
        let mut p = 1.0;
        for (v, cpt) in net.cpt.iter().enumerate() {
            let cpt = cpt.as_ref().unwrap();
            let row = cpt
                .rows
                .iter()
                .find(|r| match &r.key {
                    RowMatch::Pattern(pat) => {
                        pat.iter().zip(&cpt.parents).all(|(m, par)| m.is_none_or(|m| m == x[par.var]))
                    }
                    RowMatch::Otherwise => true,
                })
                .unwrap();
            p *= to_f64(&row.probs[x[v]]);
        }
        p_e += p;
        for (v, &xv) in x.iter().enumerate() {
            joint[v][xv] += p;
        }
    }
    (p_e, joint.into_iter().map(|m| m.into_iter().map(|j| j / p_e).collect()).collect())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn compiled_engine_equals_enumeration(s in spec()) {
        let net = network(&s);
        let (p_e, marg) = enumerate(&net, &s.evidence);
        // Both plan forms, against the same enumeration.
        for form in [PlanForm::Circuit, PlanForm::Factor] {
            let mut engine = StaticEngine::with_form(&net, form, u128::MAX).unwrap();
            match engine.query(&s.evidence) {
                Ok(post) => {
                    prop_assert!((post.p_evidence - p_e).abs() <= 1e-12, "{:?}: P(e) {} vs {}", form, post.p_evidence, p_e);
                    for (v, (got, want)) in post.marginals.iter().zip(&marg).enumerate() {
                        for (g, w) in got.iter().zip(want) {
                            prop_assert!((g - w).abs() <= 1e-12, "{:?} x{}: {:?} vs {:?}", form, v, got, want);
                        }
                    }
                }
                Err(_) => prop_assert!(p_e == 0.0, "{:?} refused evidence with P(e) = {}", form, p_e),
            }
        }
    }
}

/// Asserts `engine`'s answer to `evidence` is the enumeration's.
fn agrees(
    engine: &mut StaticEngine,
    net: &Network,
    evidence: &[Option<usize>],
    form: PlanForm,
) -> Result<(), TestCaseError> {
    let (p_e, marg) = enumerate(net, evidence);
    match engine.query(evidence) {
        Ok(post) => {
            prop_assert!((post.p_evidence - p_e).abs() <= 1e-12, "{:?}: P(e) {} vs {}", form, post.p_evidence, p_e);
            for (v, (got, want)) in post.marginals.iter().zip(&marg).enumerate() {
                for (g, w) in got.iter().zip(&want[..]) {
                    prop_assert!((g - w).abs() <= 1e-12, "{:?} x{}: {:?} vs {:?}", form, v, got, want);
                }
            }
        }
        Err(_) => prop_assert!(p_e == 0.0, "{:?} refused evidence with P(e) = {}", form, p_e),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    /// One engine answers a sequence of queries (what `infer --evidence-file` does): nothing
    /// of a previous query's evidence may leak into the next, and CPTs with many zeros make
    /// messages 0 where the factor plan's reverse pass divides by them.
    #[test]
    fn a_reused_engine_answers_every_query_of_a_sequence(
        s in spec_with(3),
        more in prop::collection::vec(prop::collection::vec(prop::option::weighted(0.3, 0usize..4), 10), 4),
    ) {
        let net = network(&s);
        let mut queries = vec![s.evidence.clone()];
        for ev in more {
            let ev: Vec<Option<usize>> = ev.iter().zip(&s.cards).map(|(e, &c)| e.map(|x| x % c)).collect();
            queries.push(ev);
        }
        queries.push(s.evidence.clone());
        for form in [PlanForm::Circuit, PlanForm::Factor] {
            let mut engine = StaticEngine::with_form(&net, form, u128::MAX).unwrap();
            for ev in &queries {
                agrees(&mut engine, &net, ev, form)?;
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    /// A hub with many children, CPTs with zeros, a sequence of queries on one engine.
    #[test]
    fn a_hub_with_many_children_answers_every_query(
        s in prop_oneof![star_with(3), star_with(100)],
        more in prop::collection::vec(prop::collection::vec(prop::option::weighted(0.3, 0usize..6), 9), 3),
    ) {
        let net = network(&s);
        let mut queries = vec![s.evidence.clone()];
        queries.extend(more.iter().map(|ev| ev.iter().zip(&s.cards).map(|(e, &c)| e.map(|x| x % c)).collect()));
        queries.push(vec![None; s.cards.len()]);
        let mut engine = StaticEngine::with_form(&net, PlanForm::Factor, u128::MAX).unwrap();
        for ev in &queries {
            agrees(&mut engine, &net, ev, PlanForm::Factor)?;
        }
    }
}
