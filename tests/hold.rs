//! Decisions over time: hysteresis and dwell hold the flown scenario against a chattering
//! posterior, and never hold back the emergency. Through `sortie run` on the case study, the
//! core's hold function against a restatement of LANGUAGE.md's rule, and `check`.

mod common;

use common::{scratch, sortie};
use proptest::prelude::*;
use serde_json::Value;
use sortie::compiled::decide::{Held, Holds};

const CASE_STUDY: &str = "spec/uav_case_study.mission";
const HEADER: &str =
    "t,front_motion,obstacle_region,ground_motion,target_match,track_ok,far_object,hm_alarm,front_camera";

/// The case study with `line` added after `anchor` (the first line that starts with it).
fn case_study_with(name: &str, anchor: &str, line: &str) -> String {
    let src = std::fs::read_to_string(CASE_STUDY).unwrap();
    let at = src.find(anchor).unwrap_or_else(|| panic!("no `{anchor}` in the case study"));
    let end = at + src[at..].find('\n').unwrap() + 1;
    let text = format!("{}{line}\n{}", &src[..end], &src[end..]);
    scratch(name, &text).to_str().unwrap().to_string()
}

/// An obstacle that both front detectors see every other slice; `alarm_at` raises the HM alarm.
fn chatter_trace(name: &str, slices: u64, alarm_at: Option<u64>) -> String {
    let mut csv = format!("{HEADER}\n");
    for t in 0..slices {
        let seen = if t % 2 == 1 { "yes" } else { "no" };
        let alarm = if Some(t) == alarm_at { "on" } else { "off" };
        csv.push_str(&format!("{t},{seen},{seen},no,no,no,no,{alarm},ok\n"));
    }
    scratch(name, &csv).to_str().unwrap().to_string()
}

