//! Evidence traces: CSV with a header `t,<observed variable>...`, one row per slice. A
//! cell holds a state name; an empty cell means unobserved. Rows are read one at a time,
//! so a trace of any length runs in constant memory.
//!
//! A column whose header starts with `@` is a note (the flight log's decision, commands and
//! timing): its cells are free text without commas, and skipped.
//!
//! Strict by design, since a skipped or misread cell would silently change the flight's
//! decisions: the first column is `t` and counts slices from 0 without gaps, every row has
//! one cell per header column, names are exact (no quoting: variable and state names are
//! identifiers), and only observed variables (the DBN's sensors and sources, the MCDM's
//! external factors) may appear.

use crate::model::{Network, VarKind};
use crate::spec::codes;
use crate::spec::diag::Diagnostic;
use crate::spec::span::Span;

/// A trace error at a byte span of the trace file (rendered with line, column and caret).
pub type TraceError = Diagnostic;

fn err(start: usize, end: usize, message: String, label: &str) -> TraceError {
    Diagnostic::error(codes::T0001, message, Span { start: start as u32, end: end.max(start) as u32 }, label)
}

/// Splits a line (starting at byte `at` of the file) into trimmed cells with their spans.
fn cells(line: &str, at: usize) -> Vec<(&str, usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for piece in line.split(',') {
        let lead = piece.len() - piece.trim_start().len();
        let cell = piece.trim();
        let s = at + start + lead;
        out.push((cell, s, s + cell.len()));
        start += piece.len() + 1;
    }
    out
}

/// A trace column: a DBN variable or an MCDM variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Column {
    /// Index into the DBN's variables.
    Dbn(usize),
    /// Index into the MCDM's variables.
    Mcdm(usize),
    /// A note (a header starting with `@`, as `onboard`'s flight log writes them): read
    /// past, never evidence.
    Note,
}

/// A trace being read, row by row.
pub struct TraceReader<'s> {
    src: &'s str,
    lines: std::iter::Peekable<LineIter<'s>>,
    columns: Vec<Column>,
    header_end: usize,
    next_t: u64,
    /// Flight logs for learning: hidden variables may have columns (labels), and `t` may
    /// go back to 0, which starts the next flight.
    labelled: bool,
}

/// Lines with their byte offsets, `\r\n` or `\n` terminated.
#[derive(Clone)]
pub struct LineIter<'s> {
    src: &'s str,
    at: usize,
}

