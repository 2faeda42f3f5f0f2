//! Synthesis figures of the generated Verilog: yosys `synth_xilinx -family xc7` and its
//! cell statistics, counted in the device's units (LUTs including those used as
//! distributed RAM, flip-flops, DSP48E1 slices, 18 Kb block RAMs).

use std::path::Path;
use std::process::Command;

/// Resources of a synthesised core.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Resources {
    /// LUTs: logic (LUT1..LUT6) plus LUTs used as distributed RAM or shift registers.
    pub lut: u64,
    /// Flip-flops.
    pub ff: u64,
    /// DSP48E1 slices.
    pub dsp: u64,
    /// 18 Kb block RAMs (a RAMB36E1 counts two).
    pub bram18: u64,
}

/// The figures of a synthesis report (`synth_report.txt`, written by `sortie fpga --synth`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Report {
    /// The resources.
    pub resources: Resources,
    /// Cycles a slice (the nominal one).
    pub cycles: u64,
}

/// Why a synthesis report could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReportError {
    /// A line is not `key number`.
    Malformed {
        /// 1-based line number.
        line: usize,
    },
    /// A figure the reservation needs is absent.
    Missing(&'static str),
}

impl std::fmt::Display for ReportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReportError::Malformed { line } => write!(f, "line {line}: expected `key value` (e.g. `lut 2538`)"),
            ReportError::Missing(key) => write!(f, "the report has no `{key}` line"),
        }
    }
}

impl std::error::Error for ReportError {}

impl Report {
    /// The figures the model reserves.
    pub fn figures(&self) -> crate::model::CoreSynthesis {
        let r = &self.resources;
        crate::model::CoreSynthesis { lut: r.lut, ff: r.ff, dsp: r.dsp, bram18: r.bram18, cycles: self.cycles }
    }

    /// Reads a report: `#` comments, then `key value` lines (`lut`, `ff`, `dsp`, `bram18`,
    /// `cycles` are needed; others, like `clock_mhz`, are read past).
    pub fn parse(text: &str) -> Result<Report, ReportError> {
        let mut got = std::collections::BTreeMap::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut words = line.split_whitespace();
            let (Some(key), Some(value), None) = (words.next(), words.next(), words.next()) else {
                return Err(ReportError::Malformed { line: i + 1 });
            };
            if value.parse::<f64>().is_err() {
                return Err(ReportError::Malformed { line: i + 1 });
            }
            got.insert(key.to_string(), (i + 1, value));
        }
        // A figure the reservation needs is a whole number; `us_per_slice` and the like are not.
        let need = |key: &'static str| match got.get(key) {
            None => Err(ReportError::Missing(key)),
            Some(&(line, value)) => value.parse::<u64>().map_err(|_| ReportError::Malformed { line }),
        };
        Ok(Report {
            resources: Resources { lut: need("lut")?, ff: need("ff")?, dsp: need("dsp")?, bram18: need("bram18")? },
            cycles: need("cycles")?,
        })
    }

    /// The report's text (what `parse` reads back), headed by `header` comment lines.
    pub fn render(&self, header: &str, clock_mhz: f64) -> String {
        let r = &self.resources;
        let us = self.cycles as f64 / clock_mhz;
        format!(
            "{header}lut {}\nff {}\ndsp {}\nbram18 {}\ncycles {}\nclock_mhz {clock_mhz}\nus_per_slice {us:.2}\n",
            r.lut, r.ff, r.dsp, r.bram18, self.cycles
        )
    }
}

/// Why synthesis gave no figures.
#[derive(Debug)]
pub enum SynthError {
    /// yosys could not be run.
    Missing(std::io::Error),
    /// yosys failed; its log's tail.
    Failed(String),
}

impl std::error::Error for SynthError {}

impl std::fmt::Display for SynthError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SynthError::Missing(e) => write!(f, "cannot run `yosys` (apt-get install yosys): {e}"),
            SynthError::Failed(log) => write!(f, "yosys failed:\n{log}"),
        }
    }
}

/// LUTs each distributed-RAM or shift-register primitive occupies.
fn lut_cost(cell: &str) -> Option<u64> {
    Some(match cell {
        "LUT1" | "LUT2" | "LUT3" | "LUT4" | "LUT5" | "LUT6" => 1,
        "RAM64M" | "RAM32M" | "RAM128X1D" | "RAM256X1S" => 4,
        "RAM64X1D" | "RAM32X1D" | "RAM128X1S" => 2,
        "RAM64X1S" | "RAM32X1S" | "SRL16E" | "SRLC32E" => 1,
        _ => return None,
    })
}

