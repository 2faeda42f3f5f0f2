//! The decision function through `sortie run`: declared threshold rules, the fallback when
//! no placement of the chosen scenario is feasible, and its explanation.

mod common;

use approx::assert_abs_diff_eq;
use common::{scratch, sortie};
use serde_json::Value;

fn run_json(spec: &str, trace: &str) -> Vec<Value> {
    let o = sortie(&["run", spec, "--trace", trace, "--format", "json", "--allow-refuted"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    v["steps"].as_array().unwrap().clone()
}

fn quiet_trace() -> String {
    scratch("quiet.csv", "t,hm_alarm\n0,off\n1,off\n2,off\n").to_str().unwrap().to_string()
}

#[test]
fn no_feasible_placement_falls_back_to_the_declared_scenario_and_says_why() {
    let steps = run_json("spec/refuted/deadline_too_short.mission", &quiet_trace());
    for s in &steps {
        assert_eq!(s["argmax"], "S0", "the posterior still prefers S0: {}", s["posterior"]);
        assert_eq!(s["decision"], "Su");
        assert_eq!(s["fallback"]["from"], "S0");
        let reason = s["fallback"]["reason"].as_str().unwrap();
        assert!(reason.starts_with("no placement fits"), "{reason}");
        assert!(reason.contains("hw: latency 35 ms exceeds the 30 ms deadline"), "{reason}");
        assert!(reason.contains("sw: latency 78 ms exceeds the 30 ms deadline"), "{reason}");
        assert_eq!(s["placement"]["emergency_landing"], "sw");
    }
    let o = sortie(&[
        "run",
        "spec/refuted/deadline_too_short.mission",
        "--trace",
        &quiet_trace(),
        "--explain",
        "--allow-refuted",
    ]);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("decision Su (fallback)"), "{text}");
    assert!(text.contains("FALLBACK from S0: no placement fits"), "{text}");
}

#[test]
fn a_fallback_without_a_feasible_placement_is_reported_too() {
    let src = std::fs::read_to_string("spec/refuted/deadline_too_short.mission").unwrap();
    let src = src.replace("latency 10 ms", "latency 40 ms");
    let spec = scratch("nothing_fits.mission", &src);
    let steps = run_json(spec.to_str().unwrap(), &quiet_trace());
    let reason = steps[0]["fallback"]["reason"].as_str().unwrap();
    assert!(reason.contains("the fallback has none either"), "{reason}");
    assert_eq!(steps[0]["decision"], "Su");
    assert!(steps[0]["placement"].as_object().unwrap().is_empty());
}

#[test]
fn a_threshold_rule_overrides_the_argmax() {
    let src = std::fs::read_to_string("spec/examples/minimal.mission").unwrap();
    // P(Su | no alarm) is about 0.05 in the minimal mission: a 0.04 threshold fires, 0.5 does not.
    for (at, fires) in [("0.04", true), ("0.5", false)] {
        let with_rule =
            src.replace("  failure hm_alarm = on\n", &format!("  failure hm_alarm = on\n  threshold Su >= {at}\n"));
        let spec = scratch(&format!("threshold_{at}.mission"), &with_rule);
        let steps = run_json(spec.to_str().unwrap(), &quiet_trace());
        for s in &steps {
            assert_eq!(s["argmax"], "S0");
            let su = s["posterior"]["Su"].as_f64().unwrap();
            assert!(su > 0.04 && su < 0.5, "{su}");
            if fires {
                assert_eq!(s["decision"], "Su");
                assert_eq!(s["rule"], format!("threshold Su >= {at}"));
            } else {
                assert_eq!(s["decision"], "S0");
                assert!(s.get("rule").is_none());
            }
        }
    }
}

/// Placements within `TIE_EU` of each other are a tie: `--explain` and JSON say which
/// alternatives tied and that declared order broke it (golden), and a clear winner says nothing.
#[test]
fn tied_placements_are_reported_with_the_rule_that_broke_the_tie() {
    let spec = "spec/examples/tied_placements.mission";
    let trace = scratch("tied.csv", "t,hm_alarm\n0,off\n1,on\n");
    let trace = trace.to_str().unwrap();
    let steps = run_json(spec, trace);
    assert_eq!(steps[0]["placement"]["motion_detection"], "hw");
    assert_eq!(steps[0]["tie_with"], serde_json::json!(["motion_detection=sw"]), "{}", steps[0]);
    assert_eq!(steps[0]["tie_rule"], "generated order (HW first)");
    // Su has one eligible placement: nothing to tie with.
    assert!(steps[1].get("tie_with").is_none(), "{}", steps[1]);
    let o = sortie(&["run", spec, "--trace", trace, "--explain"]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8(o.stdout).unwrap();
    let block: String = text.lines().take_while(|l| !l.starts_with("t=1")).map(|l| format!("{l}\n")).collect();
    common::assert_fresh(
        std::path::Path::new("tests/golden"),
        &[("tied_placements.explain", &block)],
        "UPDATE_EXPECT=1 cargo test --test decisions",
    );
    // The case study's placements are clear winners.
    let case = run_json("spec/uav_case_study.mission", "spec/traces/case_study.csv");
    assert!(case.iter().all(|s| s.get("tie_with").is_none()));
}

/// A spec with three tasks and no placement written anywhere: the alternatives are every
/// assignment to the implementations each task has (2 x 2 x 1, region labeling has no HW),
/// and text, JSON and CSV name the placement by task.
#[test]
fn generated_placements_are_named_by_task_in_every_format() {
    let spec = "spec/examples/three_tasks.mission";
    let trace = scratch("three.csv", "t,hm_alarm\n0,off\n1,on\n");
    let trace = trace.to_str().unwrap();
    let steps = run_json(spec, trace);
    let names: Vec<&str> =
        steps[0]["alternatives"].as_array().unwrap().iter().map(|a| a["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "motion_detection=hw pose_estimation=hw region_labeling=sw",
            "motion_detection=hw pose_estimation=sw region_labeling=sw",
            "motion_detection=sw pose_estimation=hw region_labeling=sw",
            "motion_detection=sw pose_estimation=sw region_labeling=sw"
        ]
    );
    // Without an MCDM the first feasible alternative flies: both heavy tasks in fabric.
    let placed = serde_json::json!({"motion_detection": "hw", "pose_estimation": "hw", "region_labeling": "sw"});
    assert_eq!(steps[0]["placement"], placed);
    assert_eq!(steps[0]["alternatives"][0]["placement"], placed);
    assert_eq!(steps[1]["placement"], serde_json::json!({"emergency_landing": "sw"}));
    let text = sortie(&["run", spec, "--trace", trace]);
    let text = String::from_utf8(text.stdout).unwrap();
    let first = text.lines().next().unwrap();
    assert!(first.ends_with("| motion_detection=hw pose_estimation=hw region_labeling=sw"), "{first}");
    let csv = sortie(&["run", spec, "--trace", trace, "--format", "csv"]);
    let csv = String::from_utf8(csv.stdout).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    let col =
        |name: &str| rows[0].iter().position(|c| *c == name).unwrap_or_else(|| panic!("no {name} in {:?}", rows[0]));
    let cell = |t: usize, task: &str| rows[t + 1][col(&format!("place_{task}"))];
    assert_eq!(
        [
            cell(0, "motion_detection"),
            cell(0, "pose_estimation"),
            cell(0, "region_labeling"),
            cell(0, "emergency_landing")
        ],
        ["hw", "hw", "sw", ""]
    );
    assert_eq!([cell(1, "motion_detection"), cell(1, "emergency_landing")], ["", "sw"]);
}

/// Criteria derived from the task figures: moving motion detection's HW latency across the
/// computed point (speed-up 78 / x >= 1.5, so x <= 52 ms) changes the derived speed-up and
/// then the chosen placement, with no CPT edited.
#[test]
fn a_task_figure_moves_the_derived_criterion_and_past_its_cut_the_placement() {
    let src = std::fs::read_to_string("spec/examples/derived_criteria.mission").unwrap();
    let trace = scratch("derived.csv", "t,hm_alarm\n0,off\n");
    assert_eq!(src.matches("    latency 35 ms\n").count(), 1, "motion detection's HW latency");
    let place = |hw_ms: u32| {
        let spec = src.replace("    latency 35 ms\n", &format!("    latency {hw_ms} ms\n"));
        let path = scratch(&format!("derived_{hw_ms}.mission"), &spec);
        let steps = run_json(path.to_str().unwrap(), trace.to_str().unwrap());
        let hw = &steps[0]["alternatives"][0];
        assert_eq!(hw["name"], "motion_detection=hw");
        let speedup = hw["derived"]["speedup"]["value"].as_f64().unwrap();
        assert_abs_diff_eq!(speedup, 78.0 / f64::from(hw_ms), epsilon = 1e-12);
        (
            hw["derived"]["speedup"]["level"].as_str().unwrap().to_string(),
            steps[0]["placement"]["motion_detection"].as_str().unwrap().to_string(),
        )
    };
    assert_eq!(place(35), ("high".into(), "hw".into()));
    assert_eq!(place(52), ("high".into(), "hw".into()), "78 / 52 = 1.5 reaches the cut");
    assert_eq!(place(53), ("low".into(), "sw".into()), "78 / 53 < 1.5: the fabric is no longer worth it");
}

/// A derived subcriterion can be a parent: a criterion's CPT over it keeps the uncertainty
/// (the level is evidence, the criterion is drawn from its row). The expected utilities
/// are those of the rows, by hand.
#[test]
fn a_criterion_can_depend_on_a_derived_subcriterion_through_its_cpt() {
    let src = std::fs::read_to_string("spec/examples/derived_criteria.mission").unwrap();
    let old = "  criterion speedup {high, low} weight 0.6 utility {high 1 low 0} from speedup {high 1.5}\n";
    assert!(src.contains(old));
    let new = "  subcriterion fast {yes, no} from speedup {yes 1.5}\n  \
               criterion temporal {met, missed} weight 0.6 utility {met 1 missed 0}\n";
    let cpt = "\n  temporal | fast {\n    yes: met 0.9 missed 0.1\n    no: met 0.2 missed 0.8\n  }\n}\n";
    let spec = src.replace(old, new).trim_end().strip_suffix('}').unwrap().to_string() + cpt.trim_start_matches('\n');
    let path = scratch("derived_parent.mission", &spec);
    let trace = scratch("derived_parent.csv", "t,hm_alarm\n0,off\n");
    let steps = run_json(path.to_str().unwrap(), trace.to_str().unwrap());
    let alts = steps[0]["alternatives"].as_array().unwrap();
    // HW: fast = yes, so 0.6 * 0.9, and area high (utility 0); SW: 0.6 * 0.2 + 0.4 (area low).
    let eu = |k: usize| alts[k]["eu"].as_f64().unwrap();
    assert_abs_diff_eq!(eu(0), 0.6 * 0.9, epsilon = 1e-12);
    assert_abs_diff_eq!(eu(1), 0.6 * 0.2 + 0.4, epsilon = 1e-12);
    assert_eq!(alts[0]["derived"]["fast"]["level"], "yes");
    assert_eq!(steps[0]["placement"]["motion_detection"], "hw");
}

/// An MCDM with no `decision`: the placements are generated from the tasks and told apart
/// by criteria derived from their figures (speed-up at least 1.8 and area below 0.35 is
/// only pose estimation in fabric: 252 / 127 = 1.98, 87 of 280 BRAM18 = 0.31).
#[test]
fn an_mcdm_without_a_decision_scores_generated_placements_by_their_figures() {
    let trace = scratch("three_mcdm.csv", "t,hm_alarm\n0,off\n");
    let steps = run_json("spec/examples/three_tasks_mcdm.mission", trace.to_str().unwrap());
    let alts = steps[0]["alternatives"].as_array().unwrap();
    assert_eq!(alts.len(), 4, "region labeling has no HW: 2 x 2 x 1");
    let eus: Vec<f64> = alts.iter().map(|a| a["eu"].as_f64().unwrap()).collect();
    assert_eq!(eus, [0.5, 0.5, 1.0, 0.5]);
    assert_eq!(
        steps[0]["placement"],
        serde_json::json!({"motion_detection": "sw", "pose_estimation": "hw", "region_labeling": "sw"})
    );
    assert_abs_diff_eq!(alts[2]["derived"]["speedup"]["value"].as_f64().unwrap(), 252.0 / 127.0, epsilon = 1e-12);
    assert_abs_diff_eq!(alts[2]["derived"]["area"]["value"].as_f64().unwrap(), 87.0 / 280.0, epsilon = 1e-12);
}

/// `--explain` prints each alternative's derived levels with the figure they came from.
#[test]
fn explain_shows_each_derived_level_and_its_figure() {
    let trace = scratch("derived_explain.csv", "t,hm_alarm\n0,off\n");
    let o = sortie(&["run", "spec/examples/derived_criteria.mission", "--trace", trace.to_str().unwrap(), "--explain"]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = text.lines().filter(|l| l.contains("from its figures:")).collect();
    assert!(lines[0].ends_with("from its figures: speedup high (speedup 2.2286), area high (area 0.2821)"), "{text}");
    assert!(lines[1].ends_with("from its figures: speedup low (speedup 1.0000), area low (area 0.0000)"), "{text}");
}

/// `pin` restricts the generated alternatives: with pose estimation held in fabric, S0
/// offers only the two placements that keep it there, and the better of those two is
/// chosen (the same EUs as unpinned, since pinning removes alternatives and scores none).
#[test]
fn a_pin_restricts_the_alternatives_and_the_best_remaining_one_is_chosen() {
    let trace = "spec/traces/case_study.csv";
    let free = run_json("spec/uav_case_study.mission", trace);
    let src = std::fs::read_to_string("spec/uav_case_study.mission").unwrap();
    let old = "  run motion_detection(front), pose_estimation(bottom)\n  priority 8\n";
    assert!(src.contains(old));
    let pinned = src.replace(old, &format!("{old}  pin pose_estimation=hw\n"));
    let path = scratch("pinned.mission", &pinned);
    let o = sortie(&["check", "--quiet", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stdout));
    let steps = run_json(path.to_str().unwrap(), trace);
    let names = |s: &Value| -> Vec<String> {
        s["alternatives"].as_array().unwrap().iter().map(|a| a["name"].as_str().unwrap().to_string()).collect()
    };
    assert_eq!(names(&steps[0]), ["motion_detection=hw pose_estimation=hw", "motion_detection=sw pose_estimation=hw"]);
    let eu_of = |s: &Value, n: &str| {
        s["alternatives"].as_array().unwrap().iter().find(|a| a["name"] == n).unwrap()["eu"].as_f64().unwrap()
    };
    for n in names(&steps[0]) {
        assert_eq!(eu_of(&steps[0], &n), eu_of(&free[0], &n), "{n}");
    }
    // The chosen placement is the better of the two left (motion detection on a core, 0.749
    // against 0.577 with both in fabric).
    let best = names(&steps[0]).into_iter().max_by(|a, b| eu_of(&free[0], a).total_cmp(&eu_of(&free[0], b))).unwrap();
    let chosen = steps[0]["placement"].as_object().unwrap();
    assert_eq!(
        best,
        format!(
            "motion_detection={} pose_estimation={}",
            chosen["motion_detection"].as_str().unwrap(),
            chosen["pose_estimation"].as_str().unwrap()
        )
    );
    assert_eq!(best, "motion_detection=sw pose_estimation=hw");
    // S1 is not pinned: unchanged.
    assert_eq!(names(&steps[4]), names(&free[4]));
    // The pin is kept by `fmt` and by the model's own printer.
    let o = sortie(&["fmt", "--check", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stdout));
}