impl<'s> Iterator for LineIter<'s> {
    type Item = (usize, &'s str);
    fn next(&mut self) -> Option<(usize, &'s str)> {
        if self.at >= self.src.len() {
            return None;
        }
        let rest = &self.src[self.at..];
        let len = rest.find('\n').unwrap_or(rest.len());
        let line = rest[..len].strip_suffix('\r').unwrap_or(&rest[..len]);
        let start = self.at;
        self.at += len + 1;
        Some((start, line))
    }
}

impl<'s> TraceReader<'s> {
    /// Reads and checks the header against `net` (and the MCDM, whose external factors a
    /// trace may observe too).
    pub fn new(net: &Network, mcdm: Option<&Network>, src: &'s str) -> Result<TraceReader<'s>, TraceError> {
        Self::open(net, mcdm, src, false)
    }

    /// A flight log for learning: as `new`, but any DBN variable may have a column (a
    /// hidden variable's column holds labels), and a row with `t` = 0 starts a new flight.
    pub fn labelled(net: &Network, mcdm: Option<&Network>, src: &'s str) -> Result<TraceReader<'s>, TraceError> {
        Self::open(net, mcdm, src, true)
    }

    fn open(
        net: &Network,
        mcdm: Option<&Network>,
        src: &'s str,
        labelled: bool,
    ) -> Result<TraceReader<'s>, TraceError> {
        let mut lines = LineIter { src, at: 0 }.peekable();
        let Some((at, header)) = lines.next() else {
            return Err(err(0, 0, "the trace is empty; expected a header `t,<observed variable>,...`".into(), "here"));
        };
        let cols = cells(header, at);
        if header.contains('"') {
            let q = at + header.find('"').unwrap_or(0);
            return Err(err(q, q + 1, "quoted cells are not supported: names are identifiers".into(), "quote"));
        }
        let (first, s, e) = cols[0];
        if first != "t" {
            return Err(err(s, e, format!("the first column must be `t`, found `{first}`"), "expected `t`"));
        }
        let mut columns = Vec::new();
        for &(name, s, e) in &cols[1..] {
            if name.starts_with('@') {
                columns.push(Column::Note);
                continue;
            }
            let external = mcdm.and_then(|m| m.var_index(name).filter(|&v| m.vars[v].kind == VarKind::External));
            let column = match (net.var_index(name), external) {
                (Some(v), _) => {
                    if !labelled && !matches!(net.vars[v].kind, VarKind::Sensor | VarKind::Source) {
                        let kind = net.vars[v].kind.keyword();
                        let message =
                            format!("`{name}` is not observed (a {kind} variable); a trace holds sensors and sources");
                        return Err(err(s, e, message, "hidden variable"));
                    }
                    Column::Dbn(v)
                }
                (None, Some(v)) => Column::Mcdm(v),
                (None, None) => {
                    let mut observed: Vec<&str> = if labelled {
                        net.vars.iter().map(|v| v.name.as_str()).collect()
                    } else {
                        net.observed().iter().map(|&v| net.vars[v].name.as_str()).collect()
                    };
                    if let Some(m) = mcdm {
                        observed.extend(m.vars.iter().filter(|v| v.kind == VarKind::External).map(|v| v.name.as_str()));
                    }
                    let which = if labelled { "variables" } else { "observed variables" };
                    return Err(err(s, e, format!("unknown variable `{name}`"), "not in the network")
                        .with_note(format!("{which}: {}", observed.join(", "))));
                }
            };
            if columns.contains(&column) {
                return Err(err(s, e, format!("`{name}` has two columns"), "repeated"));
            }
            columns.push(column);
        }
        Ok(TraceReader { src, lines, columns, header_end: at + header.len(), next_t: 0, labelled })
    }

    /// The observed variables, in column order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// Reads the next row into `evidence` (one entry per DBN variable) and `mcdm_evidence`
    /// (one per MCDM variable); variables without a column are left unobserved. Returns
    /// the row's `t`, or `None` at the end.
    pub fn next_row(
        &mut self,
        net: &Network,
        mcdm: Option<&Network>,
        evidence: &mut [Option<u16>],
        mcdm_evidence: &mut [Option<u16>],
    ) -> Option<Result<u64, TraceError>> {
        let Some((at, line)) = self.lines.next() else {
            if self.next_t == 0 {
                let end = self.header_end;
                return Some(Err(err(end, end, "the trace has a header but no slices".into(), "after this")));
            }
            return None;
        };
        if line.trim().is_empty() {
            // Only trailing blank lines end the trace; a blank line in the middle is an error.
            if self.lines.clone().all(|(_, l)| l.trim().is_empty()) {
                if self.next_t == 0 {
                    let end = self.header_end;
                    return Some(Err(err(end, end, "the trace has a header but no slices".into(), "after this")));
                }
                return None;
            }
            return Some(Err(err(at, at, "blank line inside the trace".into(), "here")));
        }
        Some(self.parse_row(net, mcdm, at, line, evidence, mcdm_evidence))
    }

    fn parse_row(
        &mut self,
        net: &Network,
        mcdm: Option<&Network>,
        at: usize,
        line: &str,
        ev: &mut [Option<u16>],
        mcdm_ev: &mut [Option<u16>],
    ) -> Result<u64, TraceError> {
        if let Some(q) = line.find('"') {
            return Err(err(
                at + q,
                at + q + 1,
                "quoted cells are not supported: names are identifiers".into(),
                "quote",
            ));
        }
        let cols = cells(line, at);
        if cols.len() != self.columns.len() + 1 {
            let end = at + line.len();
            return Err(err(
                at,
                end,
                format!("{} cells, the header has {}", cols.len(), self.columns.len() + 1),
                "this row",
            ));
        }
        let (t, s, e) = cols[0];
        // Exactly the decimal digits of the slice index: no sign, no leading zeros.
        if self.labelled && t == "0" {
            self.next_t = 0;
        }
        if t != self.next_t.to_string() {
            let (expected, label) = if self.labelled && self.next_t > 0 {
                (format!("expected t = {} (or 0 to start the next flight)", self.next_t), "slices count from 0 by 1")
            } else {
                (format!("expected t = {}", self.next_t), "slices count from 0 by 1")
            };
            return Err(err(s, e, format!("{expected}, found `{t}`"), label));
        }
        ev.iter_mut().chain(mcdm_ev.iter_mut()).for_each(|x| *x = None);
        for (&col, &(cell, s, e)) in self.columns.iter().zip(&cols[1..]) {
            if cell.is_empty() {
                continue;
            }
            let (var, slot) = match (col, mcdm) {
                (Column::Dbn(v), _) => (&net.vars[v], ev.get_mut(v)),
                (Column::Mcdm(v), Some(m)) => (&m.vars[v], mcdm_ev.get_mut(v)),
                (Column::Mcdm(_), None) | (Column::Note, _) => continue,
            };
            let Some(k) = var.states.iter().position(|x| x == cell) else {
                return Err(err(s, e, format!("`{cell}` is not a state of `{}`", var.name), "unknown state")
                    .with_note(format!("states of `{}`: {}", var.name, var.states.join(", "))));
            };
            if let Some(slot) = slot {
                *slot = Some(k as u16);
            }
        }
        self.next_t += 1;
        Ok(self.next_t - 1)
    }

    /// The source text (for rendering errors).
    pub fn source(&self) -> &'s str {
        self.src
    }
}

/// Writes a trace header for `columns`.
pub fn header(net: &Network, columns: &[usize]) -> String {
    let mut s = String::from("t");
    for &v in columns {
        s.push(',');
        s.push_str(&net.vars[v].name);
    }
    s
}
