//! `sortie check`: the obligations of a spec as text, JSON or JUnit XML; witness traces
//! and SMT-LIB2 queries written to directories.

use crate::{CheckFormat as Format, color, read};
use anyhow::{Context, Result};
use serde_json::json;
use sortie::obligations::{Obligation, Options, Status, Witness};
use sortie::pipeline::{Checked, check_source_with, refutations};
use sortie::spec::render::render_with;
use sortie::spec::{Diagnostic, Severity, span::line_col};
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

/// `opts` reserving the synthesis report at `path`, if any (`--core-report`).
pub fn core_report(path: Option<&Path>, opts: Options) -> Result<Options> {
    let Some(path) = path else { return Ok(opts) };
    let text = read(path)?;
    let report = sortie::fpga::synth::Report::parse(&text).with_context(|| format!("{}", path.display()))?;
    Ok(Options { core_report: Some((report, path.display().to_string())), ..opts })
}

/// `sortie check SPEC`.
pub fn check(
    path: &Path,
    format: Format,
    quiet: bool,
    opts: &Options,
    witness: Option<&Path>,
    emit_smt: Option<&Path>,
) -> Result<ExitCode> {
    for dir in witness.iter().chain(emit_smt.iter()) {
        crate::files::check_output(dir, &[path])?;
    }
    let read_any = |path: &Path| -> Result<(String, String)> {
        let source = crate::interop::read_source(path)?;
        if source.kind == sortie::interop::FileKind::Mission {
            return Ok((source.text, path.display().to_string()));
        }
        // A BIF or XDSL network is checked as the network file `sortie import` writes.
        let imported = crate::interop::import(&source)?;
        Ok((sortie::interop::spec_text(&imported, &source.name, false), format!("{} (as imported)", source.name)))
    };
    let (src, name) = match read_any(path) {
        Ok(src) => src,
        // JSON readers get JSON even when the file cannot be read.
        Err(e) if format == Format::Json => {
            let v = json!({"spec": path.display().to_string(), "obligations": [], "warnings": [],
                "errors": [{"severity": "error", "code": "E0000", "message": format!("{e:#}"), "span": null, "notes": []}]});
            println!("{}", serde_json::to_string_pretty(&v)?);
            return Ok(ExitCode::from(2));
        }
        Err(e) => return Err(e),
    };
    let spinner = progress();
    let checked = check_source_with(&src, opts);
    if let Some(s) = spinner {
        s.finish_and_clear();
    }
    let code = if checked.has_errors() {
        2
    } else if checked.report.as_ref().is_some_and(|r| r.refuted()) {
        1
    } else if checked.report.as_ref().is_some_and(|r| r.unknown()) {
        3
    } else {
        0
    };
    if let Some(report) = &checked.report {
        if let (Some(dir), Some((model, _))) = (witness, &checked.model) {
            write_witnesses(dir, model, report.obligations.iter().flat_map(|o| &o.discharge.witnesses))?;
        }
        if let Some(dir) = emit_smt {
            write_smt(dir, &name, &report.smt)?;
        }
    }
    match format {
        Format::Text => print_text(&name, &src, &checked, quiet),
        Format::Json => println!("{}", serde_json::to_string_pretty(&check_json(&name, &src, &checked))?),
        Format::Junit => print!("{}", junit(&name, &src, &checked)),
    }
    Ok(ExitCode::from(code))
}

/// A spinner on a terminal once the run passes one second.
fn progress() -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::hidden();
    let shown = bar.clone();
    std::thread::spawn(move || {
        std::thread::sleep(Duration::from_secs(1));
        if !shown.is_finished() {
            shown.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            shown.set_message("discharging obligations");
            shown.enable_steady_tick(Duration::from_millis(120));
        }
    });
    Some(bar)
}

/// One trace CSV per witness, readable by `sortie run --trace`.
fn write_witnesses<'a>(
    dir: &Path,
    model: &sortie::model::Model,
    witnesses: impl Iterator<Item = &'a Witness>,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let net = &model.dbn;
    let observed = net.observed();
    for w in witnesses {
        let mut text = String::from("t");
        for &v in &observed {
            text.push(',');
            text.push_str(&net.vars[v].name);
        }
        text.push('\n');
        for (t, ev) in w.trace.iter().enumerate() {
            text.push_str(&t.to_string());
            for &v in &observed {
                text.push(',');
                if let Some(s) = ev[v] {
                    text.push_str(&net.vars[v].states[s as usize]);
                }
            }
            text.push('\n');
        }
        crate::files::write_atomic(&dir.join(format!("{}.csv", w.name.replace(':', "."))), text.as_bytes())?;
    }
    Ok(())
}

fn write_smt(dir: &Path, name: &str, queries: &[sortie::obligations::SmtQuery]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for q in queries {
        let expected = if q.sat { "sat" } else { "unsat" };
        let text = format!("; sortie check {name}: query {}\n; expected: {expected}\n{}", q.name, q.text);
        crate::files::write_atomic(&dir.join(format!("{}.smt2", q.name.replace(':', "."))), text.as_bytes())?;
    }
    Ok(())
}

fn xml_escape(s: &str) -> String {
    sortie::escape::xml(s)
}

