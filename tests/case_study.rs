//! The paper's case study (V.D, Fig. 18) replayed through `sortie run`: nothing detected
//! until 4 s (S0, P(S0 | e) in [0.85, 0.95], motion detection in HW, pose estimation in
//! SW); the front camera sees motion at 4 s (S1, motion detection in HW, region labeling
//! in SW); no ground target and no threat at 5 s, then nominal (S0); and, beyond the paper,
//! an HM failure from 8 s (Su).

mod common;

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
fn every_alternative_is_reported_with_its_cost_and_why_it_was_rejected() {
    let steps = replay();
    let s1 = &steps[4];
    let alts = s1["alternatives"].as_array().unwrap();
    let names: Vec<&str> = alts.iter().map(|a| a["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "region_labeling=hw motion_detection=hw",
            "region_labeling=hw motion_detection=sw",
            "region_labeling=sw motion_detection=hw",
            "region_labeling=sw motion_detection=sw"
        ]
    );
    for a in alts {
        assert_eq!(a["placement"]["motion_detection"], a["name"].as_str().unwrap().split(' ').nth(1).unwrap()[17..]);
        let hw_first = a["placement"]["region_labeling"] == "hw";
        assert_eq!(a["feasible"], !hw_first, "{a}");
        if hw_first {
            assert_eq!(a["reason"], "`region_labeling` has no HW implementation");
        }
        for key in ["eu", "lut", "ff", "dsp", "bram18", "latency_ms"] {
            assert!(a[key].is_number(), "{key} in {a}");
        }
    }
    // sw_hw: the decision core (32,172 LUTs, 42 ms) plus motion detection in fabric
    // (13% of 53,200 = 6,916 LUTs, 35 ms) beside region labeling on a core (42 ms).
    let chosen = &alts[2];
    assert_eq!(chosen["lut"], 39088.0);
    assert_eq!(chosen["latency_ms"], 84.0);
    let best =
        alts.iter().filter(|a| a["feasible"] == true).map(|a| a["eu"].as_f64().unwrap()).fold(f64::MIN, f64::max);
    assert_eq!(chosen["eu"].as_f64().unwrap(), best);
    assert!(alts.iter().all(|a| a["eu"].is_number()), "the case study has an MCDM: every alternative is scored");
}
