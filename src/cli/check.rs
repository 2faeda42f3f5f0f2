//! `sortie check`: the obligations of a spec as text, JSON or JUnit XML; witness traces
//! and SMT-LIB2 queries written to directories.

use crate::{CheckFormat as Format, color, read};
use anyhow::{Context, Result};
use serde_json::json;
use sortie::obligations::region::{Region, RegionVerdict};
use sortie::obligations::{Obligation, Options, Status, Witness};
use sortie::pipeline::{Checked, check_source_with, refutations};
use sortie::spec::codes;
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
    Ok(Options { core_report: Some((report.figures(), path.display().to_string())), ..opts })
}

/// `sortie check SPEC`.
pub fn check(
    path: &Path,
    format: Format,
    quiet: bool,
    opts: &Options,
    witness: Option<&Path>,
    emit_smt: Option<&Path>,
    uncertainty: Option<&Path>,
) -> Result<ExitCode> {
    for dir in witness.iter().chain(emit_smt.iter()) {
        crate::files::check_output(dir, &[path])?;
    }
    let region_report = match uncertainty {
        Some(p) => {
            let text = read(p)?;
            let v: serde_json::Value =
                serde_json::from_str(&text).with_context(|| format!("{}: not a JSON report", p.display()))?;
            Some((p, v))
        }
        None => None,
    };
    let (src, name) = match read_any(path) {
        Ok(src) => src,
        // JSON readers get JSON even when the file cannot be read.
        Err(e) if format == Format::Json => {
            let v = json!({"spec": path.display().to_string(), "obligations": [], "warnings": [],
                "errors": [{"severity": "error", "code": codes::E0000, "message": format!("{e:#}"), "span": null, "notes": []}]});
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
    let region = match (&region_report, &checked.model, &checked.report) {
        (Some((p, v)), Some((model, spans)), Some(report)) => {
            let r = Region::from_report(&model.dbn, v).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
            Some(sortie::obligations::region::verdicts(model, spans, report, &r))
        }
        (Some(_), None, _) if !checked.has_errors() => {
            anyhow::bail!("--uncertainty needs a mission spec: a network file has no decision claims")
        }
        _ => None,
    };
    let region = region.as_deref();
    let code = exit_code(&checked, region);
    if let Some(report) = &checked.report {
        if let (Some(dir), Some((model, _))) = (witness, &checked.model) {
            write_witnesses(dir, model, report.obligations.iter().flat_map(|o| &o.discharge.witnesses))?;
        }
        if let Some(dir) = emit_smt {
            write_smt(dir, &name, &report.smt)?;
        }
    }
    match format {
        Format::Text => print_text(&name, &src, &checked, quiet, region),
        Format::Json => println!("{}", serde_json::to_string_pretty(&check_json(&name, &src, &checked, region))?),
        Format::Junit => print!("{}", junit(&name, &src, &checked, region)),
    }
    Ok(ExitCode::from(code))
}

/// A spec, or a BIF or XDSL network as the network file `sortie import` writes: (text, name).
fn read_any(path: &Path) -> Result<(String, String)> {
    let source = crate::interop::read_source(path)?;
    if source.kind == sortie::interop::FileKind::Mission {
        return Ok((source.text, path.display().to_string()));
    }
    let imported = crate::interop::import(&source)?;
    Ok((sortie::interop::spec_text(&imported, &source.name, false), format!("{} (as imported)", source.name)))
}

/// 2: the spec does not validate; 1: a claim (or its region verdict) is refuted; 3: one is
/// unknown; 0: every one proved.
fn exit_code(checked: &Checked, region: Option<&[RegionVerdict]>) -> u8 {
    let any = |s: Status| {
        checked.report.as_ref().is_some_and(|r| r.obligations.iter().any(|o| o.status == s))
            || region.is_some_and(|r| r.iter().any(|v| v.status == s))
    };
    if checked.has_errors() {
        2
    } else if any(Status::Refuted) {
        1
    } else if any(Status::Unknown) {
        3
    } else {
        0
    }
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

/// The obligations, each followed by its verdict over the region with --uncertainty (a
/// test case `ID (region)`).
fn with_region(checked: &Checked, region: Option<&[RegionVerdict]>) -> Vec<Obligation> {
    let point: &[Obligation] = checked.report.as_ref().map_or(&[], |r| &r.obligations);
    let Some(verdicts) = region else { return point.to_vec() };
    point
        .iter()
        .zip(verdicts)
        .flat_map(|(o, v)| {
            let r = Obligation {
                id: format!("{} (region)", o.id),
                status: v.status,
                message: v.message.clone(),
                counterexample: v.witness.clone(),
                discharge: sortie::obligations::Discharge::default(),
                ..o.clone()
            };
            [o.clone(), r]
        })
        .collect()
}

/// JUnit XML: one testsuite, one testcase per obligation; refuted = failure (with the
/// counterexample), an unknown safety claim = failure of type `unknown`, any other unknown =
/// skipped; a spec that does not validate is one error.
fn junit(name: &str, src: &str, checked: &Checked, region: Option<&[RegionVerdict]>) -> String {
    let obligations = with_region(checked, region);
    let obligations = obligations.as_slice();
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

pub(crate) fn print_text(name: &str, src: &str, checked: &Checked, quiet: bool, region: Option<&[RegionVerdict]>) {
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
    for (k, o) in report.obligations.iter().enumerate() {
        let verdict = region.and_then(|r| r.get(k));
        if quiet && o.status == Status::Proved && verdict.is_none_or(|v| v.status == Status::Proved) {
            continue;
        }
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
        let id = crate::report::padded(&o.id, 44);
        println!("{:<8} {id} {name}:{line}:{col}  {}{how}", o.status.name(), o.message);
        if let Some(v) = verdict {
            println!("{:<8} {:<44} {}", "", format!("region: {}", v.status.name()), v.message);
        }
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
    if let Some(r) = region {
        let count = |s: Status| r.iter().filter(|v| v.status == s).count();
        println!(
            "{name}: over the credible region: {} proved, {} refuted, {} unknown",
            count(Status::Proved),
            count(Status::Refuted),
            count(Status::Unknown)
        );
    }
}

fn check_json(name: &str, src: &str, checked: &Checked, region: Option<&[RegionVerdict]>) -> serde_json::Value {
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
        .enumerate()
        .map(|(k, o)| {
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
            if let (Some(r), Some((model, _))) = (region.and_then(|r| r.get(k)), &checked.model) {
                let rows: Vec<String> =
                    r.rows.iter().map(|&key| sortie::obligations::region::row_name(&model.dbn, key)).collect();
                v["region"] = json!({"status": r.status.name(), "message": r.message, "rows": rows});
                if let Some(w) = &r.witness {
                    v["region"]["witness"] = w.clone();
                }
            }
            v
        })
        .collect();
    json!({"spec": name, "obligations": obligations, "errors": errors, "warnings": warnings})
}
