//! The front half in one call: source text -> parse -> lower -> well-formedness report.

use crate::model::{Model, Networks, SpanTable, lower, lower_networks};
use crate::obligations::{Options, Report};
use crate::spec::codes;
use crate::spec::{Diagnostic, Parsed, parse};

/// Everything `sortie check` needs from one spec.
#[derive(Debug)]
pub struct Checked {
    /// The parse result (tree and comments).
    pub parsed: Parsed,
    /// Syntax and validation diagnostics, errors and warnings, in source order.
    pub diagnostics: Vec<Diagnostic>,
    /// The model, when the spec parsed and validated (a network file has none: its report
    /// holds the well-formedness obligations of its networks).
    pub model: Option<(Model, SpanTable)>,
    /// The obligations, when there is a model.
    pub report: Option<Report>,
}

impl Checked {
    /// True when the spec failed to parse or validate.
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Parses, lowers and checks `src` with the default options.
pub fn check_source(src: &str) -> Checked {
    check_source_with(src, &Options::default())
}

/// Parses, lowers and checks `src`.
pub fn check_source_with(src: &str, opts: &Options) -> Checked {
    let parsed = parse(src);
    if parsed.diagnostics.is_empty() && crate::model::is_network_file(&parsed.ast) {
        let c = check_networks(&parsed);
        return Checked { parsed, diagnostics: c.diagnostics, model: None, report: c.report };
    }
    let mut diagnostics = parsed.diagnostics.clone();
    // Lower even after syntax errors: the items that did parse may hold more errors, and
    // reporting them all in one run saves round trips. Missing items are then expected.
    let lowered = lower(&parsed.ast);
    if diagnostics.is_empty() {
        diagnostics.extend(lowered.diagnostics);
    } else {
        diagnostics.extend(lowered.diagnostics.into_iter().filter(|d| !codes::CASCADE.contains(&d.code)));
    }
    diagnostics.sort_by_key(|d| d.primary_span().start);
    let mut model =
        if diagnostics.iter().any(Diagnostic::is_error) { None } else { lowered.model.map(|m| (m, lowered.spans)) };
    if let (Some((m, _)), Some((report, path))) = (&mut model, &opts.core_report) {
        m.reserve_synthesized(report, path);
    }
    let report = model.as_ref().map(|(m, s)| check_mission(m, s, opts));
    Checked { parsed, diagnostics, model, report }
}

/// Parses and lowers a mission without checking it: the model of a spec whose verdict is
/// already known (the CLI's verdict cache). `None` when it does not validate or is not a
/// mission; then the caller checks it to say why.
pub fn lower_source(src: &str) -> Option<Model> {
    let parsed = parse(src);
    if !parsed.diagnostics.is_empty() || crate::model::is_network_file(&parsed.ast) {
        return None;
    }
    let lowered = lower(&parsed.ast);
    if lowered.diagnostics.iter().any(Diagnostic::is_error) { None } else { lowered.model }
}

/// Every obligation of a validated mission: `obligations::check_all`, and when its decision
/// claims were checked, the backends' own (the FPGA core's `fixed_point_sound`, which
/// needs z3 and the vector generator, hence the features).
pub fn check_mission(model: &Model, spans: &SpanTable, opts: &Options) -> Report {
    #[cfg(feature = "fpga")]
    {
        use crate::obligations::{Kind, check_decisions_of, check_wellformed};
        let wellformed = check_wellformed(model, spans);
        if wellformed.refuted() || !opts.decisions {
            return wellformed;
        }
        // The core's soundness reads only the model, so it runs beside the decision claims.
        std::thread::scope(|s| {
            let sound = s.spawn(|| crate::fpga::sound::fixed_point_sound(model, spans));
            let mut report = check_decisions_of(wellformed, model, spans, opts);
            let sound = sound.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
            if report.obligations.iter().any(|o| o.kind == Kind::PlacementFits) {
                report.obligations.extend(sound);
            }
            report
        })
    }
    #[cfg(not(feature = "fpga"))]
    crate::obligations::check_all(model, spans, opts)
}

/// What `sortie check` needs from a network file (`model::is_network_file`).
#[derive(Debug)]
pub struct CheckedNetworks {
    /// Syntax and validation diagnostics, in source order.
    pub diagnostics: Vec<Diagnostic>,
    /// The networks, when the file validated.
    pub networks: Option<(Networks, SpanTable)>,
    /// The well-formedness obligations, when there are networks.
    pub report: Option<Report>,
}

/// Lowers and checks a parsed network file: the well-formedness obligations only (there
/// is no mission, so no tolerance and the default interface limit).
pub fn check_networks(parsed: &Parsed) -> CheckedNetworks {
    let lowered = lower_networks(&parsed.ast);
    let mut diagnostics = parsed.diagnostics.clone();
    diagnostics.extend(lowered.diagnostics);
    diagnostics.sort_by_key(|d| d.primary_span().start);
    let ok = !diagnostics.iter().any(Diagnostic::is_error);
    let networks = lowered.networks.filter(|_| ok).map(|n| (n, lowered.spans));
    let report = networks.as_ref().map(|(n, spans)| {
        use num_traits::Zero;
        let limit = crate::model::Mission::DEFAULT_INTERFACE_LIMIT;
        crate::obligations::check_networks(&n.dbn, n.mcdm.as_ref(), &crate::model::Q::zero(), limit, spans)
    });
    CheckedNetworks { diagnostics, networks, report }
}

/// Parses and lowers `src` to a model, or returns the errors (well-formedness is not
/// checked; `check_source` does that).
pub fn load_model(src: &str) -> Result<(Model, SpanTable), Vec<Diagnostic>> {
    let c = check_source_with(src, &Options::wellformed_only());
    match c.model {
        Some(m) => Ok(m),
        None if !c.has_errors() => Err(vec![no_mission()]),
        None => Err(c.diagnostics.into_iter().filter(Diagnostic::is_error).collect()),
    }
}

/// The error for a network file given where a mission is needed.
pub fn no_mission() -> Diagnostic {
    Diagnostic::error(
        codes::E0171,
        "this is a network file (only `network` and `mcdm` blocks): there is no mission to fly",
        crate::spec::Span::new(0, 0),
        "expected `mission NAME { .. }`, `platform`, tasks and scenarios",
    )
    .with_note("`sortie infer`, `graph` and `export` read network files; `sortie import --as-network` gives blocks to paste into a mission")
}

/// One error diagnostic per refuted obligation, pointing at its span.
pub fn refutations(report: &Report) -> Vec<Diagnostic> {
    report
        .obligations
        .iter()
        .filter(|o| o.status == crate::obligations::Status::Refuted)
        .map(|o| {
            let d = Diagnostic::error("refuted", format!("{}: {}", o.id, o.message), o.span, o.kind.name());
            match (&o.counterexample, o.discharge.backend) {
                (Some(c), Some(_)) => d.with_note(format!("counterexample: {c}")),
                _ => d,
            }
        })
        .collect()
}

/// The body of the `parse_spec` fuzz target (`fuzz/`), also replayed on stable by
/// `tests/fuzz_replay.rs`: any bytes go through parse, lower and the well-formedness
/// checks without a panic, and formatted output parses again.
pub fn fuzz_front_half(data: &[u8]) {
    let Ok(src) = std::str::from_utf8(data) else { return };
    let opts = Options::wellformed_only();
    let c = check_source_with(src, &opts);
    if c.parsed.diagnostics.is_empty() {
        let out = crate::spec::print::print(&c.parsed.ast, src, &c.parsed.comments);
        assert!(check_source_with(&out, &opts).parsed.diagnostics.is_empty(), "formatted output does not parse");
    }
}
