//! The BIF reader reports bad input with file:line:col and never panics.

mod common;

use proptest::prelude::*;
use std::process::Command;

const ASIA: &str = include_str!("reference/bnlearn/asia.bif");

#[test]
fn malformed_bif_gets_a_located_error() {
    let path = std::env::temp_dir().join(format!("sortie-bad-{}.bif", std::process::id()));
    std::fs::write(&path, ASIA.replace("(yes) 0.05, 0.95;", "(yes) 0.05 0.95;")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sortie")).args(["infer", path.to_str().unwrap()]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("{}:31:14", path.display())), "{err}");
    assert!(err.contains("expected `,` or `;`"), "{err}");
}

#[test]
fn unknown_evidence_is_rejected() {
    let bif = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/bnlearn/asia.bif");
    let out =
        Command::new(env!("CARGO_BIN_EXE_sortie")).args(["infer", bif, "--evidence", "dysp=maybe"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`maybe` is not a state of `dysp`"));
}

proptest! {
    #[test]
    fn mutated_bif_never_panics(at in 0usize..ASIA.len(), len in 0usize..30, with in "[ a-z0-9,;(){}|\\[\\].]{0,6}") {
        let mut s = ASIA.to_string();
        let end = (at + len).min(s.len());
        s.replace_range(at..end, &with);
        if let Ok(bif) = sortie::bif::parse_bif(&s) {
            // A network that still reads must still answer (or refuse impossible evidence).
            let mut engine = sortie::infer::StaticEngine::new(&bif.network);
            let _ = engine.query(&vec![None; bif.network.vars.len()]);
        }
    }
}

fn infer_file(name: &str, text: &str, args: &[&str]) -> std::process::Output {
    let path = common::scratch(name, text);
    Command::new(env!("CARGO_BIN_EXE_sortie")).arg("infer").arg(&path).args(args).output().unwrap()
}

#[test]
fn cyclic_bif_is_an_error_naming_the_cycle() {
    let text = ASIA.replace(
        "probability ( asia ) {\n  table 0.01, 0.99;\n}",
        "probability ( asia | dysp ) {\n  (yes) 0.01, 0.99;\n  (no) 0.01, 0.99;\n}",
    );
    assert_ne!(text, ASIA, "the fixture changed; update the replacement");
    let out = infer_file("cyclic.bif", &text, &[]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error[B0013]: the network has the cycle"), "{err}");
    assert!(err.contains("asia"), "{err}");
}

#[test]
fn oversized_cpt_is_an_error_not_an_allocation() {
    let mut text = String::from("network big {\n}\n");
    for i in 0..12 {
        text +=
            &format!("variable p{i} {{\n  type discrete [ 10 ] {{ s0, s1, s2, s3, s4, s5, s6, s7, s8, s9 }};\n}}\n");
    }
    text += "variable c {\n  type discrete [ 2 ] { x, y };\n}\n";
    let parents: Vec<String> = (0..12).map(|i| format!("p{i}")).collect();
    text += &format!("probability ( c | {} ) {{\n  default 0.5, 0.5;\n}}\n", parents.join(", "));
    let out = infer_file("big.bif", &text, &[]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error[B0012]: the table of `c` would have more than 1048576 entries"), "{err}");
    assert!(err.contains("big.bif:"), "{err}");
}

#[test]
fn unknown_variable_in_evidence_is_rejected() {
    let bif = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/bnlearn/asia.bif");
    let out =
        Command::new(env!("CARGO_BIN_EXE_sortie")).args(["infer", bif, "--evidence", "smokes=yes"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown variable `smokes`"));
}

#[test]
fn cyclic_and_oversized_missions_are_refused_by_infer() {
    for (spec, want) in [
        ("spec/refuted/cycle.mission", "have the cycle hm_alarm -> health -> hm_alarm"),
        ("spec/err/cpt_too_large.mission", "would have more than 1048576 entries"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_sortie"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["infer", spec])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{spec}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{spec}: {err}");
    }
}
