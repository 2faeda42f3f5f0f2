//! The plan's serial forms: the text dump is golden (`tests/golden/`, rewritten by
//! `UPDATE_EXPECT=1`), compiling is deterministic byte for byte, the binary form round
//! trips and rejects corrupt input without panicking, and every node value stays in
//! [0, 1] (what justifies a Q1.n fixed-point core).

use proptest::prelude::*;
use sortie::compile::dump::DecodeProblem;
use sortie::compile::{Plan, SliceKind, compile, compile_prediction};
use sortie::model::Network;

fn load(path: &str) -> Network {
    let src = std::fs::read_to_string(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    if path.ends_with(".bif") {
        return sortie::bif::parse_bif(&src).unwrap().network;
    }
    sortie::pipeline::load_model(&src).unwrap().0.dbn
}

fn all_plans(net: &Network) -> Vec<Plan> {
    let mut plans =
        vec![compile(net, SliceKind::Static), compile(net, SliceKind::Initial), compile(net, SliceKind::Transition)];
    if let Some(d) = net.decision() {
        plans.push(compile_prediction(net, d));
    }
    plans
}

#[test]
fn text_dump_of_the_minimal_mission_is_golden() {
    let net = load("spec/examples/minimal.mission");
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden");
    for (name, plan) in
        [("initial", compile(&net, SliceKind::Initial)), ("transition", compile(&net, SliceKind::Transition))]
    {
        let got = plan.dump_text(&net);
        let path = format!("{dir}/minimal.{name}.plan");
        if std::env::var_os("UPDATE_EXPECT").is_some() {
            std::fs::write(&path, &got).unwrap();
        }
        let want = std::fs::read_to_string(&path).unwrap_or_default();
        assert_eq!(got, want, "stale {path}: UPDATE_EXPECT=1 cargo test --test plan_forms");
    }
}

#[test]
fn compiling_twice_gives_the_same_bytes_and_binary_round_trips() {
    for path in ["spec/uav_case_study.mission", "spec/examples/patrol_30.mission", "tests/reference/bnlearn/alarm.bif"]
    {
        let net = load(path);
        for (a, b) in all_plans(&net).iter().zip(all_plans(&net)) {
            let bytes = a.to_bytes();
            assert_eq!(bytes, b.to_bytes(), "{path}: compilation is not deterministic");
            assert_eq!(&Plan::from_bytes(&bytes).unwrap(), a, "{path}");
        }
    }
}

#[test]
fn corrupt_binary_plans_are_errors() {
    let plan = compile(&load("spec/examples/minimal.mission"), SliceKind::Transition);
    let bytes = plan.to_bytes();
    assert_eq!(Plan::from_bytes(&bytes[..bytes.len() - 1]).unwrap_err().problem, DecodeProblem::Truncated);
    assert_eq!(Plan::from_bytes(b"not a plan at all").unwrap_err().problem, DecodeProblem::Magic);
    let mut extra = bytes.clone();
    extra.push(0);
    assert_eq!(Plan::from_bytes(&extra).unwrap_err().problem, DecodeProblem::Trailing);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn mutated_binary_plans_never_panic(flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..4)) {
        let plan = compile(&load("spec/examples/minimal.mission"), SliceKind::Transition);
        let mut bytes = plan.to_bytes();
        for (at, x) in flips {
            let k = at.index(bytes.len());
            bytes[k] ^= x | 1;
        }
        if let Ok(p) = Plan::from_bytes(&bytes) {
            // Whatever decodes is internally consistent.
            prop_assert!(p.validate().is_ok());
        }
    }

    #[test]
    fn node_values_stay_in_the_unit_interval(seed in any::<u64>()) {
        let net = load("spec/uav_case_study.mission");
        let plan = compile(&net, SliceKind::Transition);
        // A random belief in the simplex and random hard evidence.
        let mut x = seed | 1;
        let mut next = || { x ^= x << 13; x ^= x >> 7; x ^= x << 17; (x >> 11) as f64 / (1u64 << 53) as f64 };
        let raw: Vec<f64> = (0..plan.n_belief).map(|_| next()).collect();
        let total: f64 = raw.iter().sum();
        let belief: Vec<f64> = raw.iter().map(|b| b / total).collect();
        let mut ind = vec![1.0; plan.indicator_node.len()];
        for (v, var) in net.vars.iter().enumerate() {
            if next() < 0.5 {
                let s = (next() * var.states.len() as f64) as usize;
                let off = plan.indicator_offset[v] as usize;
                for k in 0..var.states.len() { ind[off + k] = if k == s { 1.0 } else { 0.0 }; }
            }
        }
        let mut values = vec![0.0; plan.nodes.len()];
        let mut adjoint = vec![0.0; plan.nodes.len()];
        plan.eval_f64(&plan.param_values(), &ind, &belief, &mut values, &mut adjoint).unwrap();
        prop_assert!(values.iter().all(|v| (0.0..=1.0 + 1e-12).contains(v)));
    }
}
