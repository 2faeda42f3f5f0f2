//! Drives the `sortie` binary: exit codes, output formats, fmt --check.

mod common;

use common::sortie;
use std::path::PathBuf;
use std::process::Output;

fn code(o: &Output) -> i32 {
    o.status.code().expect("exit code")
}

#[test]
fn check_passes_on_the_case_study() {
    let o = sortie(&["check", "spec/uav_case_study.mission"]);
    assert_eq!(code(&o), 0, "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("0 refuted"), "{out}");
}

#[test]
fn check_exits_1_on_a_refuted_obligation_and_names_the_row() {
    let o = sortie(&["check", "spec/examples/refuted_normalized.mission"]);
    assert_eq!(code(&o), 1);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("row `ok` of `scenario | health` sums to 0.995, not 1"), "{err}");
    assert!(err.contains("spec/examples/refuted_normalized.mission:63:5"), "{err}");
}

#[test]
fn check_exits_2_with_file_line_col_and_caret_on_malformed_input() {
    let o = sortie(&["check", "spec/err/misspelled_item.mission"]);
    assert_eq!(code(&o), 2);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("spec/err/misspelled_item.mission:7:1"), "{err}");
    assert!(err.contains("expected `mission`"), "{err}");
    assert!(err.contains('^'), "{err}");
}

#[test]
fn check_json_follows_the_documented_schema() {
    let o = sortie(&["check", "spec/examples/refuted_normalized.mission", "--format", "json"]);
    assert_eq!(code(&o), 1);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["spec"], "spec/examples/refuted_normalized.mission");
    let obs = v["obligations"].as_array().unwrap();
    assert!(!obs.is_empty());
    for ob in obs {
        for key in ["id", "kind", "status", "message"] {
            assert!(ob[key].is_string(), "{key} missing in {ob}");
        }
        assert!(ob["span"]["line"].is_u64() && ob["span"]["col"].is_u64());
        assert!(["proved", "refuted", "unknown"].contains(&ob["status"].as_str().unwrap()));
    }
    let refuted: Vec<_> = obs.iter().filter(|o| o["status"] == "refuted").collect();
    assert_eq!(refuted.len(), 1);
    assert_eq!(refuted[0]["kind"], "normalized");
    assert_eq!(refuted[0]["span"]["line"], 63);
    assert_eq!(refuted[0]["counterexample"]["sum"], "0.995");
}

#[test]
fn check_json_on_malformed_input_lists_errors_and_exits_2() {
    let o = sortie(&["check", "spec/err/unknown_parent.mission", "--format", "json"]);
    assert_eq!(code(&o), 2);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert!(v["obligations"].as_array().unwrap().is_empty());
    assert_eq!(v["errors"][0]["code"], "E0120");
}

#[test]
fn missing_file_is_a_clear_error() {
    let o = sortie(&["check", "spec/does_not_exist.mission"]);
    assert_eq!(code(&o), 2);
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot read spec/does_not_exist.mission"));
}

#[test]
fn fmt_check_accepts_canonical_and_rejects_other_text() {
    assert_eq!(code(&sortie(&["fmt", "--check", "spec/uav_case_study.mission", "spec/examples/minimal.mission"])), 0);
    let dir = std::env::temp_dir().join(format!("sortie-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let messy: PathBuf = dir.join("messy.mission");
    let src = std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("spec/examples/minimal.mission"))
        .unwrap();
    std::fs::write(&messy, src.replace("  lut 53200\n", "      lut    53200\n")).unwrap();
    let p = messy.to_str().unwrap();
    assert_eq!(code(&sortie(&["fmt", "--check", p])), 1);
    assert_eq!(code(&sortie(&["fmt", "--write", p])), 0);
    assert_eq!(std::fs::read_to_string(&messy).unwrap(), src);
}

#[test]
fn check_quiet_prints_only_what_needs_attention_and_the_summary() {
    let o = sortie(&["check", "--quiet", "spec/uav_case_study.mission"]);
    assert_eq!(code(&o), 0);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(out.lines().count(), 1, "{out}");
    // Every obligation proved: "N obligations, N proved, 0 refuted, 0 unknown".
    let counts: Vec<&str> = out.split(": ").nth(1).unwrap_or("").split(", ").collect();
    let n = counts[0].strip_suffix(" obligations").unwrap_or_else(|| panic!("{out}"));
    assert_eq!(counts[1..], [format!("{n} proved"), "0 refuted".into(), "0 unknown\n".into()], "{out}");
    assert!(n.parse::<usize>().unwrap() > 100, "{out}");
    let o = sortie(&["check", "-q", "spec/examples/refuted_normalized.mission"]);
    assert_eq!(code(&o), 1);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.lines().any(|l| l.starts_with("refuted")), "{out}");
    assert!(!out.lines().any(|l| l.starts_with("proved")), "{out}");
}

/// Errors of whole commands, not of one file's text, against golden files under
/// tests/cli/err/ (`UPDATE_EXPECT=1 cargo test --test cli` rewrites them): a network file
/// given to a mission command (E0171), and `check --format json` of a file it cannot read
/// (E0000, the JSON that tools parse).
#[test]
fn command_errors_match_their_golden_files() {
    let cases: &[(&str, &[&str], bool)] = &[
        (
            "network_file_run",
            &["run", "tests/cli/err/network_file.mission", "--trace", "spec/traces/nominal.csv"],
            false,
        ),
        ("unreadable_json", &["check", "tests/cli/err/no_such_spec.mission", "--format", "json"], true),
    ];
    for (name, args, stdout) in cases {
        let o = sortie(args);
        assert_eq!(code(&o), 2, "{name}");
        let got = String::from_utf8_lossy(if *stdout { &o.stdout } else { &o.stderr }).into_owned();
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/cli/err/{name}.expect"));
        if std::env::var_os("UPDATE_EXPECT").is_some() {
            std::fs::write(&path, &got).unwrap();
        }
        assert_eq!(std::fs::read_to_string(&path).unwrap_or_default(), got, "{name} (UPDATE_EXPECT=1 rewrites it)");
    }
}
