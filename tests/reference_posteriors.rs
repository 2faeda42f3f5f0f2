//! `sortie infer --format json` against the reference posteriors in ../shared/reference/
//! (pyAgrum LazyPropagation on the bnlearn networks): every marginal to 1e-9 absolute and
//! P(e) to 1e-9 relative, for every network and evidence set.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn reference_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/reference/bnlearn")
}

fn infer(args: &[&str]) -> Vec<u8> {
    let out = Command::new(env!("CARGO_BIN_EXE_sortie")).arg("infer").args(args).output().unwrap();
    assert!(out.status.success(), "sortie infer {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    out.stdout
}

fn assert_matches(net: &str, case: usize, expected: &Value, got: &Value) {
    let pe = expected["p_evidence"].as_f64().unwrap();
    let pg = got["p_evidence"].as_f64().unwrap();
    assert!(((pe - pg) / pe).abs() <= 1e-9, "{net} case {case}: P(e) {pg} vs reference {pe}");
    for (var, states) in expected["marginals"].as_object().unwrap() {
        for (state, p) in states.as_object().unwrap() {
            let g =
                got["marginals"][var][state].as_f64().unwrap_or_else(|| panic!("{net}: no marginal for {var}={state}"));
            let e = p.as_f64().unwrap();
            assert!((g - e).abs() <= 1e-9, "{net} case {case}: P({var}={state}|e) = {g}, reference {e}");
        }
    }
}

#[test]
fn every_reference_network_and_evidence_set_matches() {
    let dir = reference_dir();
    let mut checked = 0;
    let mut nets: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    nets.sort();
    assert!(nets.len() >= 10, "reference networks missing in {}", dir.display());
    // Every network on both plan forms: the scalar circuit and the dense factor plan.
    for (json, plan) in nets.iter().flat_map(|j| [(j, "circuit"), (j, "factor")]) {
        let reference: Value = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
        let bif = dir.join(reference["file"].as_str().unwrap());
        let name = format!("{} ({plan})", reference["network"].as_str().unwrap());
        let cases = reference["cases"].as_array().unwrap();
        // One process answers every case of the network (the batch path) ...
        let lines: Vec<String> = cases.iter().map(|c| c["evidence"].to_string()).collect();
        let file = std::env::temp_dir().join(format!("sortie-ref-{}-{name}.jsonl", std::process::id()));
        std::fs::write(&file, lines.join("\n")).unwrap();
        let out = infer(&[bif.to_str().unwrap(), "--evidence-file", file.to_str().unwrap(), "--plan", plan]);
        let results: Vec<Value> =
            String::from_utf8(out).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        assert_eq!(results.len(), cases.len());
        for (k, (case, got)) in cases.iter().zip(&results).enumerate() {
            assert_matches(&name, k, case, got);
            checked += 1;
        }
        // ... and the single-query path agrees on the last case.
        let last = cases.last().unwrap();
        let ev: Vec<String> =
            last["evidence"].as_object().unwrap().iter().map(|(v, s)| format!("{v}={}", s.as_str().unwrap())).collect();
        let args = [bif.to_str().unwrap(), "--evidence", &ev.join(","), "--format", "json", "--plan", plan];
        let single: Value = serde_json::from_slice(&infer(&args)).unwrap();
        assert_matches(&name, cases.len() - 1, last, &single);
    }
    assert!(checked >= 20);
}

/// A batch split across threads comes back in input order: 600 queries cycling through
/// every reference case of alarm, each line equal to its case's reference, on one thread
/// and on three (alarm's queries are too quick for `--threads 0` to start a second).
#[test]
fn a_large_batch_is_answered_in_input_order() {
    let dir = reference_dir();
    let reference: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("alarm.json")).unwrap()).unwrap();
    let cases = reference["cases"].as_array().unwrap();
    let lines: Vec<String> = (0..600).map(|k| cases[k % cases.len()]["evidence"].to_string()).collect();
    let file = std::env::temp_dir().join(format!("sortie-batch-{}.jsonl", std::process::id()));
    std::fs::write(&file, lines.join("\n")).unwrap();
    let alarm = dir.join("alarm.bif");
    for threads in ["0", "3"] {
        let args = [alarm.to_str().unwrap(), "--evidence-file", file.to_str().unwrap(), "--threads", threads];
        let results: Vec<Value> =
            String::from_utf8(infer(&args)).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        assert_eq!(results.len(), 600);
        for (k, got) in results.iter().enumerate() {
            assert_matches("alarm batch", k, &cases[k % cases.len()], got);
        }
    }
    let args = [alarm.to_str().unwrap(), "--evidence-file", file.to_str().unwrap(), "--threads", "257"];
    let o = Command::new(env!("CARGO_BIN_EXE_sortie")).arg("infer").args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("--threads must be 0 (as many as pay for their builds) to 256, got 257")
    );
    // Threads without a batch would be ignored: refused instead.
    let o = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(["infer", alarm.to_str().unwrap(), "--threads", "2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--evidence-file"));
}