/// The figures of a yosys `stat` report: its `design hierarchy` totals when the design has
/// submodules (each module's own section counts it once, however often it is instantiated).
pub fn parse_stat(stat: &str) -> Resources {
    let totals = stat.find("=== design hierarchy ===").map_or(stat, |at| &stat[at..]);
    let mut r = Resources::default();
    for line in totals.lines() {
        let mut words = line.split_whitespace();
        let (Some(cell), Some(n), None) = (words.next(), words.next(), words.next()) else { continue };
        let Ok(n) = n.parse::<u64>() else { continue };
        if let Some(cost) = lut_cost(cell) {
            r.lut += cost * n;
        } else if cell.starts_with("FD") {
            r.ff += n;
        } else if cell == "DSP48E1" {
            r.dsp += n;
        } else if cell == "RAMB18E1" {
            r.bram18 += n;
        } else if cell == "RAMB36E1" {
            r.bram18 += 2 * n;
        }
    }
    r
}

/// Synthesises `dir/decision_core.v` (with its `$readmemh` files beside it) for the
/// XC7 family: the `stat` report and its figures.
pub fn synthesise(dir: &Path) -> Result<(String, Resources), SynthError> {
    synthesise_watched(dir, |_| {})
}

/// `synthesise`, telling `started` yosys's process id once it runs (so a caller that is
/// interrupted can end it too).
pub fn synthesise_watched(dir: &Path, started: impl FnOnce(u32)) -> Result<(String, Resources), SynthError> {
    let script = "read_verilog decision_core.v; synth_xilinx -family xc7 -top decision_core; tee -q -o stat.txt stat";
    let child = Command::new("yosys")
        .args(["-q", "-p", script])
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(SynthError::Missing)?;
    started(child.id());
    let out = child.wait_with_output().map_err(SynthError::Missing)?;
    let stat = std::fs::read_to_string(dir.join("stat.txt")).unwrap_or_default();
    let _ = std::fs::remove_file(dir.join("stat.txt"));
    if !out.status.success() || stat.is_empty() {
        let log = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = log.lines().rev().take(20).collect();
        return Err(SynthError::Failed(tail.into_iter().rev().collect::<Vec<_>>().join("\n")));
    }
    let r = parse_stat(&stat);
    Ok((stat, r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hierarchical_report_is_counted_once_from_its_totals() {
        let stat = "=== bank ===\n   Number of cells: 2\n     RAMB36E1 2\n=== top ===\n     LUT6 10\n     DSP48E1 3\n     FDRE 4\n\
                    === design hierarchy ===\n     bank 2\n     LUT6 10\n     DSP48E1 3\n     FDRE 4\n     RAMB36E1 4\n";
        assert_eq!(parse_stat(stat), Resources { lut: 10, ff: 4, dsp: 3, bram18: 8 });
        let flat = "=== top ===\n     LUT2 5\n     RAM64M 2\n     RAMB18E1 1\n";
        assert_eq!(parse_stat(flat), Resources { lut: 13, ff: 0, dsp: 0, bram18: 1 });
    }

    #[test]
    fn a_report_reads_back_what_it_renders_and_names_what_is_missing() {
        let r = Report { resources: Resources { lut: 2538, ff: 1596, dsp: 24, bram18: 26 }, cycles: 541 };
        assert_eq!(Report::parse(&r.render("# made here\n", 100.0)), Ok(r));
        assert_eq!(Report::parse("lut 1\nff 2\ndsp 3\nbram18 4\n"), Err(ReportError::Missing("cycles")));
        assert_eq!(Report::parse("lut 1\nff two\n"), Err(ReportError::Malformed { line: 2 }));
        assert_eq!(
            Report::parse("lut 1\nff 2\ndsp 3\nbram18 4\ncycles 2.5\n"),
            Err(ReportError::Malformed { line: 5 })
        );
        let huge = "lut 1\nff 2\ndsp 3\nbram18 4\ncycles 18446744073709551615\n";
        assert_eq!(Report::parse(huge).map(|r| r.cycles), Ok(u64::MAX));
    }
}
