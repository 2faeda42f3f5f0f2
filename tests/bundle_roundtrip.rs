//! Mission bundles on random small specs: built, copied out as a file would be, reloaded
//! through the core reader (`compiled::bundle::Bundle::from_bytes`) and stepped with the
//! test's own storage over sampled traces (with impossible evidence mixed in), they give
//! the decisions and posteriors of `engine::Engine` (1e-12), and the placements an
//! independent oracle computes live from the MCDM (`Decider::place`, no table) and the
//! rules. Corrupted bundles (truncated, bytes flipped, flipped with the checksum
//! repaired) are rejected with a byte offset inside the bundle, or (only when repaired
//! into another valid bundle) step without panicking.

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use sortie::bundle::AlignedBytes;
use sortie::bundle::OwnedStorage;
use sortie::compiled::bundle::{Bundle, checksum};
use sortie::compiled::decide::Rule;
use sortie::compiled::mission::State;
use sortie::decide::Decider;
use sortie::engine::Engine;
use sortie::engine::sample::Sampler;
use sortie::model::Model;

/// A row of `n` probabilities in hundredths summing to 1; zeros allowed (impossible
/// evidence must occur).
fn row(n: usize) -> impl Strategy<Value = Vec<u32>> {
    prop::collection::vec(0u32..100, n).prop_map(move |w| {
        let total: u32 = w.iter().sum::<u32>().max(1);
        let mut r: Vec<u32> = w.iter().map(|x| x * 100 / total).collect();
        let short = 100 - r.iter().sum::<u32>();
        r[0] += short;
        r
    })
}

fn fmt_row(states: &[&str], r: &[u32]) -> String {
    states.iter().zip(r).map(|(s, p)| format!("{s} {}.{:02}", p / 100, p % 100)).collect::<Vec<_>>().join(" ")
}

#[derive(Debug, Clone)]
struct Knobs {
    alarm_ok: Vec<u32>,
    seen: [Vec<u32>; 2],
    world: Vec<u32>,
    scen: [Vec<u32>; 4],
    threshold: Option<u32>,
    fallback: bool,
    deadline: u32,
    latency: [u32; 4],
    lut: [u32; 2],
    load: Vec<u32>,
    speed: [Vec<u32>; 6],
}

fn knobs() -> impl Strategy<Value = Knobs> {
    (
        (row(2), row(2), row(2), row(2)),
        (row(3), row(3), row(3), row(3)),
        (
            prop::option::of(1u32..99),
            any::<bool>(),
            20u32..400,
            prop::array::uniform4(5u32..200),
            prop::array::uniform2(10u32..80),
        ),
        (row(2), row(2), row(2), row(2), row(2), row(2), row(2)),
    )
        .prop_map(
            |(
                (alarm_ok, s0, s1, world),
                (c0, c1, c2, c3),
                (threshold, fallback, deadline, latency, lut),
                (load, p0, p1, p2, p3, p4, p5),
            )| Knobs {
                alarm_ok,
                seen: [s0, s1],
                world,
                scen: [c0, c1, c2, c3],
                threshold,
                fallback,
                deadline,
                latency,
                lut,
                load,
                speed: [p0, p1, p2, p3, p4, p5],
            },
        )
}

