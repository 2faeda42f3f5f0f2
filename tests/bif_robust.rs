//! The BIF reader reports bad input with file:line:col and never panics.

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
