//! Flight logs as learning reads them: `run`-style traces whose columns may also hold
//! labels of hidden variables, one flight per run of `t` from 0 (a file may hold several).
//! Every row is checked when the file is read, so an error names its file, line and column
//! before any arithmetic starts.

use crate::engine::trace::{TraceError, TraceReader};
use crate::model::Network;

/// One flight: per slice, one evidence entry per DBN variable (`None` = missing).
#[derive(Clone, Debug, PartialEq)]
pub struct Flight {
    /// Index of the file it came from.
    pub file: usize,
    /// Byte offset of each slice's row in that file (for located errors).
    pub rows: Vec<u32>,
    /// Slice-major evidence: `evidence[t * n_vars + v]`.
    pub evidence: Vec<Option<u16>>,
}

impl Flight {
    /// Number of slices.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the flight has no slice (never true of a flight read from a file).
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Slice `t`'s evidence.
    pub fn slice(&self, t: usize, n_vars: usize) -> &[Option<u16>] {
        &self.evidence[t * n_vars..(t + 1) * n_vars]
    }
}

/// All flights of all data files.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Data {
    /// Variables per slice.
    pub n_vars: usize,
    /// Per variable, whether some file has a column for it.
    pub has_column: Vec<bool>,
    /// The flights, in file order.
    pub flights: Vec<Flight>,
}

impl Data {
    /// An empty data set for `net`.
    pub fn new(net: &Network) -> Data {
        Data { n_vars: net.vars.len(), has_column: vec![false; net.vars.len()], flights: Vec::new() }
    }

    /// Reads one file's flights (`file` is its index, for errors). MCDM external columns are
    /// accepted (a `run` trace may hold them) and not used.
    pub fn read(&mut self, net: &Network, mcdm: Option<&Network>, file: usize, src: &str) -> Result<(), TraceError> {
        let mut reader = TraceReader::labelled(net, mcdm, src)?;
        for c in reader.columns() {
            if let crate::engine::trace::Column::Dbn(v) = *c {
                self.has_column[v] = true;
            }
        }
        let mut ev = vec![None; self.n_vars];
        let mut mcdm_ev = vec![None; mcdm.map_or(0, |m| m.vars.len())];
        let mut at = row_offsets(src);
        let mut current: Option<Flight> = None;
        while let Some(row) = reader.next_row(net, mcdm, &mut ev, &mut mcdm_ev) {
            let t = row?;
            let offset = at.next().unwrap_or(0);
            if t == 0 {
                self.flights.extend(current.take());
            }
            let f = current.get_or_insert_with(|| Flight { file, rows: Vec::new(), evidence: Vec::new() });
            f.rows.push(offset);
            f.evidence.extend_from_slice(&ev);
        }
        self.flights.extend(current);
        Ok(())
    }

    /// Total slices.
    pub fn slices(&self) -> usize {
        self.flights.iter().map(Flight::len).sum()
    }
}

/// Byte offsets of the data rows (every non-blank line after the header), in order: the
/// reader accepts blank lines only at the end, so the k-th row read is the k-th here.
fn row_offsets(src: &str) -> impl Iterator<Item = u32> + '_ {
    let mut at = 0usize;
    src.split_inclusive('\n')
        .map(move |line| {
            let start = at;
            at += line.len();
            (start, line)
        })
        .skip(1)
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(start, _)| start as u32)
}
