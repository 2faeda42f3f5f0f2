//! Differential tests of the decision procedures on small random specs: z3's verdict on
//! su_on_failure equals the exact procedure's, and the exact procedure equals brute force
//! (a grid over the belief simplex times every partial evidence); scenario_reachable
//! equals exhaustive exploration of every trace up to the horizon, replayed exactly.

use proptest::prelude::*;
use sortie::obligations::context::{Cx, Joint};
use sortie::obligations::explore::replay_exact;
use sortie::obligations::{Choice, Kind, Options, Status};
use sortie::pipeline::check_source_with;

/// A row of `n` probabilities in hundredths, each at least `min`, summing to exactly 1.
fn row(n: usize, min: u32) -> impl Strategy<Value = Vec<u32>> {
    prop::collection::vec(0u32..100, n).prop_map(move |w| {
        let total: u32 = w.iter().sum::<u32>().max(1);
        let free = 100 - min * n as u32;
        let mut r: Vec<u32> = w.iter().map(|x| min + x * free / total).collect();
        let short = 100 - r.iter().sum::<u32>();
        r[0] += short;
        r
    })
}

fn fmt_row(states: &[&str], r: &[u32]) -> String {
    states.iter().zip(r).map(|(s, p)| format!("{s} {}.{:02}", p / 100, p % 100)).collect::<Vec<_>>().join(" ")
}

/// A mission with a persistent health and world variable, a health alarm with a random
/// false-alarm rate, a world sensor, and three scenarios chosen from (health, world).
fn spec() -> impl Strategy<Value = String> {
    (row(2, 1), row(2, 1), row(2, 0), row(2, 1), prop::collection::vec(row(3, 0), 4), row(2, 1)).prop_map(
        |(alarm_ok, world_t, sensor_a, sensor_b, scen, alarm_failed)| {
            mission(&alarm_ok, &world_t, &sensor_a, &sensor_b, &scen, &alarm_failed)
        },
    )
}

/// The mission of `spec()` from its rows (hundredths).
fn mission(
    alarm_ok: &[u32],
    world_t: &[u32],
    sensor_a: &[u32],
    sensor_b: &[u32],
    scen: &[Vec<u32>],
    alarm_failed: &[u32],
) -> String {
    {
        {
            let s = ["S0", "S1", "Su"];
            format!(
                "mission r {{\n  slice 1 s\n  horizon 2\n}}\n\nplatform p {{\n  lut 100\n  ff 100\n  dsp 10\n  bram18 10\n  cpu_cores 1\n  clock 100 MHz\n  deadline 100 ms\n}}\n\nsignal hm \"HM\"\n\ntask t {{\n  sw {{\n    latency 1 ms\n  }}\n}}\n\nscenario S0 \"a\" {{\n  run t\n  priority 3\n}}\n\nscenario S1 \"b\" {{\n  run t\n  priority 2\n}}\n\nscenario Su \"land\" {{\n  run t\n  priority 1\n  emergency\n}}\n\nnetwork {{\n  chance health {{ok, failed}}\n  chance world {{a, b}}\n  sensor alarm {{off, on}} reads hm\n  sensor seen {{no, yes}} reads hm\n  decision scenario {{S0, S1, Su}}\n\n  initial health {{ ok 0.9 failed 0.1 }}\n  health | health[t-1] {{\n    ok: ok 0.9 failed 0.1\n    failed: {{failed 1}}\n  }}\n  initial world {{ a 0.5 b 0.5 }}\n  world | world[t-1] {{\n    a: {}\n    b: {}\n  }}\n  alarm | health {{\n    ok: {}\n    failed: {}\n  }}\n  seen | world {{\n    a: {}\n    b: {}\n  }}\n  scenario | health, world {{\n    ok, a: {}\n    ok, b: {}\n    failed, a: {}\n    failed, b: {}\n  }}\n\n  failure alarm = on\n}}\n",
                fmt_row(&["a", "b"], world_t),
                fmt_row(&["a", "b"], &[world_t[1], world_t[0]]),
                fmt_row(&["off", "on"], alarm_ok),
                fmt_row(&["off", "on"], alarm_failed),
                fmt_row(&["no", "yes"], sensor_a),
                fmt_row(&["no", "yes"], sensor_b),
                fmt_row(&s, &scen[0]),
                fmt_row(&s, &scen[1]),
                fmt_row(&s, &scen[2]),
                fmt_row(&s, &scen[3]),
            )
        }
    }
}

fn status(src: &str, backend: Choice, kind: Kind) -> Vec<(String, Status)> {
    let opts = Options { backend, robustness: false, ..Options::default() };
    let c = check_source_with(src, &opts);
    assert!(!c.has_errors(), "{:?}\n{src}", c.diagnostics);
    c.report.unwrap().obligations.iter().filter(|o| o.kind == kind).map(|o| (o.id.clone(), o.status)).collect()
}

