//! The 10^7-slice mission: a seeded trace sampled from the case study's own DBN, filtered
//! slice by slice, every posterior and prediction checked finite and normalised.
//! Run: `cargo bench --bench long_run` (about a minute); pass a slice count to shorten it.

use sortie::engine::Engine;
use sortie::engine::sample::Sampler;
use std::time::Instant;

fn normalised(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite()) && (xs.iter().sum::<f64>() - 1.0).abs() <= 1e-12
}

fn main() {
    let slices: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(10_000_000);
    let src = include_str!("../spec/uav_case_study.mission");
    let (model, _) = sortie::pipeline::load_model(src).expect("spec loads");
    let net = &model.dbn;
    let observed: Vec<usize> = net.observed();
    let mut sampler = Sampler::new(net, 2026);
    let mut engine = Engine::new(&model).expect("engine");
    let mut ev = vec![None; net.vars.len()];
    let (mut sampling, mut filtering) = (0.0f64, 0.0f64);
    let mut ll = 0.0;
    let mut decisions = vec![0u64; net.vars[engine.decision_var().unwrap()].states.len()];
    for t in 0..slices {
        let t0 = Instant::now();
        sampler.next_evidence(&observed, 0.05, &mut ev);
        let t1 = Instant::now();
        let step = engine.step(&ev).expect("slice");
        filtering += t1.elapsed().as_secs_f64();
        sampling += (t1 - t0).as_secs_f64();
        assert!(step.fail_safe.is_none(), "slice {t}: sampled evidence is possible");
        assert!(normalised(step.posterior) && normalised(step.prediction), "slice {t}: not normalised");
        assert!(step.log_likelihood.is_finite() && step.log_likelihood <= ll, "slice {t}: log-likelihood");
        ll = step.log_likelihood;
        decisions[step.decision().unwrap() as usize] += 1;
    }
    assert!(normalised(engine.belief()), "final belief");
    println!("long_run: {slices} slices, all posteriors finite and normalised within 1e-12");
    println!(
        "  filtering {:.2} s ({:.0} ns/slice, including the checks), sampling {:.2} s",
        filtering,
        filtering * 1e9 / slices as f64,
        sampling
    );
    println!("  log-likelihood {ll:.6e} ({:.4} per slice)", ll / slices as f64);
    println!("  decisions per scenario: {decisions:?}");
}
