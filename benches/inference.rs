//! Criterion benchmarks of the compiled engine: static queries on bnlearn networks.
//! Run: `cargo bench --bench inference`; figures are recorded in BENCHMARKS.md.

use criterion::{Criterion, criterion_group, criterion_main};
use sortie::infer::StaticEngine;
use std::hint::black_box;

fn alarm_five_evidence(c: &mut Criterion) {
    let src = include_str!("../tests/reference/bnlearn/alarm.bif");
    let net = sortie::bif::parse_bif(src).expect("alarm reads").network;
    let mut ev = vec![None; net.vars.len()];
    for (var, state) in [("HISTORY", "TRUE"), ("CVP", "LOW"), ("PCWP", "NORMAL"), ("BP", "LOW"), ("HRBP", "HIGH")] {
        let v = net.var_index(var).unwrap();
        ev[v] = Some(net.vars[v].states.iter().position(|s| s == state).unwrap());
    }
    let mut engine = StaticEngine::new(&net);
    eprintln!(
        "alarm plan: {} nodes, {} ops, {} params",
        engine.plan().nodes.len(),
        engine.plan().n_ops(),
        engine.plan().params.len()
    );
    c.bench_function("alarm_all_marginals_5_evidence", |b| b.iter(|| black_box(engine.query(black_box(&ev)).unwrap())));
}

criterion_group!(benches, alarm_five_evidence);
criterion_main!(benches);
