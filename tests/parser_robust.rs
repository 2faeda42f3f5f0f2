//! The parser never panics and never hangs: arbitrary text, token soup and mutated specs.

use proptest::prelude::*;
use sortie::pipeline::check_source_with;
use sortie::spec::print::print;

/// Parsing and well-formedness only: these tests are about the front half.
static WF: std::sync::LazyLock<sortie::obligations::Options> =
    std::sync::LazyLock::new(sortie::obligations::Options::wellformed_only);

const CASE_STUDY: &str = include_str!("../spec/uav_case_study.mission");

/// Runs the whole front half; a valid result must also format and reparse.
fn exercise(src: &str) {
    let c = check_source_with(src, &WF);
    for d in &c.diagnostics {
        let sp = d.primary_span();
        assert!(sp.start <= sp.end && sp.end as usize <= src.len(), "span out of range: {d:?}");
    }
    if c.parsed.diagnostics.is_empty() {
        let out = print(&c.parsed.ast, src, &c.parsed.comments);
        let again = check_source_with(&out, &WF);
        assert!(again.parsed.diagnostics.is_empty(), "formatted output does not parse:\n{out}");
    }
}

fn token() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "mission",
        "platform",
        "network",
        "mcdm",
        "task",
        "scenario",
        "signal",
        "decision_core",
        "sw",
        "hw",
        "{",
        "}",
        "(",
        ")",
        "[",
        "]",
        "|",
        ",",
        ":",
        "=",
        "*",
        "-",
        "t",
        "t-1",
        "[t-1]",
        "otherwise",
        "initial",
        "failure",
        "chance",
        "sensor",
        "decision",
        "criterion",
        "weight",
        "utility",
        "reads",
        "x",
        "ok",
        "0.5",
        "1",
        "1e-3",
        "%",
        "ms",
        "MHz",
        "\"s\"",
        "//c\n",
        "/*",
        "*/",
        "\n",
        " ",
        "run",
        "priority",
        "emergency",
        "input",
        "external",
    ])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_text_never_panics(s in "\\PC{0,400}") {
        exercise(&s);
    }

    #[test]
    fn token_soup_never_panics(toks in prop::collection::vec(token(), 0..200)) {
        exercise(&toks.join(" "));
    }

    #[test]
    fn mutated_case_study_never_panics(cuts in prop::collection::vec((0usize..CASE_STUDY.len(), 0usize..40, token()), 1..6)) {
        let mut s = CASE_STUDY.to_string();
        for (at, len, tok) in cuts {
            let mut at = at.min(s.len());
            while !s.is_char_boundary(at) { at -= 1; }
            let mut end = (at + len).min(s.len());
            while !s.is_char_boundary(end) { end -= 1; }
            s.replace_range(at..end, tok);
        }
        exercise(&s);
    }
}

#[test]
fn size_limits_give_clear_errors() {
    let huge = "// x\n".repeat((4 << 20) / 5 + 1);
    let c = check_source_with(&huge, &WF);
    assert!(c.diagnostics[0].message.contains("the limit is"), "{:?}", c.diagnostics[0]);
    let long_ident = format!("mission {} {{ slice 1 s horizon 1 }}", "a".repeat(200));
    let c = check_source_with(&long_ident, &WF);
    assert!(c.diagnostics.iter().any(|d| d.message.contains("identifier is 200 bytes long")), "{:?}", c.diagnostics);
    let long_number = format!("mission m {{ slice {} s horizon 1 }}", "9".repeat(100));
    assert!(check_source_with(&long_number, &WF).diagnostics.iter().any(|d| d.message.contains("numeric literal")));
    let big_exp = "mission m { slice 1e999 s horizon 1 }";
    assert!(check_source_with(big_exp, &WF).diagnostics.iter().any(|d| d.message.contains("exponent")));
}

#[test]
fn deep_or_long_input_is_linear_enough() {
    // Ten thousand nested-looking braces and a long row list parse (with errors) quickly.
    let braces = "{".repeat(10_000);
    exercise(&braces);
    let rows = format!("network {{ chance a {{x, y}}\n a {{ {} }} }}", "x 0.5 ".repeat(20_000));
    exercise(&rows);
}
