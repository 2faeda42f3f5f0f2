//! The paper's case study (V.D, Fig. 18) replayed through `sortie run`: nothing detected
//! until 4 s (S0, P(S0 | e) in [0.85, 0.95], motion detection in HW, pose estimation in
//! SW); the front camera sees motion at 4 s (S1, motion detection in HW, region labeling
//! in SW); no ground target and no threat at 5 s, then nominal (S0); and, beyond the paper,
//! an HM failure from 8 s (Su).

mod common;

use approx::assert_abs_diff_eq;
use serde_json::Value;

fn replay() -> Vec<Value> {
    let o = common::sortie(&[
        "run",
        "spec/uav_case_study.mission",
        "--trace",
        "spec/traces/case_study.csv",
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    v["steps"].as_array().unwrap().clone()
}

fn placement(step: &Value) -> Vec<(String, String)> {
    let mut p: Vec<(String, String)> = step["placement"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), v.as_str().unwrap().to_string()))
        .collect();
    p.sort();
    p
}

fn pairs(xs: &[(&str, &str)]) -> Vec<(String, String)> {
    let mut p: Vec<(String, String)> = xs.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect();
    p.sort();
    p
}

#[test]
fn the_case_study_replays_the_papers_decisions() {
    let steps = replay();
    assert_eq!(steps.len(), 10);
    for (t, s) in steps.iter().enumerate() {
        let total: f64 = s["posterior"].as_object().unwrap().values().map(|p| p.as_f64().unwrap()).sum();
        assert!((total - 1.0).abs() <= 1e-12, "t={t}");
        let want = match t {
            0..=3 | 5..=7 => "S0",
            4 => "S1",
            _ => "Su",
        };
        assert_eq!(s["decision"], want, "t={t}: {}", s["posterior"]);
    }
    for (t, s) in steps.iter().enumerate().take(4) {
        let p = s["posterior"]["S0"].as_f64().unwrap();
        assert!((0.85..=0.95).contains(&p), "t={t}: P(S0 | e) = {p}");
        assert_eq!(placement(s), pairs(&[("motion_detection", "hw"), ("pose_estimation", "sw")]), "t={t}");
    }
    assert_eq!(placement(&steps[4]), pairs(&[("motion_detection", "hw"), ("region_labeling", "sw")]));
    for s in &steps[5..8] {
        assert_eq!(placement(s), pairs(&[("motion_detection", "hw"), ("pose_estimation", "sw")]));
    }
    for s in &steps[8..] {
        assert_eq!(placement(s), pairs(&[("emergency_landing", "sw")]));
        assert!(s["posterior"]["Su"].as_f64().unwrap() > 0.999);
    }
}

#[test]
fn every_alternative_is_generated_and_reported_with_its_cost() {
    let steps = replay();
    let s1 = &steps[4];
    let alts = s1["alternatives"].as_array().unwrap();
    let names: Vec<&str> = alts.iter().map(|a| a["name"].as_str().unwrap()).collect();
    // Region labeling has no HW implementation, so it is never offered the fabric.
    assert_eq!(names, ["region_labeling=sw motion_detection=hw", "region_labeling=sw motion_detection=sw"]);
    for a in alts {
        assert_eq!(a["feasible"], true, "{a}");
        for key in ["eu", "lut", "ff", "dsp", "bram18", "latency_ms"] {
            assert!(a[key].is_number(), "{key} in {a}");
        }
    }
    // The decision core (32,172 LUTs, 42 ms) plus motion detection in fabric (13% of
    // 53,200 = 6,916 LUTs, 35 ms) beside region labeling on a core (42 ms).
    let chosen = &alts[0];
    assert_eq!(chosen["lut"], 39088.0);
    assert_eq!(chosen["latency_ms"], 84.0);
    let best = alts.iter().map(|a| a["eu"].as_f64().unwrap()).fold(f64::MIN, f64::max);
    assert_eq!(chosen["eu"].as_f64().unwrap(), best);
}

/// The levels the placements rest on, each from the figure it names, against the task
/// figures by hand (Table III; the 50 ms frame period and 1 s slice of the spec).
#[test]
fn the_placement_rests_on_levels_derived_from_the_task_figures() {
    let steps = replay();
    let level = |a: &Value, v: &str| {
        let d = &a["derived"][v];
        (
            d["figure"].as_str().unwrap().to_string(),
            d["value"].as_f64().unwrap(),
            d["level"].as_str().unwrap().to_string(),
        )
    };
    let alts = steps[0]["alternatives"].as_array().unwrap();
    let by_name = |n: &str| alts.iter().find(|a| a["name"] == n).unwrap_or_else(|| panic!("no {n}"));
    // Motion detection keeps up with the 50 ms frame only in fabric (35 ms, not 78 ms);
    // pose estimation runs once a slice (1000 ms over 252 ms or 127 ms).
    let hw_sw = by_name("motion_detection=hw pose_estimation=sw");
    let sw_hw = by_name("motion_detection=sw pose_estimation=hw");
    let (fig, x, lvl) = level(hw_sw, "temporal");
    assert_eq!((fig.as_str(), lvl.as_str()), ("headroom", "met"));
    assert_abs_diff_eq!(x, 50.0 / 35.0, epsilon = 1e-12);
    let (_, x, lvl) = level(sw_hw, "temporal");
    assert_eq!(lvl, "tight");
    assert_abs_diff_eq!(x, 50.0 / 78.0, epsilon = 1e-12);
    // Speed-up over all-SW: two cores run 78 ms and 252 ms side by side, plus the core's 42 ms.
    let (fig, x, lvl) = level(sw_hw, "gain");
    assert_eq!((fig.as_str(), lvl.as_str()), ("speedup", "high"));
    assert_abs_diff_eq!(x, 294.0 / 169.0, epsilon = 1e-12);
    let (_, x, lvl) = level(hw_sw, "gain");
    assert_eq!((x, lvl.as_str()), (1.0, "low"));
    // Both in fabric: 79 + 87 of the 244 BRAM18 the core leaves is the largest share.
    let both = by_name("motion_detection=hw pose_estimation=hw");
    let (fig, x, lvl) = level(both, "architecture");
    assert_eq!((fig.as_str(), lvl.as_str()), ("area", "strained"));
    assert_abs_diff_eq!(x, 166.0 / 244.0, epsilon = 1e-12);
    let (fig, x, lvl) = level(by_name("motion_detection=sw pose_estimation=sw"), "draw");
    assert_eq!((fig.as_str(), x, lvl.as_str()), ("energy", 300.0, "over"));

    let o =
        common::sortie(&["run", "spec/uav_case_study.mission", "--trace", "spec/traces/case_study.csv", "--explain"]);
    let text = String::from_utf8_lossy(&o.stdout);
    for line in ["temporal met (headroom 1.4286)", "gain low (speedup 1.0000)", "architecture fits (area 0.3289)"] {
        assert!(text.contains(line), "--explain lacks {line:?}:\n{text}");
    }
}
