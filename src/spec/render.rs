//! Renders diagnostics as text with `file:line:col`, a caret snippet and notes.

use super::diag::{Diagnostic, Severity};
use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::{Error, Files, SimpleFile};
use std::ops::Range;

/// Sources above this size are rendered from a window around each diagnostic, so a
/// located error in a 1 GiB trace costs the window, not a table of every line start.
const WINDOW_ABOVE: usize = 1 << 20;

/// The part of a source around some diagnostics, with line numbers as in the whole.
struct Window<'a> {
    file: SimpleFile<&'a str, &'a str>,
    first_line: usize,
}

impl<'a> Files<'a> for Window<'a> {
    type FileId = ();
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, (): ()) -> Result<&'a str, Error> {
        Ok(self.file.name())
    }
    fn source(&'a self, (): ()) -> Result<&'a str, Error> {
        Ok(self.file.source())
    }
    fn line_index(&'a self, (): (), byte_index: usize) -> Result<usize, Error> {
        Files::line_index(&self.file, (), byte_index)
    }
    fn line_number(&'a self, (): (), line_index: usize) -> Result<usize, Error> {
        Ok(self.first_line + line_index + 1)
    }
    fn line_range(&'a self, (): (), line_index: usize) -> Result<Range<usize>, Error> {
        Files::line_range(&self.file, (), line_index)
    }
}

/// The window of `src` that holds every label of `d` (whole lines), and its byte offset.
fn window<'s>(src: &'s str, d: &Diagnostic) -> (&'s str, usize) {
    let lo = d.labels.iter().map(|l| (l.span.start as usize).min(src.len())).min().unwrap_or(0);
    let hi = d.labels.iter().map(|l| (l.span.end as usize).min(src.len())).max().unwrap_or(0).max(lo);
    let start = src[..lo].rfind('\n').map_or(0, |k| k + 1);
    let end = src[hi..].find('\n').map_or(src.len(), |k| hi + k + 1);
    (&src[start..end], start)
}
use codespan_reporting::term::{self, termcolor};

/// Renders diagnostics for `src` (named `path`) without colour, for terminals and golden tests.
pub fn render(path: &str, src: &str, diags: &[Diagnostic]) -> String {
    render_with(path, src, diags, false)
}

/// Renders with ANSI colours when `color` is set.
pub fn render_with(path: &str, src: &str, diags: &[Diagnostic], color: bool) -> String {
    let config = term::Config::default();
    let mut out: Vec<u8> = Vec::new();
    let whole = (src.len() <= WINDOW_ABOVE).then(|| SimpleFile::new(path, src));
    for d in diags {
        // Writing into a Vec cannot fail; an emit error would only come from a bad span, which
        // `to_codespan` clamps away.
        let mut emit = |files: &dyn Fn(&mut dyn termcolor::WriteColor)| {
            if color {
                files(&mut termcolor::Ansi::new(&mut out));
            } else {
                files(&mut termcolor::NoColor::new(&mut out));
            }
        };
        match &whole {
            Some(file) => {
                let cd = to_codespan(d, src.len(), 0);
                emit(&|w| {
                    let _ = term::emit(w, &config, file, &cd);
                });
            }
            None => {
                let (text, base) = window(src, d);
                let first_line = src.as_bytes()[..base].iter().filter(|&&b| b == b'\n').count();
                let file = Window { file: SimpleFile::new(path, text), first_line };
                let cd = to_codespan(d, text.len(), base);
                emit(&|w| {
                    let _ = term::emit(w, &config, &file, &cd);
                });
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The diagnostic with its spans moved back by `base` and clamped to `len`.
fn to_codespan(d: &Diagnostic, len: usize, base: usize) -> cs::Diagnostic<()> {
    let sev = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
    };
    let labels = d
        .labels
        .iter()
        .map(|l| {
            let start = (l.span.start as usize).saturating_sub(base).min(len);
            let end = (l.span.end as usize).saturating_sub(base).clamp(start, len);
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
