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

/// Why synthesis gave no figures.
#[derive(Debug)]
pub enum SynthError {
    /// yosys could not be run.
    Missing(std::io::Error),
    /// yosys failed; its log's tail.
    Failed(String),
}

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

/// The figures of a yosys `stat` report.
pub fn parse_stat(stat: &str) -> Resources {
    let mut r = Resources::default();
    for line in stat.lines() {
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
    let script =
        "read_verilog decision_core.v; synth_xilinx -family xc7 -top sortie_decision_core; tee -q -o stat.txt stat";
    let out =
        Command::new("yosys").args(["-q", "-p", script]).current_dir(dir).output().map_err(SynthError::Missing)?;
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
