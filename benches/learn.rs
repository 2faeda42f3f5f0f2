//! Learning's speed: one EM iteration over the case study's flight logs (its E-step, the
//! exact smoother over every slice on both cores; the M-step is one division per entry),
//! and smoothing one flight. The logs are sampled once, outside the timing, from the
//! learning world with the hidden variables blanked (so every table is learned by EM).
//! Run: `cargo bench --bench learn` (about two minutes).

use criterion::{Criterion, criterion_group, criterion_main};
use sortie::engine::sample::Sampler;
use sortie::learn::data::{Data, Flight};
use sortie::learn::em::{self, Options};
use sortie::learn::smooth::Smoother;
use std::hint::black_box;

fn model(src: &str) -> sortie::model::Model {
    sortie::pipeline::load_model(src).expect("spec loads").0
}

/// `flights` flights of `slices` slices, sensors and sources only.
fn logs(world: &sortie::model::Network, flights: usize, slices: usize) -> Data {
    let observed = world.observed();
    let mut data = Data::new(world);
    let mut ev = vec![None; world.vars.len()];
    for f in 0..flights {
        let mut s = Sampler::new(world, f as u64);
        let mut evidence = Vec::with_capacity(slices * ev.len());
        for _ in 0..slices {
            s.next_evidence(&observed, 0.0, &mut ev);
            evidence.extend_from_slice(&ev);
        }
        data.flights.push(Flight { file: 0, rows: vec![0; slices], evidence });
    }
    for &v in &observed {
        data.has_column[v] = true;
    }
    data
}

fn bench(c: &mut Criterion) {
    let spec = model(include_str!("../spec/uav_case_study.mission"));
    let world = model(include_str!("../spec/worlds/learning_world.mission"));
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut g = c.benchmark_group("learn");
    g.sample_size(10);
    for (flights, slices) in [(100usize, 1_000usize), (1_000, 1_000)] {
        let data = logs(&world.dbn, flights, slices);
        // iterations = 0: the E-step under the spec's tables and nothing else.
        let opts = Options { iterations: 0, threads, ..Options::default() };
        let name = format!("em_iteration/case_study/{}_slices", flights * slices);
        g.bench_function(name, |b| b.iter(|| black_box(em::learn(&spec.dbn, &data, &opts).unwrap().history[0])));
    }
    let one = logs(&world.dbn, 1, 10_000);
    let smoother = Smoother::new(&spec.dbn);
    g.bench_function("smooth/case_study/10000_slices", |b| {
        b.iter(|| black_box(smoother.smooth(&one.flights[0].evidence).unwrap().log_likelihood))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