/// JUnit XML: one testsuite, one testcase per obligation; refuted = failure (with the
/// counterexample), an unknown safety claim = failure of type `unknown`, any other unknown =
/// skipped; a spec that does not validate is one error.
fn junit(name: &str, src: &str, checked: &Checked) -> String {
    let obligations: &[Obligation] = checked.report.as_ref().map_or(&[], |r| &r.obligations);
    let count = |s: Status| obligations.iter().filter(|o| o.status == s).count();
    let unknown_safety = obligations.iter().filter(|o| o.status == Status::Unknown && o.kind.is_safety()).count();
    let errors: Vec<&Diagnostic> = checked.diagnostics.iter().filter(|d| d.is_error()).collect();
    let time: f64 = obligations.iter().map(|o| o.discharge.elapsed_ms).sum::<f64>() / 1e3;
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites>\n");
    out += &format!(
        "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{}\" errors=\"{}\" skipped=\"{}\" time=\"{time:.3}\">\n",
        xml_escape(name),
        obligations.len() + usize::from(!errors.is_empty()),
        count(Status::Refuted) + unknown_safety,
        usize::from(!errors.is_empty()),
        count(Status::Unknown) - unknown_safety
    );
    if !errors.is_empty() {
        let text = render_with(name, src, &checked.diagnostics, false);
        out += &format!(
            "    <testcase classname=\"spec\" name=\"parse\"><error message=\"{}\">{}</error></testcase>\n",
            xml_escape(&errors[0].message),
            xml_escape(&text)
        );
    }
    for o in obligations {
        let (line, col) = line_col(src, o.span.start);
        out += &format!(
            "    <testcase classname=\"{}\" name=\"{}\" file=\"{}\" line=\"{line}\" time=\"{:.6}\"",
            o.kind.name(),
            xml_escape(&o.id),
            xml_escape(name),
            o.discharge.elapsed_ms / 1e3
        );
        match o.status {
            Status::Proved => out += "/>\n",
            Status::Refuted => {
                let cex = o.counterexample.as_ref().map_or(String::new(), |c| c.to_string());
                out += &format!(
                    ">\n      <failure message=\"{}\">{name}:{line}:{col}: {}\n{}</failure>\n    </testcase>\n",
                    xml_escape(&o.message),
                    xml_escape(&o.message),
                    xml_escape(&cex)
                );
            }
            // An undecided safety claim fails the suite (a CI gate must not pass it);
            // other undecided claims are skipped.
            Status::Unknown if o.kind.is_safety() => {
                out += &format!(
                    ">\n      <failure type=\"unknown\" message=\"unknown: {}\">{name}:{line}:{col}: not decided: {}</failure>\n    </testcase>\n",
                    xml_escape(&o.message),
                    xml_escape(&o.message)
                );
            }
            Status::Unknown => {
                out +=
                    &format!(">\n      <skipped message=\"unknown: {}\"/>\n    </testcase>\n", xml_escape(&o.message));
            }
        }
    }
    out += "  </testsuite>\n</testsuites>\n";
    out
}

pub(crate) fn print_text(name: &str, src: &str, checked: &Checked, quiet: bool) {
    let color = color();
    if !checked.diagnostics.is_empty() {
        eprint!("{}", render_with(name, src, &checked.diagnostics, color));
    }
    let Some(report) = &checked.report else {
        let n = checked.diagnostics.iter().filter(|d| d.is_error()).count();
        eprintln!("{name}: {n} error(s); the spec does not parse or validate");
        return;
    };
    if !report.warnings.is_empty() {
        eprint!("{}", render_with(name, src, &report.warnings, color));
    }
    for o in report.obligations.iter().filter(|o| !quiet || o.status != Status::Proved) {
        let (line, col) = line_col(src, o.span.start);
        let how = match o.discharge.backend {
            Some(b) => format!(
                "  [{} {:.1} ms, size {}{}]",
                b.name(),
                o.discharge.elapsed_ms,
                o.discharge.query_size,
                o.discharge.robustness.as_ref().map_or(String::new(), |r| format!(", robust to {:.3e}", r.epsilon))
            ),
            None => String::new(),
        };
        println!("{:<8} {:<44} {name}:{line}:{col}  {}{how}", o.status.name(), o.id, o.message);
    }
    let refuted = refutations(report);
    if !refuted.is_empty() {
        eprint!("{}", render_with(name, src, &refuted, color));
    }
    let count = |s: Status| report.obligations.iter().filter(|o| o.status == s).count();
    println!(
        "{name}: {} obligations, {} proved, {} refuted, {} unknown",
        report.obligations.len(),
        count(Status::Proved),
        count(Status::Refuted),
        count(Status::Unknown)
    );
}

fn check_json(name: &str, src: &str, checked: &Checked) -> serde_json::Value {
    let pos = |start: u32| {
        let (line, col) = line_col(src, start);
        json!({"line": line, "col": col})
    };
    let diag = |d: &Diagnostic| {
        json!({
            "severity": if d.severity == Severity::Error { "error" } else { "warning" },
            "code": d.code,
            "message": d.message,
            "span": pos(d.primary_span().start),
            "notes": d.notes,
        })
    };
    let mut warnings: Vec<_> = checked.diagnostics.iter().filter(|d| !d.is_error()).map(diag).collect();
    let errors: Vec<_> = checked.diagnostics.iter().filter(|d| d.is_error()).map(diag).collect();
    let obligations: Vec<_> = checked
        .report
        .iter()
        .flat_map(|r| {
            warnings.extend(r.warnings.iter().map(diag));
            r.obligations.iter()
        })
        .map(|o| {
            let mut v = json!({"id": o.id, "kind": o.kind.name(), "status": o.status.name(), "message": o.message, "span": pos(o.span.start)});
            if let Some(c) = &o.counterexample {
                v["counterexample"] = c.clone();
            }
            if let Some(b) = o.discharge.backend {
                v["engine"] = json!(b.name());
                v["elapsed_ms"] = json!(o.discharge.elapsed_ms);
                v["query_size"] = json!(o.discharge.query_size);
            }
            if let Some(r) = &o.discharge.robustness {
                v["robustness"] = json!({"epsilon": r.epsilon, "note": r.note});
            }
            v
        })
        .collect();
    json!({"spec": name, "obligations": obligations, "errors": errors, "warnings": warnings})
}
