//! Criterion benchmarks of the compiled engine: static queries on bnlearn networks and
//! DBN slice updates: filtering alone (marginals, prediction, ranking), and the whole
//! slice (plus thresholds, MCDM expected utilities and placement).
//! Static queries on the two plan forms for networks with large cliques (water, pigs), and
//! warm queries (the evidence changing every query) on the factor plan.
//! Run: `cargo bench --bench inference`; figures are recorded in BENCHMARKS.md.

use criterion::{Criterion, criterion_group, criterion_main};
use sortie::engine::Engine;
use sortie::engine::sample::Sampler;
use sortie::infer::StaticEngine;
use std::hint::black_box;

/// 1024 slices of evidence sampled from the model's own DBN (seed 5, 10% unobserved).
fn sampled_trace(model: &sortie::model::Model) -> Vec<Vec<Option<u16>>> {
    let net = &model.dbn;
    let observed: Vec<usize> = net.observed();
    let mut sampler = Sampler::new(net, 5);
    (0..1024)
        .map(|_| {
            let mut ev = vec![None; net.vars.len()];
            sampler.next_evidence(&observed, 0.1, &mut ev);
            ev
        })
        .collect()
}

/// One slice update per iteration over a seeded trace the model itself produces, so the
/// evidence varies the way a real mission's does.
fn slice_update(c: &mut Criterion, name: &str, src: &str, decide: bool) {
    let (model, _) = sortie::pipeline::load_model(src).expect("spec loads");
    let net = &model.dbn;
    let trace = sampled_trace(&model);
    // Without the decision function: filtering, marginals, prediction and the ranking only.
    let mut engine = if decide { Engine::new(&model) } else { Engine::for_network(net, 1 << 16) }.expect("engine");
    let m = engine.mission();
    eprintln!(
        "{name}: {} variables, interface {} states; nodes initial {} transition {}; bundle {} bytes",
        net.vars.len(),
        m.initial.outputs.len(),
        m.initial.nodes.len(),
        m.transition.nodes.len(),
        engine.bundle().len()
    );
    engine.step(&trace[0]).expect("slice 0");
    let mut k = 1;
    c.bench_function(name, |b| {
        b.iter(|| {
            let step = engine.step(black_box(&trace[k])).expect("slice");
            k = if k + 1 == trace.len() { 1 } else { k + 1 };
            black_box(step.decision())
        })
    });
}

/// The onboard path: the case study's bundle validated from bytes by the core reader, one
/// `Mission::step` per iteration over caller storage (no engine, no host tables).
fn case_study_core(c: &mut Criterion) {
    use sortie::compiled::bundle::Bundle;
    use sortie::compiled::mission::State;
    let (model, _) = sortie::pipeline::load_model(include_str!("../spec/uav_case_study.mission")).expect("spec loads");
    let trace = sampled_trace(&model);
    let bytes = sortie::bundle::build(&model, None, [0; 32]).expect("bundle");
    let mission = Bundle::<f64>::from_bytes(bytes.as_bytes()).expect("valid").mission();
    eprintln!("case_study_core_step: bundle {} bytes, RAM {} bytes", bytes.len(), mission.ram().bytes::<f64>());
    let mut own = sortie::bundle::OwnedStorage::new(&mission);
    let mut storage = own.storage();
    let mut state = State::default();
    mission.step(&mut storage, &mut state, &trace[0], &[]).expect("slice 0");
    let mut k = 1;
    c.bench_function("case_study_core_step", |b| {
        b.iter(|| {
            let d = mission.step(&mut storage, &mut state, black_box(&trace[k]), &[]).expect("slice");
            k = if k + 1 == trace.len() { 1 } else { k + 1 };
            black_box(d.choice.scenario)
        })
    });
}

fn case_study_slice(c: &mut Criterion) {
    let src = include_str!("../spec/uav_case_study.mission");
    slice_update(c, "case_study_filter_only", src, false);
    slice_update(c, "case_study_slice_update", src, true);
    case_study_core(c);
}

fn patrol_30_slice(c: &mut Criterion) {
    slice_update(c, "patrol_30_slice_update", include_str!("../spec/examples/patrol_30.mission"), true);
}

fn alarm_five_evidence(c: &mut Criterion) {
    let src = include_str!("../tests/reference/bnlearn/alarm.bif");
    let net = sortie::bif::parse_bif(src).expect("alarm reads").network;
    let mut ev = vec![None; net.vars.len()];
    for (var, state) in [("HISTORY", "TRUE"), ("CVP", "LOW"), ("PCWP", "NORMAL"), ("BP", "LOW"), ("HRBP", "HIGH")] {
        let v = net.var_index(var).unwrap();
        ev[v] = Some(net.vars[v].states.iter().position(|s| s == state).unwrap());
    }
    let mut engine = StaticEngine::new(&net);
    if let Some(plan) = engine.plan() {
        eprintln!("alarm plan: {} nodes, {} ops, {} params", plan.nodes.len(), plan.n_ops(), plan.params.len());
    }
    c.bench_function("alarm_all_marginals_5_evidence", |b| b.iter(|| black_box(engine.query(black_box(&ev)).unwrap())));
}

/// Every marginal of water and of pigs (the two reference networks with large cliques) and
/// of alarm (a small one, which the size rule gives the circuit), on each plan form: empty
/// evidence, and warm queries (64 seeded evidence sets of 3 observed variables in turn, so
/// each query changes the evidence as a batch of queries does).
fn large_cliques(c: &mut Criterion) {
    use sortie::infer::PlanForm;
    for (name, src) in [
        ("alarm", include_str!("../tests/reference/bnlearn/alarm.bif")),
        ("water", include_str!("../tests/reference/bnlearn/water.bif")),
        ("pigs", include_str!("../tests/reference/bnlearn/pigs.bif")),
    ] {
        let net = sortie::bif::parse_bif(src).expect("network reads").network;
        let ev = vec![None; net.vars.len()];
        let queries = three_observed(&net, 64);
        for (form, label) in [(PlanForm::Factor, "factor"), (PlanForm::Circuit, "circuit")] {
            let mut engine = StaticEngine::with_form(&net, form, u128::MAX).expect("no limit");
            c.bench_function(&format!("{name}_all_marginals_{label}"), |b| {
                b.iter(|| black_box(engine.evaluate(black_box(&ev)).unwrap()))
            });
            let mut k = 0;
            c.bench_function(&format!("{name}_warm_query_3_observed_{label}"), |b| {
                b.iter(|| {
                    k = (k + 1) % queries.len();
                    black_box(engine.evaluate(black_box(&queries[k])).ok())
                })
            });
        }
    }
}

/// `n` evidence sets of 3 observed variables in uniformly drawn states (a small LCG, seed 2026).
fn three_observed(net: &sortie::model::Network, n: usize) -> Vec<Vec<Option<usize>>> {
    let mut seed = 2026u64;
    let mut next = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 33) as usize
    };
    (0..n)
        .map(|_| {
            let mut ev = vec![None; net.vars.len()];
            for _ in 0..3 {
                let v = next() % net.vars.len();
                ev[v] = Some(next() % net.vars[v].states.len());
            }
            ev
        })
        .collect()
}

criterion_group!(benches, alarm_five_evidence, case_study_slice, patrol_30_slice, large_cliques);
criterion_main!(benches);
