//! Data-driven spec tests: every file under spec/ is checked against its expected outcome.
//!
//! - spec/err/*.mission must fail to parse or validate; the rendered diagnostics are
//!   compared with the `.expect` file beside it.
//! - spec/refuted/*.mission must validate and refute an obligation; the rendered
//!   refutations are compared with the `.expect` file.
//! - spec/warn/*.mission must pass with warnings; the warnings are compared likewise.
//! - every other spec (the case study, spec/examples/ except refuted_*) must pass cleanly.
//!
//! `UPDATE_EXPECT=1 cargo test --test spec_golden` rewrites the `.expect` files.

use sortie::pipeline::{check_source, refutations};
use sortie::spec::render::render;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn specs(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
        .unwrap_or_else(|e| panic!("cannot list {dir}: {e}"))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "mission"))
        .collect();
    v.sort();
    v
}

fn rel(p: &Path) -> String {
    p.strip_prefix(root()).unwrap().display().to_string()
}

fn expect_file(spec: &Path, actual: &str) {
    let path = spec.with_extension("expect");
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let expected = std::fs::read_to_string(&path)
        .unwrap_or_else(|_| panic!("{} is missing; run `UPDATE_EXPECT=1 cargo test --test spec_golden`", rel(&path)));
    assert!(
        expected == actual,
        "{} differs from the output; run `UPDATE_EXPECT=1 cargo test --test spec_golden` if the change is intended.\n--- expected\n{expected}\n--- actual\n{actual}",
        rel(&path)
    );
}

#[test]
fn malformed_specs_render_their_expected_diagnostics() {
    let files = specs("spec/err");
    assert!(files.len() >= 20, "the suite must keep at least 20 malformed specs");
    for f in files {
        let src = std::fs::read_to_string(&f).unwrap();
        let c = check_source(&src);
        assert!(c.has_errors(), "{} parsed and validated cleanly, but it is under spec/err", rel(&f));
        let text = render(&rel(&f), &src, &c.diagnostics);
        assert!(text.contains(&format!("{}:", rel(&f))), "no file:line:col in {text}");
        expect_file(&f, &text);
    }
}

#[test]
fn syntax_errors_say_what_was_expected_with_a_caret() {
    let src = std::fs::read_to_string(root().join("spec/err/misspelled_item.mission")).unwrap();
    let text = render("x.mission", &src, &check_source(&src).diagnostics);
    assert!(text.contains("x.mission:7:1"), "{text}");
    assert!(text.contains("expected `mission`"), "{text}");
    assert!(text.contains("^^^^^^^^"), "{text}");
}

#[test]
fn recovery_reports_several_errors_in_one_run() {
    for name in ["several_syntax_errors", "several_decl_errors"] {
        let src = std::fs::read_to_string(root().join(format!("spec/err/{name}.mission"))).unwrap();
        let n = check_source(&src).diagnostics.iter().filter(|d| d.is_error()).count();
        assert!(n >= 2, "{name}: expected at least two errors, got {n}");
    }
}

#[test]
fn refuted_specs_name_the_offending_part() {
    let mut files = specs("spec/refuted");
    files.push(root().join("spec/examples/refuted_normalized.mission"));
    for f in files {
        let src = std::fs::read_to_string(&f).unwrap();
        let c = check_source(&src);
        assert!(!c.has_errors(), "{} does not validate: {:?}", rel(&f), c.diagnostics);
        let report = c.report.as_ref().unwrap();
        assert!(report.refuted(), "{} refutes nothing", rel(&f));
        expect_file(&f, &render(&rel(&f), &src, &refutations(report)));
    }
}

#[test]
fn warning_specs_pass_with_their_expected_warnings() {
    for f in specs("spec/warn") {
        let src = std::fs::read_to_string(&f).unwrap();
        let c = check_source(&src);
        let report = c.report.as_ref().unwrap_or_else(|| panic!("{} does not validate", rel(&f)));
        assert!(!report.refuted(), "{} refutes an obligation", rel(&f));
        // Validation's warnings (in source order), then the obligations'.
        let warnings: Vec<_> = c.diagnostics.iter().chain(&report.warnings).cloned().collect();
        assert!(!warnings.is_empty(), "{} has no warning", rel(&f));
        expect_file(&f, &render(&rel(&f), &src, &warnings));
    }
}

/// Specs meant to pass: the case study and the examples other than `refuted_*`.
pub fn passing_specs() -> Vec<PathBuf> {
    let mut v = specs("spec");
    v.extend(
        specs("spec/examples")
            .into_iter()
            .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with("refuted_")),
    );
    v
}

#[test]
fn shipped_specs_pass_every_obligation() {
    let files = passing_specs();
    assert!(files.iter().any(|p| p.ends_with("uav_case_study.mission")));
    for f in files {
        let src = std::fs::read_to_string(&f).unwrap();
        let c = check_source(&src);
        assert!(c.diagnostics.is_empty(), "{}:\n{}", rel(&f), render(&rel(&f), &src, &c.diagnostics));
        let report = c.report.unwrap();
        assert!(!report.refuted(), "{}:\n{}", rel(&f), render(&rel(&f), &src, &refutations(&report)));
        assert!(report.warnings.is_empty(), "{} has warnings", rel(&f));
    }
}
