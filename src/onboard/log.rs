//! The flight log: a trace (`run --trace` replays it, `learn` reads it) whose columns after
//! the observed variables are notes, named `@...`, that traces skip: the decision, the
//! placement, the commands and their answers, and the slice's timing.

use super::SliceRecord;
use crate::model::Network;
use std::io::Write;

/// The note columns, in order.
pub const NOTES: &[&str] = &["@scenario", "@placement", "@command", "@late_us", "@cost_us", "@overrun"];

/// Writes one row per slice.
pub struct FlightLog<W: Write> {
    out: W,
    columns: Vec<usize>,
}

impl<W: Write> FlightLog<W> {
    /// A log of every sensor and source of `net`, its header written.
    pub fn new(mut out: W, net: &Network) -> std::io::Result<FlightLog<W>> {
        let columns = net.observed();
        let mut header = crate::engine::trace::header(net, &columns);
        for n in NOTES {
            header.push(',');
            header.push_str(n);
        }
        writeln!(out, "{header}")?;
        Ok(FlightLog { out, columns })
    }

    /// The slice's row (flushed, so a crash loses at most the slice in progress).
    pub fn row(&mut self, net: &Network, r: &SliceRecord) -> std::io::Result<()> {
        let mut line = r.t.to_string();
        for &v in &self.columns {
            line.push(',');
            if let Some(s) = r.evidence[v] {
                line.push_str(&net.vars[v].states[s as usize]);
            }
        }
        // Notes hold no commas: a cell's events are joined with `; `.
        let events: Vec<String> = r.events.iter().map(|e| e.to_string().replace(',', ";")).collect();
        let scenario = r.scenario.clone().unwrap_or_default();
        let placement = r.placement.clone().unwrap_or_default().replace(',', ";");
        let cells = [
            scenario,
            placement,
            events.join("; "),
            r.late_us.to_string(),
            r.cost_us.to_string(),
            (if r.overrun { "yes" } else { "" }).to_string(),
        ];
        for c in cells {
            line.push(',');
            line.push_str(&c);
        }
        writeln!(self.out, "{line}")?;
        self.out.flush()
    }
}