/// Brute force: does some belief on a grid over the simplex of the four interface states,
/// with some partial evidence observing the alarm, decide anything but Su?
fn brute_force_counterexample(cx: &Cx<'_>) -> bool {
    let alarm = cx.net.var_index("alarm").unwrap();
    let seen = cx.net.var_index("seen").unwrap();
    let mut evidence = Vec::new();
    for s in [None, Some(0), Some(1)] {
        let mut ev = vec![None; cx.net.vars.len()];
        ev[alarm] = Some(1);
        ev[seen] = s;
        evidence.push(ev);
    }
    let decide = |j: &Joint<f64>| {
        if j.total <= 0.0 {
            return None;
        }
        let post = j.posterior();
        let mut ranking = [0u16; 3];
        sortie::compiled::decide::network_decision(&post, &cx.priority, &[][..] as &[(u16, f64)], &mut ranking)
            .map(|d| d.0)
    };
    let k = 6u32;
    let mut beliefs: Vec<Option<Vec<f64>>> = vec![None];
    for a in 0..=k {
        for b in 0..=k - a {
            for c in 0..=k - a - b {
                let d = k - a - b - c;
                beliefs.push(Some([a, b, c, d].iter().map(|&x| x as f64 / k as f64).collect()));
            }
        }
    }
    beliefs.iter().any(|b| {
        evidence.iter().any(|ev| {
            let (plan, params) = match b {
                None => (&cx.initial.plan, &cx.initial.f),
                Some(_) => (&cx.transition.plan, &cx.transition.f),
            };
            let j = cx.joint_num(plan, params, ev, b.as_deref().unwrap_or(&[]));
            decide(&j).is_some_and(|d| d != cx.emergency)
        })
    })
}

/// Both verdicts occur: a rare false alarm with a failed health landing for sure is
/// proved; a frequent false alarm is refuted; and the three procedures agree on each.
#[test]
fn the_differential_test_sees_both_verdicts() {
    let su = vec![0, 0, 100];
    let fly = vec![90, 5, 5];
    let proved = mission(
        &[99, 1],
        &[80, 20],
        &[90, 10],
        &[20, 80],
        &[fly.clone(), fly.clone(), su.clone(), su.clone()],
        &[2, 98],
    );
    let refuted = mission(&[60, 40], &[80, 20], &[90, 10], &[20, 80], &[fly.clone(), fly, su.clone(), su], &[2, 98]);
    for (src, holds) in [(proved, true), (refuted, false)] {
        let exact = status(&src, Choice::Exact, Kind::SuOnFailure);
        assert_eq!(exact, status(&src, Choice::Z3, Kind::SuOnFailure));
        assert_eq!(exact[0].1 == Status::Proved, holds, "{src}");
        let (model, _) = sortie::pipeline::load_model(&src).unwrap();
        assert_eq!(!brute_force_counterexample(&Cx::new(&model).unwrap()), holds);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn z3_exact_and_brute_force_agree_on_su_on_failure(src in spec()) {
        let exact = status(&src, Choice::Exact, Kind::SuOnFailure);
        let z3 = status(&src, Choice::Z3, Kind::SuOnFailure);
        prop_assert_eq!(&exact, &z3, "{}", src);
        let (model, _) = sortie::pipeline::load_model(&src).unwrap();
        let cx = Cx::new(&model).unwrap();
        prop_assert_eq!(cx.support.len(), 4, "every interface state is reachable");
        let holds = exact[0].1 == Status::Proved;
        prop_assert_eq!(holds, !brute_force_counterexample(&cx), "{}", src);
    }

    #[test]
    fn scenario_reachable_equals_exhaustive_traces(src in spec()) {
        let (model, _) = sortie::pipeline::load_model(&src).unwrap();
        let cx = Cx::new(&model).unwrap();
        let alarm = cx.net.var_index("alarm").unwrap();
        let seen = cx.net.var_index("seen").unwrap();
        let mut alphabet = Vec::new();
        for a in [None, Some(0), Some(1)] {
            for s in [None, Some(0u16), Some(1)] {
                let mut ev = vec![None; cx.net.vars.len()];
                ev[alarm] = a;
                ev[seen] = s;
                alphabet.push(ev);
            }
        }
        let mut decided = [false; 3];
        for e0 in &alphabet {
            if let Some(d) = replay_exact(&cx, std::slice::from_ref(e0), true) {
                decided[d as usize] = true;
            }
            for e1 in &alphabet {
                if let Some(d) = replay_exact(&cx, &[e0.clone(), e1.clone()], true) {
                    decided[d as usize] = true;
                }
            }
        }
        let got = status(&src, Choice::Auto, Kind::ScenarioReachable);
        for (s, name) in ["S0", "S1", "Su"].iter().enumerate() {
            let st = got.iter().find(|(id, _)| id.ends_with(name)).unwrap().1;
            prop_assert_eq!(st == Status::Proved, decided[s], "{}: {:?}\n{}", name, st, src);
            prop_assert!(st != Status::Unknown);
        }
    }
}
