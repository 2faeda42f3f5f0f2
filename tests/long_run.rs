//! Long missions stay exact: over a seeded sampled trace every belief, marginal and
//! prediction is finite and normalised, and the log-likelihood is finite and falling.
//! (The benchmark `long_run` runs the full 10^7 slices; this test runs 2 * 10^4 in debug.)

mod common;

use sortie::engine::Engine;
use sortie::engine::sample::Sampler;

fn normalised(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite() && (0.0..=1.0 + 1e-12).contains(x)) && (xs.iter().sum::<f64>() - 1.0).abs() <= 1e-12
}

#[test]
fn a_long_sampled_mission_keeps_normalised_finite_beliefs() {
    let model = common::case_study();
    let net = &model.dbn;
    let observed: Vec<usize> = net.observed();
    let mut sampler = Sampler::new(net, 42);
    let mut engine = Engine::new(&model).unwrap();
    let mut ev = vec![None; net.vars.len()];
    let mut last = 0.0;
    for t in 0..20_000u64 {
        sampler.next_evidence(&observed, 0.05, &mut ev);
        let step = engine.step(&ev).unwrap();
        assert!(step.fail_safe.is_none(), "slice {t}: sampled evidence is possible");
        assert!(normalised(step.posterior) && normalised(step.prediction), "slice {t}");
        assert!(step.log_likelihood.is_finite() && step.log_likelihood <= last, "slice {t}");
        last = step.log_likelihood;
        assert!(normalised(engine.belief()), "slice {t}: belief");
        for v in 0..net.vars.len() {
            assert!(normalised(engine.marginal(v)), "slice {t}: {}", net.vars[v].name);
        }
    }
    // ln P(e) of 2 * 10^4 slices is far below f64's smallest positive number: only a
    // log-space accumulation keeps it.
    assert!(last < -745.0, "{last}");
}