fn steps(spec: &str, trace: &str) -> Vec<Value> {
    let o = sortie(&["run", spec, "--trace", trace, "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    v["steps"].as_array().unwrap().clone()
}

fn decisions(steps: &[Value]) -> Vec<String> {
    steps.iter().map(|s| s["decision"].as_str().unwrap().to_string()).collect()
}

fn switches(d: &[String]) -> usize {
    d.windows(2).filter(|w| w[0] != w[1]).count()
}

#[test]
fn the_case_study_chatters_without_a_hold_and_stays_with_a_dwell() {
    let trace = chatter_trace("chatter.csv", 12, None);
    let plain = decisions(&steps(CASE_STUDY, &trace));
    assert!(switches(&plain) >= (plain.len() - 1) / 2, "no chatter to hold: {plain:?}");
    // Going back to nominal flight takes two slices in a row.
    let spec = case_study_with("s0_dwell.mission", "  priority 8", "  dwell 2");
    let held = steps(&spec, &trace);
    let d = decisions(&held);
    assert!(switches(&d) <= 1, "{d:?}");
    assert_eq!(d[0], plain[0]);
    assert!(d[1..].iter().all(|s| s == "S1"), "{d:?}");
    // Each slice where S0 was the argmax, it waited with one slice of its two.
    for s in held.iter().filter(|s| s["argmax"] == "S0" && s["t"] != 0) {
        let w = &s["waiting"];
        assert_eq!((w["scenario"].as_str(), w["held"].as_str()), (Some("S0"), Some("S1")), "{s}");
        assert_eq!((w["streak"].as_u64(), w["dwell"].as_u64()), (Some(1), Some(2)), "{s}");
    }
}

/// The text and `--explain` forms LANGUAGE.md quotes, on the shipped example and trace.
#[test]
fn run_and_explain_say_which_scenario_waits_and_why() {
    let args = ["run", "spec/examples/hysteresis.mission", "--trace", "spec/traces/flicker.csv"];
    let text = String::from_utf8(sortie(&args).stdout).unwrap();
    let t4 = text.lines().find(|l| l.starts_with("t=4 ")).unwrap();
    assert!(t4.contains("held: S0 waits behind S1 (lead 0.2839, needs 0.2, 1 of 3 slices)"), "{t4}");
    let explain = String::from_utf8(sortie(&[&args[..], &["--explain"]].concat()).stdout).unwrap();
    assert!(explain.contains("t=4  decision S1 (held)"), "{explain}");
}

#[test]
fn a_failure_at_the_middle_slice_decides_su_at_that_slice_whatever_waits() {
    for (name, anchor, line) in [
        ("s0_dwell_fail.mission", "  priority 8", "  dwell 2"),
        ("all_dwell_fail.mission", "  failure hm_alarm = on", "  dwell 3"),
        ("margin_fail.mission", "  failure hm_alarm = on", "  hysteresis 0.9"),
    ] {
        let spec = case_study_with(name, anchor, line);
        let trace = chatter_trace(&format!("{name}.csv"), 12, Some(6));
        let all = steps(&spec, &trace);
        let d = decisions(&all);
        assert_eq!(d[6], "Su", "{line}: {d:?}");
        assert_eq!(all[6]["rule"], "failure hm_alarm=on", "{line}");
        assert!(all[6].get("waiting").is_none(), "{line}: {}", all[6]);
    }
}

/// LANGUAGE.md's rule, restated over a whole sequence: a challenger replaces the held
/// scenario at slice t when in each of the slices t - dwell + 1 ..= t it was proposed and led
/// the held one by its margin; the emergency, a bypassing proposal and slice 0 pass at once.
fn documented(margin: &[f64], dwell: &[u32], proposals: &[(u16, bool, Vec<f64>)], emergency: u16) -> Vec<u16> {
    let mut flown: Vec<u16> = Vec::new();
    for t in 0..proposals.len() {
        let (p, bypass, _) = &proposals[t];
        let Some(&held) = flown.last() else {
            flown.push(*p);
            continue;
        };
        let need = dwell[*p as usize].max(1) as usize;
        let qualifies = |k: usize| {
            let (q, bypass_k, post) = &proposals[k];
            let lead = margin[*p as usize] <= 0.0 || post[*q as usize] >= post[held as usize] + margin[*p as usize];
            q == p && !bypass_k && lead && flown.get(k - 1).is_none_or(|&h| h == held) && k >= 1
        };
        let free = *bypass || *p == held || *p == emergency || (margin[*p as usize] <= 0.0 && need <= 1);
        let waited =
            t + 1 >= need && (t + 1 - need..=t).all(|k| k >= 1 && qualifies(k) && (k == t || flown[k] == held));
        flown.push(if free || waited { *p } else { held });
    }
    flown
}

fn posterior(n: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(0u32..100, n).prop_map(|w| {
        let total = w.iter().sum::<u32>().max(1) as f64;
        w.iter().map(|&x| f64::from(x) / total).collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn the_core_holds_as_the_language_reference_says(
        margin in proptest::collection::vec(prop_oneof![Just(0.0), 0.0f64..0.5], 4),
        dwell in proptest::collection::vec(0u32..4, 4),
        seq in proptest::collection::vec((0u16..4, proptest::bool::weighted(0.1), posterior(4)), 1..30),
    ) {
        let emergency = 3;
        let holds = Holds { margin: &margin, dwell: &dwell };
        let mut held = Held::default();
        let core: Vec<u16> = seq
            .iter()
            .map(|(p, bypass, post)| holds.apply(&mut held, Some(*p), *bypass, Some(emergency), post).0.unwrap())
            .collect();
        prop_assert_eq!(core, documented(&margin, &dwell, &seq, emergency));
    }

    #[test]
    fn the_emergency_is_never_held(
        margin in proptest::collection::vec(0.0f64..1.0, 4),
        dwell in proptest::collection::vec(0u32..10_000, 4),
        scenario in proptest::option::of(0u16..4),
        challenger in proptest::option::of(0u16..4),
        streak in 0u32..10,
        post in posterior(4),
    ) {
        let holds = Holds { margin: &margin, dwell: &dwell };
        let mut held = Held { scenario, challenger, streak };
        let (decided, waiting) = holds.apply(&mut held, Some(2), false, Some(2), &post);
        prop_assert_eq!((decided, waiting), (Some(2), None));
        prop_assert_eq!(held, Held { scenario: Some(2), challenger: None, streak: 0 });
    }
}

#[test]
fn a_dwell_never_delays_su_on_random_flights_of_the_example() {
    let spec = "spec/examples/hysteresis.mission";
    let mut g = common::random::Gen(34);
    for flight in 0..20 {
        let failure_at = g.below(10);
        let mut csv = String::from("t,target_seen,obstacle_seen,hm_alarm\n");
        for t in 0..10 {
            let pick = |g: &mut common::random::Gen| ["", "no", "yes"][g.below(3) as usize];
            let (a, b) = (pick(&mut g), pick(&mut g));
            let alarm = if t == failure_at { "on" } else { "off" };
            csv.push_str(&format!("{t},{a},{b},{alarm}\n"));
        }
        let trace = scratch(&format!("hold_flight_{flight}.csv"), &csv);
        let d = decisions(&steps(spec, trace.to_str().unwrap()));
        assert_eq!(d[failure_at as usize], "Su", "flight {flight}: {csv}\n{d:?}");
    }
}

#[test]
fn su_on_failure_is_proved_with_dwell_and_a_waiting_emergency_is_refused() {
    let spec = case_study_with("dwell_check.mission", "  failure hm_alarm = on", "  dwell 3");
    let o = sortie(&["check", &spec, "--format", "json"]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let su = v["obligations"].as_array().unwrap().iter().find(|o| o["kind"] == "su_on_failure").unwrap().clone();
    assert_eq!(su["status"], "proved", "{su}");
    assert!(su["message"].as_str().unwrap().ends_with("hysteresis and dwell never hold it back"), "{su}");
    let o = sortie(&["check", "spec/err/emergency_waits.mission"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("error[E0172]"), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_dwell_that_keeps_a_scenario_from_being_flown_refutes_its_reachability() {
    let path = "spec/refuted/dwell_never_flown.mission";
    let o = sortie(&["check", path, "--format", "json"]);
    assert_eq!(o.status.code(), Some(1));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let refuted: Vec<&Value> =
        v["obligations"].as_array().unwrap().iter().filter(|o| o["status"] != "proved").collect();
    assert_eq!(refuted.len(), 1, "{refuted:?}");
    assert_eq!(refuted[0]["id"], "scenario_reachable:S1");
    assert_eq!(refuted[0]["status"], "refuted");
    // Without the dwell, the same network flies S1.
    let src = std::fs::read_to_string(path).unwrap().replace("  dwell 2\n", "");
    let plain = scratch("dwell_never_flown_plain.mission", &src);
    assert_eq!(sortie(&["check", plain.to_str().unwrap(), "--quiet"]).status.code(), Some(0));
}

#[test]
fn every_witness_of_the_example_replays_through_run_to_its_scenario() {
    let spec = "spec/examples/hysteresis.mission";
    let dir = std::env::temp_dir().join(format!("sortie-hold-witness-{}", std::process::id()));
    let o = sortie(&["check", spec, "--quiet", "--witness", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    for s in ["S0", "S1", "Sa", "Su"] {
        let trace = dir.join(format!("scenario_reachable.{s}.csv"));
        let all = steps(spec, trace.to_str().unwrap());
        assert_eq!(all.last().unwrap()["decision"], s, "{}", trace.display());
    }
}

/// The bundle carries the hold rules: `run` from it holds the slices `run` from the spec does.
#[test]
fn the_bundle_holds_what_the_spec_holds() {
    let spec = "spec/examples/hysteresis.mission";
    let bin = std::env::temp_dir().join(format!("sortie-hold-{}.bin", std::process::id()));
    let o = sortie(&["build", spec, "-o", bin.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let run = |what: &str| {
        let o = sortie(&["run", what, "--trace", "spec/traces/flicker.csv", "--format", "csv"]);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let from_spec = run(spec);
    assert_eq!(run(bin.to_str().unwrap()), from_spec);
    assert!(from_spec.lines().filter(|l| l.ends_with(",S0")).count() >= 3, "{from_spec}");
}

/// A bundle whose hold tables are forged (a margin above 1 or NaN, an `immediate` flag that
/// is not 0 or 1), with a recomputed checksum, is refused at the forged word's offset.
#[test]
fn forged_hold_tables_are_refused_at_their_offset() {
    use sortie::compiled::bundle::{Bundle, Problem, Section};
    let src = std::fs::read_to_string("spec/examples/hysteresis.mission").unwrap();
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let good = sortie::bundle::build(&model, None, [0; 32]).unwrap().as_bytes().to_vec();
    let at = |s: Section| {
        Bundle::<f64>::from_bytes(sortie::bundle::AlignedBytes::new(&good).as_bytes()).unwrap().section(s).0
    };
    for (s, bytes, problem) in [
        (Section::HoldMargin, 2.0f64.to_le_bytes().to_vec(), Problem::Number(Section::HoldMargin)),
        (Section::HoldMargin, f64::NAN.to_le_bytes().to_vec(), Problem::Number(Section::HoldMargin)),
        (Section::ThresholdImmediate, 2u32.to_le_bytes().to_vec(), Problem::Index(Section::ThresholdImmediate)),
    ] {
        let off = at(s);
        let e = common::forged_bundle_error(&good, off, &bytes);
        assert_eq!((e.offset, e.problem), (off, problem), "{s:?}: {e}");
    }
}

/// `spec/examples/reconfiguration.mission` with `lines` added before its failure rule.
fn reconfiguration_with(name: &str, lines: &str) -> String {
    let src = std::fs::read_to_string("spec/examples/reconfiguration.mission").unwrap();
    let text = src.replacen("  failure hm_alarm = on", &format!("{lines}\n  failure hm_alarm = on"), 1);
    assert_ne!(text, src);
    scratch(name, &text).to_str().unwrap().to_string()
}

fn switches_bounded(spec: &str, witness: Option<&str>) -> Value {
    let mut args = vec!["check", spec, "--format", "json"];
    if let Some(dir) = witness {
        args.extend(["--witness", dir]);
    }
    let o = sortie(&args);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    v["obligations"].as_array().unwrap().iter().find(|o| o["id"] == "switches_bounded:dbn").unwrap().clone()
}

/// Most switches in any `window` consecutive slices of `d`.
fn most_in_window(d: &[String], window: usize) -> usize {
    let flags: Vec<bool> = d.windows(2).map(|w| w[0] != w[1]).collect();
    flags.windows((window - 1).min(flags.len()).max(1)).map(|w| w.iter().filter(|&&s| s).count()).max().unwrap_or(0)
}

/// A chattering bound the spec asks for is refuted with a trace that `sortie run` flies as
/// the refutation says: more than K switches in W slices.
#[test]
fn a_chattering_bound_is_refuted_with_a_trace_run_replays() {
    let spec = reconfiguration_with("chatter.mission", "  switches 2 in 10");
    let dir = std::env::temp_dir().join(format!("sortie-chatter-{}", std::process::id()));
    let o = switches_bounded(&spec, Some(dir.to_str().unwrap()));
    assert_eq!(o["status"], "refuted", "{o}");
    let trace = dir.join("switches_bounded.csv");
    let run = sortie(&["run", &spec, "--trace", trace.to_str().unwrap(), "--format", "json", "--allow-refuted"]);
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    let v: Value = serde_json::from_slice(&run.stdout).unwrap();
    let flown = decisions(v["steps"].as_array().unwrap());
    assert_eq!(serde_json::json!(flown), o["counterexample"]["flown"], "{o}");
    assert!(most_in_window(&flown, 10) > 2, "{flown:?}");
}

/// With `dwell 4` the dwells alone allow at most 4 switches in 10 slices (switch, the
/// emergency, then 4 slices before the next): proved structurally. The engine on a long
/// random trace never exceeds it, and asking for 3 is not proved.
#[test]
fn a_dwell_bounds_chattering_structurally() {
    let spec = reconfiguration_with("bounded.mission", "  switches 4 in 10\n  dwell 4");
    let o = switches_bounded(&spec, None);
    assert_eq!(o["status"], "proved", "{o}");
    assert!(o["message"].as_str().unwrap().contains("the dwells allow no more"), "{o}");
    let tight = reconfiguration_with("tight.mission", "  switches 3 in 10\n  dwell 4");
    assert_ne!(switches_bounded(&tight, None)["status"], "proved");
    let mut g = common::random::Gen(4);
    let mut csv = String::from("t,target_seen,hm_alarm\n");
    // Runs of 1 to 6 equal detections: the dwell lets the long ones through.
    let (mut t, mut seen) = (0, "yes");
    while t < 400 {
        seen = if seen == "yes" { "no" } else { "yes" };
        for _ in 0..1 + g.below(6) {
            let alarm = if t == 399 { "on" } else { "off" };
            csv.push_str(&format!("{t},{seen},{alarm}\n"));
            t += 1;
        }
    }
    let trace = scratch("bounded.csv", &csv);
    let flown = decisions(&steps(&spec, trace.to_str().unwrap()));
    assert!(switches(&flown) > 20, "the trace should switch: {flown:?}");
    assert!(most_in_window(&flown, 10) <= 4, "{flown:?}");
}

/// The dwells' structural bound against brute force over the core's hold function: every
/// proposal sequence (scenario 0 the emergency, 1 and 2 with a dwell, a warm-up before the
/// window) flies at most the bound's switches in the window, and some sequence flies that many.
#[test]
fn the_structural_chatter_bound_is_the_hold_functions_worst_case() {
    use sortie::obligations::chatter::max_switches;
    for dwell in 1..=3u32 {
        for window in 2..=6u32 {
            let margin = [0.0f64; 3];
            let dwells = [1, dwell, dwell];
            let holds = Holds { margin: &margin, dwell: &dwells };
            let len = (window + dwell + 1) as usize;
            let mut worst = 0;
            for code in 0..3usize.pow(len as u32) {
                let mut held = Held::default();
                let (mut c, mut flown) = (code, Vec::new());
                for _ in 0..len {
                    let p = (c % 3) as u16;
                    c /= 3;
                    flown.push(holds.apply(&mut held, Some(p), false, Some(0), &[1.0, 1.0, 1.0]).0.unwrap());
                }
                let tail = &flown[len - window as usize..];
                worst = worst.max(tail.windows(2).filter(|w| w[0] != w[1]).count() as u32);
            }
            assert_eq!(worst, max_switches(window, dwell, 1), "dwell {dwell}, window {window}");
        }
    }
}
