//! `check` as the number of scenarios grows: the whole pipeline (parse, lower, every
//! obligation with robustness) on generated missions of 64, 128 and 256 scenarios
//! (`tests/common/scenarios.rs`), in process, so start-up is not in the figure; each
//! sample is one cold check (nothing is cached between them).
//! The case study's whole check too, in process (`check_case_study`).
//! Run: `cargo bench --bench check` (about two minutes).

#[path = "../tests/common/scenarios.rs"]
mod scenarios;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use sortie::obligations::Options;
use std::time::Duration;

fn check_by_scenarios(c: &mut Criterion) {
    let mut group = c.benchmark_group("check_scenarios");
    for n in [64usize, 128, 256] {
        let src = scenarios::mission(n);
        // Verdicts first: every obligation proved, or the figure would time something else.
        let checked = sortie::pipeline::check_source_with(&src, &Options::default());
        let report = checked.report.as_ref().expect("the generated mission validates");
        assert!(!report.refuted() && !report.unknown(), "{n} scenarios: not every obligation proved");
        group.bench_with_input(BenchmarkId::from_parameter(n), &src, |b, src| {
            b.iter(|| sortie::pipeline::check_source_with(src, &Options::default()))
        });
    }
    group.finish();
}

fn check_case_study(c: &mut Criterion) {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap();
    let checked = sortie::pipeline::check_source_with(&src, &Options::default());
    let report = checked.report.as_ref().expect("the case study validates");
    assert!(!report.refuted() && !report.unknown(), "the case study: not every obligation proved");
    c.bench_function("check_case_study", |b| b.iter(|| sortie::pipeline::check_source_with(&src, &Options::default())));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(Duration::from_secs(20));
    targets = check_case_study, check_by_scenarios
}
criterion_main!(benches);
