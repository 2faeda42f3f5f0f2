//! `sortie run`, `sortie trace` and `sortie plan` through the binary: per-slice posteriors
//! on the case study, the three output formats, fail-safe on impossible evidence, and the
//! rendered errors for every malformed trace under `spec/traces/err/` (golden `.expect`
//! files; `UPDATE_EXPECT=1 cargo test --test run_cli` rewrites them).

mod common;

use approx::assert_abs_diff_eq;
use common::{scratch, sortie};
use serde_json::Value;
use std::path::Path;
use std::process::Output;

fn stdout_json(o: &Output) -> Value {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

fn sum(obj: &Value) -> f64 {
    obj.as_object().expect("object").values().map(|p| p.as_f64().expect("number")).sum()
}

#[test]
fn nominal_trace_gives_a_normalised_posterior_and_prediction_per_slice() {
    let o = sortie(&["run", "spec/uav_case_study.mission", "--trace", "spec/traces/nominal.csv", "--format", "json"]);
    let steps = stdout_json(&o)["steps"].as_array().expect("steps").clone();
    assert_eq!(steps.len(), 20);
    let mut last_ll = 0.0;
    for (t, s) in steps.iter().enumerate() {
        assert_eq!(s["t"], t as u64);
        assert!((sum(&s["posterior"]) - 1.0).abs() <= 1e-12, "slice {t}: {}", s["posterior"]);
        assert!((sum(&s["prediction"]) - 1.0).abs() <= 1e-12, "slice {t}: {}", s["prediction"]);
        // Nothing is detected: nominal flight throughout, decided as the argmax.
        assert_eq!(s["decision"], "S0", "slice {t}");
        assert_eq!(s["ranking"][0], "S0");
        assert_eq!(s["ranking"].as_array().unwrap().len(), 8);
        let ll = s["log_likelihood"].as_f64().expect("finite log-likelihood");
        assert!(ll < last_ll, "the log-likelihood falls with every observed slice");
        last_ll = ll;
    }
}

#[test]
fn marginals_flag_reports_every_variable() {
    let o = sortie(&[
        "run",
        "spec/uav_case_study.mission",
        "--trace",
        "spec/traces/nominal.csv",
        "--format",
        "json",
        "--marginals",
    ]);
    let first = &stdout_json(&o)["steps"][0];
    let m = first["marginals"].as_object().expect("marginals");
    assert_eq!(m.len(), 15);
    for (var, dist) in m {
        assert!((sum(dist) - 1.0).abs() <= 1e-12, "{var}");
    }
    // Observed variables are certain.
    assert_eq!(m["hm_alarm"]["off"], 1.0);
    assert_eq!(m["scenario"], first["posterior"]);
}

#[test]
fn csv_and_text_formats_have_one_line_per_slice() {
    let o = sortie(&["run", "spec/uav_case_study.mission", "--trace", "spec/traces/nominal.csv", "--format", "csv"]);
    let out = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 21);
    assert!(lines[0].starts_with("t,decision,log_likelihood,p_S0,"), "{}", lines[0]);
    assert!(lines[1].starts_with("0,S0,"), "{}", lines[1]);
    let o = sortie(&["run", "spec/uav_case_study.mission", "--trace", "spec/traces/nominal.csv"]);
    let out = String::from_utf8(o.stdout).unwrap();
    assert_eq!(out.lines().count(), 20);
    assert!(out.lines().all(|l| l.contains(" S0 ")), "{out}");
}

#[test]
fn sampled_traces_are_seeded_and_run() {
    let a = sortie(&["trace", "spec/uav_case_study.mission", "--slices", "200", "--seed", "7", "--missing", "0.2"]);
    let b = sortie(&["trace", "spec/uav_case_study.mission", "--slices", "200", "--seed", "7", "--missing", "0.2"]);
    let c = sortie(&["trace", "spec/uav_case_study.mission", "--slices", "200", "--seed", "8", "--missing", "0.2"]);
    assert_eq!(a.stdout, b.stdout);
    assert_ne!(a.stdout, c.stdout);
    let file = scratch("sampled.csv", std::str::from_utf8(&a.stdout).unwrap());
    let o = sortie(&["run", "spec/uav_case_study.mission", "--trace", file.to_str().unwrap(), "--format", "json"]);
    let steps = stdout_json(&o)["steps"].as_array().unwrap().clone();
    assert_eq!(steps.len(), 200);
    assert!(steps.iter().all(|s| (sum(&s["posterior"]) - 1.0).abs() <= 1e-12));
}

