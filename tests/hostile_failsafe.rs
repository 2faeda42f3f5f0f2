//! Hostile input, the fail-safe: a slice whose evidence is impossible as a whole keeps its
//! largest consistent part, failure observations first, so a failure that was possible on
//! its own is remembered and the UAV stays in Su (hostile-input issue, "Fail-safe forgets
//! a failure").

use sortie::engine::Engine;

/// The minimal mission plus a link sensor that always reads `up`: `down` is impossible.
fn model() -> sortie::model::Model {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/examples/minimal.mission")).unwrap();
    let src = src.replace(
        "  decision scenario {S0, Su}\n",
        "  sensor link {up, down} reads health_monitor\n  decision scenario {S0, Su}\n",
    );
    let src = src.replace("  scenario | health {", "  link | health {\n    *: {up 1}\n  }\n  scenario | health {");
    sortie::pipeline::load_model(&src).unwrap_or_else(|d| panic!("{d:?}")).0
}

#[test]
fn a_failure_observed_in_an_impossible_slice_keeps_the_uav_in_su() {
    let m = model();
    let net = &m.dbn;
    let (alarm, link) = (net.var_index("hm_alarm").unwrap(), net.var_index("link").unwrap());
    let su = net.vars[net.decision().unwrap()].states.iter().position(|s| s == "Su").unwrap() as u16;
    let mut engine = Engine::new(&m).unwrap();
    let mut ev = vec![None; net.vars.len()];
    ev[alarm] = Some(1);
    ev[link] = Some(1);
    let step = engine.step(&ev).unwrap();
    assert!(step.fail_safe.is_some(), "the slice as a whole is impossible");
    assert_eq!(step.decision(), Some(su));
    // The alarm was kept: the belief says the health failed, and failure is absorbing.
    let health = net.var_index("health").unwrap();
    assert!(engine.marginal(health)[1] > 0.999, "{:?}", engine.marginal(health));
    // Next slice, nothing observed: the network itself decides Su.
    let quiet = vec![None; net.vars.len()];
    let step = engine.step(&quiet).unwrap();
    assert!(step.fail_safe.is_none());
    assert_eq!(step.argmax, Some(su));
    assert_eq!(step.decision(), Some(su));
}

#[test]
fn an_impossible_slice_without_a_failure_keeps_what_is_consistent() {
    let m = model();
    let net = &m.dbn;
    let (alarm, link) = (net.var_index("hm_alarm").unwrap(), net.var_index("link").unwrap());
    let mut engine = Engine::new(&m).unwrap();
    let mut ev = vec![None; net.vars.len()];
    ev[alarm] = Some(0);
    ev[link] = Some(1);
    let step = engine.step(&ev).unwrap();
    assert!(step.fail_safe.is_some());
    // `hm_alarm = off` was kept (it is consistent): P(failed) fell below its prior 0.01.
    let health = net.var_index("health").unwrap();
    assert!(engine.marginal(health)[1] < 0.01, "{:?}", engine.marginal(health));
}
