//! Renders diagnostics as text with `file:line:col`, a caret snippet and notes.

use super::diag::{Diagnostic, Severity};
use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term::{self, termcolor};

/// Renders diagnostics for `src` (named `path`) without colour, for terminals and golden tests.
pub fn render(path: &str, src: &str, diags: &[Diagnostic]) -> String {
    render_with(path, src, diags, false)
}

/// Renders with ANSI colours when `color` is set.
pub fn render_with(path: &str, src: &str, diags: &[Diagnostic], color: bool) -> String {
    let file = SimpleFile::new(path, src);
    let config = term::Config::default();
    let mut out: Vec<u8> = Vec::new();
    for d in diags {
        let cd = to_codespan(d, src.len());
        // Writing into a Vec cannot fail; an emit error would only come from a bad span, which
        // `to_codespan` clamps away.
        if color {
            let mut w = termcolor::Ansi::new(&mut out);
            let _ = term::emit(&mut w, &config, &file, &cd);
        } else {
            let mut w = termcolor::NoColor::new(&mut out);
            let _ = term::emit(&mut w, &config, &file, &cd);
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn to_codespan(d: &Diagnostic, len: usize) -> cs::Diagnostic<()> {
    let sev = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
    };
    let labels = d
        .labels
        .iter()
        .map(|l| {
            let start = (l.span.start as usize).min(len);
            let end = (l.span.end as usize).clamp(start, len);
            let style = if l.primary { cs::LabelStyle::Primary } else { cs::LabelStyle::Secondary };
            cs::Label::new(style, (), start..end).with_message(l.message.clone())
        })
        .collect();
    cs::Diagnostic::new(sev)
        .with_code(d.code)
        .with_message(d.message.clone())
        .with_labels(labels)
        .with_notes(d.notes.clone())
}