/// Two tasks whose HW versions may not fit together (LUTs) or in time (deadline), three
/// scenarios (S0 runs both, S1 the second, Su the first), an alarm failure, a sensor that
/// reads the (absorbing) health exactly (so random evidence is often impossible), an
/// optional threshold rule and fallback, and an MCDM with one external factor.
fn mission(k: &Knobs) -> String {
    let s = ["S0", "S1", "Su"];
    let pl = ["hw_hw", "hw_sw", "sw_hw", "sw_sw", "hw", "sw"];
    let speed: String =
        pl.iter().zip(&k.speed).map(|(p, r)| format!("    {p}, *: {}\n", fmt_row(&["fast", "slow"], r))).collect();
    let rules = k.threshold.map_or(String::new(), |t| format!("  threshold S1 >= 0.{t:02}\n"))
        + if k.fallback { "  fallback S0\n" } else { "" };
    format!(
        "mission r {{\n  slice 1 s\n  horizon 2\n}}\n\nplatform p {{\n  lut 100\n  ff 100\n  dsp 10\n  bram18 10\n  cpu_cores 1\n  clock 100 MHz\n  deadline {dl} ms\n}}\n\nsignal hm \"HM\"\n\n\
task a {{\n  sw {{\n    latency {l0} ms\n  }}\n  hw {{\n    latency {l1} ms\n    lut {u0}\n  }}\n}}\n\n\
task b {{\n  sw {{\n    latency {l2} ms\n  }}\n  hw {{\n    latency {l3} ms\n    lut {u1}\n  }}\n}}\n\n\
scenario S0 \"both\" {{\n  run a\n  run b\n  priority 3\n}}\n\nscenario S1 \"b\" {{\n  run b\n  priority 2\n}}\n\nscenario Su \"land\" {{\n  run a\n  priority 1\n  emergency\n}}\n\n\
network {{\n  chance health {{ok, failed}}\n  chance world {{x, y}}\n  sensor alarm {{off, on}} reads hm\n  sensor seen {{no, yes}} reads hm\n  sensor stuck {{lo, hi}} reads hm\n  decision scenario {{S0, S1, Su}}\n\n\
  initial health {{ ok 0.9 failed 0.1 }}\n  health | health[t-1] {{\n    ok: ok 0.9 failed 0.1\n    failed: {{failed 1}}\n  }}\n\
  initial world {{ x 0.5 y 0.5 }}\n  world | world[t-1] {{\n    x: {w0}\n    y: {w1}\n  }}\n\
  alarm | health {{\n    ok: {ao}\n    failed: off 0.10 on 0.90\n  }}\n  seen | world {{\n    x: {s0}\n    y: {s1}\n  }}\n  stuck | health {{\n    ok: {{lo 1}}\n    failed: {{hi 1}}\n  }}\n\
  scenario | health, world {{\n    ok, x: {c0}\n    ok, y: {c1}\n    failed, x: {c2}\n    failed, y: {c3}\n  }}\n\n  failure alarm = on\n{rules}}}\n\n\
mcdm {{\n  input scenario\n  decision placement {{hw_hw, hw_sw, sw_hw, sw_sw, hw, sw}}\n  external load {{low, high}}\n\
  criterion speed {{fast, slow}} weight 1 utility {{fast 1 slow 0}}\n  load {{ {ld} }}\n  speed | placement, load {{\n{speed}  }}\n}}\n",
        dl = k.deadline,
        l0 = k.latency[0],
        l1 = k.latency[1],
        l2 = k.latency[2],
        l3 = k.latency[3],
        u0 = k.lut[0],
        u1 = k.lut[1],
        w0 = fmt_row(&["x", "y"], &k.world),
        w1 = fmt_row(&["x", "y"], &[k.world[1], k.world[0]]),
        ao = fmt_row(&["off", "on"], &k.alarm_ok),
        s0 = fmt_row(&["no", "yes"], &k.seen[0]),
        s1 = fmt_row(&["no", "yes"], &k.seen[1]),
        c0 = fmt_row(&s, &k.scen[0]),
        c1 = fmt_row(&s, &k.scen[1]),
        c2 = fmt_row(&s, &k.scen[2]),
        c3 = fmt_row(&s, &k.scen[3]),
        ld = fmt_row(&["low", "high"], &k.load),
    )
}

fn load(k: &Knobs) -> Option<Model> {
    sortie::pipeline::load_model(&mission(k)).ok().map(|m| m.0)
}

/// Sampled evidence (10% unobserved), every fourth slice with every observed variable set
/// to a random state, which the model often rules out; and random MCDM evidence.
/// One slice's DBN evidence and MCDM evidence.
type Slice = (Vec<Option<u16>>, Vec<Option<u16>>);

fn traces(model: &Model, seed: u64, n: usize) -> Vec<Slice> {
    let net = &model.dbn;
    let observed = net.observed();
    let mut sampler = Sampler::new(net, seed);
    let mut x = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    let mut next = move |m: u64| {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 33) % m
    };
    (0..n)
        .map(|t| {
            let mut ev = vec![None; net.vars.len()];
            sampler.next_evidence(&observed, 0.1, &mut ev);
            if t % 4 == 3 {
                for &v in &observed {
                    ev[v] = Some(next(net.vars[v].states.len() as u64) as u16);
                }
            }
            let mcdm = vec![[None, Some(0), Some(1)][next(3) as usize], None, None, None];
            (ev, mcdm)
        })
        .collect()
}