/// The minimal mission with a health monitor that never misses: after an alarm the health
/// is `failed` for good, so a later `off` is impossible.
#[test]
fn impossible_evidence_fails_safe_to_su_and_says_why() {
    let src = std::fs::read_to_string("spec/examples/minimal.mission").unwrap();
    let src = src.replace("failed: off 0.05 on 0.95", "failed: {on 1}");
    let spec = scratch("strict_hm.mission", &src);
    let trace = scratch("trace.csv", "t,hm_alarm\n0,off\n1,on\n2,off\n3,\n");
    let o = sortie(&["run", spec.to_str().unwrap(), "--trace", trace.to_str().unwrap(), "--format", "json"]);
    let steps = stdout_json(&o)["steps"].as_array().unwrap().clone();
    assert_eq!(steps[0]["decision"], "S0");
    assert_eq!(steps[1]["decision"], "Su");
    assert!(steps[1].get("fail_safe").is_none());
    assert_eq!(steps[2]["decision"], "Su");
    assert!(steps[2]["fail_safe"].as_str().unwrap().contains("probability 0"), "{}", steps[2]);
    assert!(steps[2]["log_likelihood"].is_null(), "the likelihood of an impossible trace is 0");
    // The belief moved on without the evidence: the failure is still known.
    assert!(steps[3]["posterior"]["Su"].as_f64().unwrap() > 0.99);
    assert_abs_diff_eq!(sum(&steps[3]["posterior"]), 1.0, epsilon = 1e-12);
}

#[test]
fn run_refuses_a_spec_with_refuted_obligations() {
    let o = sortie(&["run", "spec/examples/refuted_normalized.mission", "--trace", "spec/traces/nominal.csv"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("refuted obligations; the engine runs only specs that check clean"), "{err}");
    assert!(err.contains("refuted_normalized.mission:63:5"), "{err}");
}

#[test]
fn run_refuses_an_interface_above_the_limit() {
    let src = std::fs::read_to_string("spec/uav_case_study.mission").unwrap();
    let src = src.replace("  horizon 20", "  horizon 20\n  interface_limit 16");
    let spec = scratch("limited.mission", &src);
    let o = sortie(&["check", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("interface joint 32 states"), "{err}");
    assert!(err.contains("exceeds the limit 16"), "{err}");
    let o = sortie(&["run", spec.to_str().unwrap(), "--trace", "spec/traces/nominal.csv"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn malformed_traces_are_rejected_with_line_and_column() {
    let update = std::env::var_os("UPDATE_EXPECT").is_some();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("spec/traces/err");
    let mut cases: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    cases.retain(|p| p.extension().is_some_and(|x| x == "csv"));
    cases.sort();
    assert!(cases.len() >= 10);
    let mut stale = Vec::new();
    for case in cases {
        let rel = format!("spec/traces/err/{}", case.file_name().unwrap().to_str().unwrap());
        let o = sortie(&["run", "spec/uav_case_study.mission", "--trace", &rel]);
        assert_eq!(o.status.code(), Some(2), "{rel} must be rejected");
        assert!(o.stdout.is_empty(), "{rel}: nothing may be printed before the error");
        let err = String::from_utf8(o.stderr).unwrap();
        assert!(err.contains(&format!("{rel}:")), "{rel}: the error names the file: {err}");
        let expect = case.with_extension("expect");
        if update {
            std::fs::write(&expect, &err).unwrap();
        } else if std::fs::read_to_string(&expect).ok().as_deref() != Some(err.as_str()) {
            stale.push(format!("{rel}:\n{err}"));
        }
    }
    assert!(stale.is_empty(), "stale .expect files (UPDATE_EXPECT=1 cargo test --test run_cli):\n{}", stale.join("\n"));
}
