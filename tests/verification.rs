//! The decision obligations: the case study proves them; each refuted kind refutes with a
//! counterexample; the false-alarm witness replays through `sortie run`; the runtime
//! failure rule decides Su where the network would not; z3's SMT-LIB files re-solve with
//! the `z3` binary; JUnit output is well-formed XML with one testcase per obligation.

mod common;

use common::{scratch, sortie};
use serde_json::Value;
use sortie::obligations::{Backend, Choice, Kind, Options, Status};
use sortie::pipeline::check_source_with;

fn report(src: &str, opts: &Options) -> sortie::obligations::Report {
    let c = check_source_with(src, opts);
    assert!(!c.has_errors(), "{:?}", c.diagnostics);
    c.report.expect("a report")
}

fn read(path: &str) -> String {
    std::fs::read_to_string(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[test]
fn the_case_study_proves_every_decision_obligation_with_robustness() {
    let r = report(&read("spec/uav_case_study.mission"), &Options::default());
    let of = |k: Kind| r.obligations.iter().filter(move |o| o.kind == k);
    for k in [Kind::SuOnFailure, Kind::SuReachable, Kind::PlacementFits] {
        let o: Vec<_> = of(k).collect();
        assert_eq!(o.len(), 1, "{k:?}");
        assert_eq!(o[0].status, Status::Proved, "{}: {}", o[0].id, o[0].message);
    }
    let reach: Vec<_> = of(Kind::ScenarioReachable).collect();
    assert_eq!(reach.len(), 8);
    for o in &reach {
        assert_eq!(o.status, Status::Proved, "{}: {}", o.id, o.message);
        assert_eq!(o.discharge.witnesses.len(), 1, "{}", o.id);
        let eps = o.discharge.robustness.as_ref().expect("a robustness figure").epsilon;
        assert!(eps > 0.0 && eps <= 1.0, "{}: {eps}", o.id);
    }
    let su = of(Kind::SuOnFailure).next().unwrap();
    assert_eq!(su.discharge.backend, Some(Backend::Structural));
    let eps = su.discharge.robustness.as_ref().unwrap().epsilon;
    // The HM raises no false alarm and a failure is 1 in 1000 per slice: a perturbation of
    // the zeros by 1e-3 would let "ok and alarm" outweigh "failed and alarm".
    assert!(eps > 1e-7 && eps < 1e-3, "{eps}");
}

#[test]
fn every_witness_of_the_case_study_replays_to_its_scenario() {
    let dir = std::env::temp_dir().join(format!("sortie-witness-{}", std::process::id()));
    let o = sortie(&["check", "spec/uav_case_study.mission", "--quiet", "--witness", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    for s in ["S0", "S1", "S2", "S3", "S4", "S5", "S6", "Su"] {
        let trace = dir.join(format!("scenario_reachable.{s}.csv"));
        let o = sortie(&["run", "spec/uav_case_study.mission", "--trace", trace.to_str().unwrap(), "--format", "json"]);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        let last = v["steps"].as_array().unwrap().last().unwrap().clone();
        // The witness is for the decision before placement fallback (none happens here).
        assert_eq!(last["decision"], s, "{}", trace.display());
    }
}

#[test]
fn each_new_refuted_spec_refutes_its_obligation_with_a_counterexample() {
    for (file, kind) in [
        ("false_alarm", "su_on_failure"),
        ("dead_scenario", "scenario_reachable"),
        ("deadline_too_short", "placement_fits"),
        ("resource_overrun", "placement_fits"),
        ("unplaceable_emergency", "placement_fits"),
    ] {
        let path = format!("spec/refuted/{file}.mission");
        let o = sortie(&["check", &path, "--format", "json"]);
        assert_eq!(o.status.code(), Some(1), "{path}");
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        let refuted: Vec<&Value> =
            v["obligations"].as_array().unwrap().iter().filter(|o| o["status"] == "refuted").collect();
        assert_eq!(refuted.len(), 1, "{path}: {refuted:?}");
        assert_eq!(refuted[0]["kind"], kind, "{path}");
        assert!(refuted[0]["counterexample"].is_object(), "{path}");
        assert!(refuted[0]["engine"].is_string(), "{path}");
    }
}

#[test]
fn the_overrun_counterexample_names_the_resource_and_the_amount() {
    let o = sortie(&["check", "spec/refuted/resource_overrun.mission", "--format", "json"]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let fits = v["obligations"].as_array().unwrap().iter().find(|o| o["kind"] == "placement_fits").unwrap().clone();
    let alt = &fits["counterexample"]["alternatives"][0];
    assert_eq!(alt["placement"], "motion_detection=hw");
    // 60,000 LUTs on a 53,200-LUT device: 6,800 too many.
    assert_eq!(
        alt["reasons"][0],
        serde_json::json!({"resource": "LUT", "used": "60000", "capacity": 53200, "overrun": "6800"})
    );
}

#[test]
fn the_false_alarm_witness_replays_and_the_failure_rule_decides_su_where_the_network_would_not() {
    let dir = std::env::temp_dir().join(format!("sortie-false-alarm-{}", std::process::id()));
    let o = sortie(&["check", "spec/refuted/false_alarm.mission", "--witness", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let trace = dir.join("su_on_failure.dbn.csv");
    let text = std::fs::read_to_string(&trace).unwrap();
    assert!(text.lines().last().unwrap().ends_with(",on") || text.lines().last().unwrap().ends_with("on"), "{text}");
    // Refused without the flag: the spec does not check clean.
    let o = sortie(&["run", "spec/refuted/false_alarm.mission", "--trace", trace.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = sortie(&[
        "run",
        "spec/refuted/false_alarm.mission",
        "--trace",
        trace.to_str().unwrap(),
        "--format",
        "json",
        "--allow-refuted",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let last = v["steps"].as_array().unwrap().last().unwrap().clone();
    // The network alone (ranking head) flies on; the failure rule lands.
    assert_eq!(last["argmax"], "S0");
    assert!(last["posterior"]["S0"].as_f64().unwrap() > last["posterior"]["Su"].as_f64().unwrap());
    assert_eq!(last["decision"], "Su");
    assert_eq!(last["rule"], "failure hm_alarm=on");
}

#[test]
fn the_failure_rule_through_the_library_api() {
    let (model, _) = sortie::pipeline::load_model(&read("spec/refuted/false_alarm.mission")).unwrap();
    let mut engine = sortie::engine::Engine::new(&model).unwrap();
    let alarm = model.dbn.var_index("hm_alarm").unwrap();
    let mut ev = vec![None; model.dbn.vars.len()];
    ev[alarm] = Some(1);
    let step = engine.step(&ev).unwrap();
    let su = model.dbn.vars[model.dbn.decision().unwrap()].states.iter().position(|s| s == "Su").unwrap() as u16;
    assert_ne!(step.argmax, Some(su));
    assert_eq!(step.decision(), Some(su));
    assert_eq!(step.choice.rule, Some(sortie::decide::Rule::Failure(0)));
}

fn z3_binary() -> std::path::PathBuf {
    let found =
        std::env::var_os("PATH").and_then(|p| std::env::split_paths(&p).map(|d| d.join("z3")).find(|p| p.is_file()));
    found.expect("the z3 binary is missing: scripts/test.sh installs it (apt-get install z3)")
}

#[test]
fn emitted_smt_files_re_solve_with_the_z3_binary_to_the_same_verdicts() {
    let z3 = z3_binary();
    let minimal = read("spec/examples/minimal.mission");
    // A proved spec (unsat queries) with a threshold rule (partial evidence, rule cases).
    let ruled = scratch(
        "ruled.mission",
        &minimal.replace("  failure hm_alarm = on\n", "  failure hm_alarm = on\n  threshold Su >= 0.5\n"),
    );
    let specs = ["spec/refuted/false_alarm.mission", "spec/examples/minimal.mission", ruled.to_str().unwrap()];
    for (n, spec) in specs.into_iter().enumerate() {
        let dir = std::env::temp_dir().join(format!("sortie-smt-{}-{n}", std::process::id()));
        let o = sortie(&["check", spec, "--engine", "z3", "--quiet", "--emit-smt", dir.to_str().unwrap()]);
        assert!(o.status.code().is_some_and(|c| c <= 1), "{}", String::from_utf8_lossy(&o.stderr));
        let files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
        assert!(!files.is_empty(), "{spec}: no queries emitted");
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            let expected = text.lines().find_map(|l| l.strip_prefix("; expected: ")).expect("an expected answer");
            assert!(text.contains("(check-sat)"), "{}", f.display());
            let out = std::process::Command::new(&z3).arg(&f).output().unwrap();
            let answer = String::from_utf8_lossy(&out.stdout);
            assert_eq!(answer.trim(), expected, "{}", f.display());
        }
    }
}

#[test]
fn junit_output_is_well_formed_with_one_testcase_per_obligation() {
    for (spec, code) in [("spec/uav_case_study.mission", 0), ("spec/refuted/false_alarm.mission", 1)] {
        let o = sortie(&["check", spec, "--format", "junit"]);
        assert_eq!(o.status.code(), Some(code));
        let xml = String::from_utf8(o.stdout).unwrap();
        let doc = roxmltree::Document::parse(&xml).unwrap_or_else(|e| panic!("{spec}: {e}\n{xml}"));
        let json: Value = serde_json::from_slice(&sortie(&["check", spec, "--format", "json"]).stdout).unwrap();
        let obligations = json["obligations"].as_array().unwrap();
        let cases: Vec<_> = doc.descendants().filter(|n| n.has_tag_name("testcase")).collect();
        assert_eq!(cases.len(), obligations.len(), "{spec}");
        let failures = cases.iter().filter(|c| c.children().any(|n| n.has_tag_name("failure"))).count();
        // Refuted claims fail, and so do unknown safety claims (a CI gate must not pass them).
        let safety =
            |o: &&Value| ["su_on_failure", "su_reachable", "placement_fits"].contains(&o["kind"].as_str().unwrap());
        let refuted =
            obligations.iter().filter(|o| o["status"] == "refuted" || (o["status"] == "unknown" && safety(o))).count();
        assert_eq!(failures, refuted, "{spec}");
        let suite = doc.descendants().find(|n| n.has_tag_name("testsuite")).unwrap();
        assert_eq!(suite.attribute("failures"), Some(refuted.to_string().as_str()));
    }
}

#[test]
fn the_exact_schedule_accepts_what_lpt_rejects_and_says_so() {
    // Five SW tasks of 5, 4, 3, 3, 3 ms on two cores: LPT needs 10 ms, the optimum 9 ms.
    let mut src = read("spec/examples/minimal.mission")
        .replace("deadline 1000 ms", "deadline 9 ms")
        .replace("latency 10 ms", "latency 1 ms");
    let tasks: String = [("a", 5), ("b", 4), ("c", 3), ("d", 3), ("e", 3)]
        .iter()
        .map(|(n, l)| format!("task {n} {{\n  sw {{\n    latency {l} ms\n  }}\n}}\n\n"))
        .collect();
    src = src.replace("task emergency_landing {", &format!("{tasks}task emergency_landing {{"));
    src = src.replace("  run motion_detection(front)\n  priority 2", "  run a, b, c, d, e\n  priority 2");
    let r = report(&src, &Options { backend: Choice::Auto, robustness: false, ..Options::default() });
    let fits = r.obligations.iter().find(|o| o.kind == Kind::PlacementFits).unwrap();
    assert_eq!(fits.status, Status::Proved, "{}", fits.message);
    assert!(fits.message.contains("the exact SW schedule fits where LPT does not"), "{}", fits.message);
}

/// fixed_point_sound: the case study's Q1.30 datapath needs 33-bit words (values at most 1,
/// adjoints at most 6.8, `tests/fixed_point.rs`), and no product or sum wraps in them (exact:
/// each is monotone in its operands; the unit tests check that against z3's bit-vectors);
/// every golden vector is proved at Q1.30 (some have P(e) near 1e-8).
#[test]
fn the_case_study_fixed_point_core_is_proved_not_to_overflow() {
    let r = report(&read("spec/uav_case_study.mission"), &Options { robustness: false, ..Options::default() });
    let o: Vec<_> = r.obligations.iter().filter(|o| o.kind == Kind::FixedPointSound).collect();
    assert_eq!(o.len(), 1);
    assert_eq!(
        (o[0].id.as_str(), o[0].status),
        ("fixed_point_sound:decision_core", Status::Proved),
        "{}",
        o[0].message
    );
    assert_eq!(o[0].discharge.backend, Some(Backend::Exact));
    assert!(o[0].message.contains("33-bit words"), "{}", o[0].message);
    assert!(o[0].message.contains("proved equal to the exact one from Q1.30"), "{}", o[0].message);
}

/// `check --core-report`: the synthesis figures replace the spec's reservation, the
/// placement line names them, and they are really used: a core too big for the device
/// refutes placement_fits. A malformed report is exit 2 with its line.
#[test]
fn check_reserves_the_synthesised_core_when_given_its_report() {
    let placement = |args: &[&str]| -> (i32, String) {
        let mut all = vec!["check", "spec/uav_case_study.mission", "--format", "json", "--no-robustness"];
        all.extend(args);
        let out = sortie(&all);
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let o = v["obligations"].as_array().unwrap().iter().find(|o| o["id"] == "placement_fits:mission").unwrap();
        (out.status.code().unwrap(), format!("{} {}", o["status"], o["message"]))
    };
    let (code, line) = placement(&[]);
    assert_eq!(code, 0);
    assert!(line.contains("the spec's `decision_core` figures"), "{line}");
    let (code, line) = placement(&["--core-report", "fpga/uav_case_study/synth_report.txt"]);
    assert_eq!(code, 0, "{line}");
    assert!(line.contains("the synthesis report fpga/uav_case_study/synth_report.txt"), "{line}");
    let huge = scratch("huge_core.txt", "lut 60000\nff 10\ndsp 1\nbram18 1\ncycles 100\n");
    let (code, line) = placement(&["--core-report", huge.to_str().unwrap()]);
    assert_eq!(code, 1, "{line}");
    assert!(line.starts_with("\"refuted\"") && line.contains("LUT 60000 exceeds the device's 53200"), "{line}");
    let slow = scratch("slow_core.txt", "lut 1\nff 1\ndsp 1\nbram18 1\ncycles 18446744073709551615\n");
    let (code, line) = placement(&["--core-report", slow.to_str().unwrap()]);
    assert_eq!(code, 1, "a core that never finishes misses the deadline: {line}");
    assert!(line.contains("deadline"), "{line}");
    let bad = scratch("bad_core.txt", "lut 1\nff many\n");
    let out = sortie(&["check", "spec/uav_case_study.mission", "--core-report", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 2: expected `key value`"), "{out:?}");
}