/// The placement the rules and a live MCDM query choose for the flown scenario, without
/// the bundle's table: the oracle for `Choice::placement` and `fallback_from`.
fn oracle_choice(dec: &mut Decider, chosen: u16, mcdm: &[Option<u16>]) -> (u16, Option<usize>, Option<u16>) {
    if let Some(k) = dec.place(chosen, mcdm) {
        return (chosen, Some(k), None);
    }
    match dec.fallback().filter(|&f| f != chosen) {
        Some(f) => (f, dec.place(f, mcdm), Some(chosen)),
        None => (chosen, None, Some(chosen)),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn a_reloaded_bundle_decides_as_the_engine_and_the_oracle(k in knobs(), seed in 0u64..1000) {
        let model = load(&k).expect("the generated spec validates");
        let mut engine = Engine::new(&model).unwrap();
        // As a file: copied out byte by byte, read back into fresh aligned storage.
        let file: Vec<u8> = engine.bundle().to_vec();
        let bytes = AlignedBytes::new(&file);
        let mission = Bundle::<f64>::from_bytes(bytes.as_bytes()).unwrap().mission();
        let mut own = OwnedStorage::new(&mission);
        let mut state = State::default();
        let mut oracle = Decider::new(&model);
        let su = 2u16;
        let alarm = model.dbn.var_index("alarm").unwrap();
        for (t, (ev, mcdm)) in traces(&model, seed, 24).iter().enumerate() {
            let d = mission.step(&mut own.storage(), &mut state, ev, mcdm).unwrap();
            let step = engine.step_observed(ev, mcdm).unwrap();
            prop_assert_eq!(d.choice, step.choice, "slice {}", t);
            prop_assert_eq!(d.fail_safe, step.fail_safe.is_some());
            prop_assert_eq!(d.argmax, step.argmax);
            let post = mission.posterior(own.marginals());
            for (a, b) in post.iter().zip(step.posterior) {
                prop_assert!((a - b).abs() <= 1e-12, "slice {}: {:?} vs {:?}", t, post, step.posterior);
            }
            prop_assert!((d.log_likelihood - step.log_likelihood).abs() <= 1e-12 || d.log_likelihood == step.log_likelihood);
            // The oracle: the rules on the posterior, then a live MCDM query.
            let chosen = if ev[alarm] == Some(1) {
                prop_assert_eq!(d.choice.rule, Some(Rule::Failure(0)));
                su
            } else if d.fail_safe {
                su
            } else if let Some(th) = k.threshold.filter(|&th| post[1] >= th as f64 / 100.0) {
                prop_assert_eq!(d.choice.rule, Some(Rule::Threshold(0)), "threshold {}", th);
                1
            } else {
                d.argmax.unwrap()
            };
            let (flown, placement, from) = oracle_choice(&mut oracle, chosen, mcdm);
            prop_assert_eq!(d.choice.scenario, Some(flown), "slice {}", t);
            prop_assert_eq!(d.choice.placement, placement);
            prop_assert_eq!(d.choice.fallback_from, from);
        }
    }

    #[test]
    fn corrupted_bundles_are_rejected_with_an_offset_never_a_panic(
        k in knobs(),
        cuts in prop::collection::vec(any::<prop::sample::Index>(), 4),
        flips in prop::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 8),
    ) {
        let model = load(&k).expect("the generated spec validates");
        let engine = Engine::new(&model).unwrap();
        let good = engine.bundle().to_vec();
        for cut in &cuts {
            let n = cut.index(good.len());
            let short = AlignedBytes::new(&good[..n]);
            let e = Bundle::<f64>::from_bytes(short.as_bytes()).unwrap_err();
            prop_assert!(e.offset <= n, "{} beyond {}", e, n);
        }
        for (at, x) in &flips {
            let mut bad = good.clone();
            let i = at.index(bad.len());
            bad[i] ^= x;
            let plain = AlignedBytes::new(&bad);
            let e = Bundle::<f64>::from_bytes(plain.as_bytes()).unwrap_err();
            prop_assert!(e.offset < bad.len(), "{}", e);
            // With the checksum repaired, the structural checks must catch it, or the
            // bundle is another valid one that steps without panicking.
            let sum = checksum(&bad);
            bad[20..24].copy_from_slice(&sum.to_le_bytes());
            let repaired = AlignedBytes::new(&bad);
            match Bundle::<f64>::from_bytes(repaired.as_bytes()) {
                Err(e) => prop_assert!(e.offset < bad.len(), "{}", e),
                Ok(b) => {
                    let m = b.mission();
                    let mut own = OwnedStorage::new(&m);
                    let mut state = State::default();
                    for (ev, mcdm) in traces(&model, 3, 6) {
                        let _ = m.step(&mut own.storage(), &mut state, &ev, &mcdm);
                    }
                }
            }
        }
    }
}

