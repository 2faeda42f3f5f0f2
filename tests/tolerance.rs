//! Rows accepted under the mission's `tolerance` are renormalised exactly before anything
//! uses them, noted where they are, and printed as written.

use sortie::engine::Engine;
use sortie::pipeline::check_source;

/// The test HMM (`tests/simulate/hmm.mission`) with a tolerance and one alarm row summing
/// to 0.995 (`off 0.965 on 0.03`), or to `sum` as given.
fn spec(tolerance: &str, off: &str) -> String {
    let hmm = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/simulate/hmm.mission")).unwrap();
    let with_tolerance = hmm.replace("  horizon 10\n", &format!("  horizon 10\n  tolerance {tolerance}\n"));
    let out = with_tolerance.replace("ok: off 0.97 on 0.03", &format!("ok: off {off} on 0.03"));
    assert_ne!(out, hmm);
    out
}

#[test]
fn a_tolerated_row_is_renormalised_and_noted_at_the_row() {
    let src = spec("0.01", "0.965");
    let checked = check_source(&src);
    assert!(!checked.has_errors());
    let notes: Vec<_> = checked.diagnostics.iter().filter(|d| d.code == "W0002").collect();
    assert_eq!(notes.len(), 1, "{:?}", checked.diagnostics);
    let at = notes[0].primary_span().start as usize;
    let line = src[..at].lines().count();
    assert!(src.lines().nth(line - 1).unwrap().contains("off 0.965 on 0.03"), "the note is at the row (line {line})");
    assert!(notes[0].message.contains("sums to 0.995"), "{}", notes[0].message);
    let (model, _) = checked.model.unwrap();
    // Nothing observed: P(e) is exactly 1 when the rows are probabilities (0.99505 before).
    let mut engine = Engine::new(&model).unwrap();
    let n = model.dbn.vars.len();
    let step = engine.step(&vec![None; n]).unwrap();
    assert!((step.p_evidence - 1.0).abs() < 1e-12, "P(e) = {}", step.p_evidence);
    // Slice 0: health is ok for sure, so P(alarm = on) is the renormalised 0.03 / 0.995.
    let alarm = model.dbn.vars.iter().position(|v| v.name == "hm_alarm").unwrap();
    let on = engine.marginal(alarm)[1];
    assert!((on - 0.03 / 0.995).abs() < 1e-15, "P(alarm = on) = {on}");
    // Every obligation of a well-formed spec still holds.
    let report = checked.report.unwrap();
    assert!(report.obligations.iter().all(|o| o.status != sortie::obligations::Status::Refuted));
}

#[test]
fn a_row_beyond_the_tolerance_is_refuted_not_renormalised() {
    let checked = check_source(&spec("0.001", "0.965"));
    assert!(checked.diagnostics.iter().all(|d| d.code != "W0002"));
    let report = checked.report.unwrap();
    let refuted: Vec<_> =
        report.obligations.iter().filter(|o| o.status == sortie::obligations::Status::Refuted).collect();
    assert!(refuted.iter().any(|o| o.id.starts_with("normalized") && o.message.contains("0.995")), "{refuted:?}");
}

#[test]
fn fmt_prints_a_renormalised_row_as_written() {
    let src = spec("0.01", "0.965");
    let parsed = sortie::spec::parse(&src);
    let printed = sortie::spec::print::print(&parsed.ast, &src, &parsed.comments);
    assert!(printed.contains("off 0.965 on 0.03"), "{printed}");
    // And the model raised back to a spec writes the row's entries as written too.
    let (model, _) = sortie::pipeline::load_model(&src).unwrap();
    let raised = sortie::spec::print::print(&sortie::model::raise::raise(&model), "", &[]);
    assert!(raised.contains("off 0.965 on 0.03"), "{raised}");
}