/// The generator reaches what the properties are about: fail-safe slices, the failure
/// rule, threshold rules, fallbacks and infeasible placements all occur.
#[test]
fn the_generated_missions_exercise_every_rule() {
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let (mut fail_safe, mut failure, mut threshold, mut fallback) = (0, 0, 0, 0);
    for _ in 0..64 {
        let k = knobs().new_tree(&mut runner).unwrap().current();
        let model = load(&k).expect("the generated spec validates");
        let mut engine = Engine::new(&model).unwrap();
        for (ev, mcdm) in traces(&model, 7, 24) {
            let s = engine.step_observed(&ev, &mcdm).unwrap();
            fail_safe += usize::from(s.fail_safe.is_some());
            failure += usize::from(matches!(s.choice.rule, Some(Rule::Failure(_))));
            threshold += usize::from(matches!(s.choice.rule, Some(Rule::Threshold(_))));
            fallback += usize::from(s.choice.fallback_from.is_some());
        }
    }
    assert!(
        fail_safe > 0 && failure > 0 && threshold > 0 && fallback > 0,
        "{fail_safe} {failure} {threshold} {fallback}"
    );
}

/// A bundle run with another spec's model for its reports is refused, not misreported.
#[test]
fn a_bundle_and_a_model_that_differ_are_refused() {
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let k = knobs().new_tree(&mut runner).unwrap().current();
    let model = load(&k).expect("the generated spec validates");
    let case_study =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap();
    let (other, _) = sortie::pipeline::load_model(&case_study).unwrap();
    let bytes = sortie::bundle::build(&other, None, [0; 32]).unwrap();
    let e = Engine::from_bundle(bytes.clone(), Some(&model)).err().expect("refused");
    assert_eq!(e, sortie::engine::EngineError::Mismatch);
    assert!(Engine::from_bundle(bytes, Some(&other)).is_ok());
}

/// A mission named in five scripts keeps its names in the bundle as UTF-8, byte for byte;
/// a name table whose bytes are not UTF-8 (a multi-byte character broken, the checksum
/// repaired) is refused at an offset inside the table.
#[test]
fn names_in_any_script_are_carried_as_validated_utf8() {
    use sortie::compiled::bundle::{Problem, Section};
    let src =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/examples/rescue_unicode.mission")).unwrap();
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let engine = Engine::new(&model).unwrap();
    let good = engine.bundle().to_vec();
    let bytes = AlignedBytes::new(&good);
    let bundle = Bundle::<f64>::from_bytes(bytes.as_bytes()).unwrap();
    let names = bundle.names();
    let all: Vec<&str> = (0..names.len()).map(|k| names.get(k)).collect();
    for v in &model.dbn.vars {
        assert!(all.contains(&v.name.as_str()), "`{}` in {all:?}", v.name);
        for s in &v.states {
            assert!(all.contains(&s.as_str()), "`{s}` in {all:?}");
        }
    }
    let (off, len) = bundle.section(Section::Names);
    let lead = (off..off + len).rev().find(|&i| good[i] >= 0xe0).expect("a three-byte character in the names");
    let mut bad = good.clone();
    bad[lead + 1] = b'A';
    let sum = checksum(&bad);
    bad[20..24].copy_from_slice(&sum.to_le_bytes());
    let repaired = AlignedBytes::new(&bad);
    let e = Bundle::<f64>::from_bytes(repaired.as_bytes()).unwrap_err();
    assert_eq!(e.problem, Problem::Names, "{e}");
    assert!((off..off + len).contains(&e.offset), "{e} outside {off}..{}", off + len);
}
