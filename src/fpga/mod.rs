//! The FPGA decision core's generators. They read the mission bundle in Q1.N (the one
//! artifact every backend reads): `hls` writes HLS-ready C99 and `verilog` Verilog-2005,
//! each with its testbench; `synth` runs yosys on the Verilog; `compile::range` sizes the words. The golden
//! vectors they are checked against come from `crate::vectors`.

#![deny(missing_docs)]

pub mod axi;
pub mod driver;
pub mod hls;
pub mod schedule;
pub mod sound;
pub mod synth;
pub mod verilog;

use crate::bundle::{BuildError, build_as};
use crate::compiled::bundle::Bundle;
use crate::compiled::fixed::Q;
use crate::model::Model;

pub use crate::compiled::fixed::{AtFracBits, FRAC_BITS, at_frac_bits};

/// The generated core: the HLS C and the Verilog, from one bundle.
pub struct Generated {
    /// `hls/`.
    pub hls: hls::Hls,
    /// `verilog/`.
    pub verilog: verilog::Verilog,
}

/// The multipliers (lanes) the Verilog core has unless `--dsp` says otherwise.
pub const DEFAULT_LANES: usize = 4;

/// The lane counts the generator accepts.
pub const LANES: std::ops::RangeInclusive<usize> = 1..=16;

/// Why no core was generated.
#[derive(Debug)]
pub enum GenerateError {
    /// The mission has no bundle.
    Build(BuildError),
    /// Sizing the words would take more than `crate::compile::range::MAX_WORK` node evaluations.
    TooLarge {
        /// The evaluations it would take.
        work: u64,
    },
}

impl std::fmt::Display for GenerateError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GenerateError::Build(e) => e.fmt(f),
            GenerateError::TooLarge { work } => write!(
                f,
                "the plans are too large for a fixed-point core: sizing its words takes {work} node evaluations (the limit is {})",
                crate::compile::range::MAX_WORK
            ),
        }
    }
}

impl std::error::Error for GenerateError {}

impl From<BuildError> for GenerateError {
    fn from(e: BuildError) -> GenerateError {
        GenerateError::Build(e)
    }
}

/// The C and Verilog of `model` in Q1.`frac_bits` (`None` outside `FRAC_BITS`), the Verilog
/// on `lanes` multipliers; `command` is quoted in every file.
pub fn generate(
    model: &Model,
    frac_bits: u32,
    lanes: usize,
    command: &str,
) -> Result<Option<Generated>, GenerateError> {
    struct Gen<'a>(&'a Model, usize, &'a str);
    impl AtFracBits for Gen<'_> {
        type Out = Result<Generated, GenerateError>;
        fn run<const N: u32>(self) -> Self::Out {
            let exact = crate::bundle::build(self.0, None, [0; 32])?;
            let exact = Bundle::<f64>::from_bytes(exact.as_bytes()).expect("a bundle built here validates");
            let m = exact.mission();
            let plans = [&m.initial, &m.transition];
            let work = crate::compile::range::work(&plans);
            if work > crate::compile::range::MAX_WORK {
                return Err(GenerateError::TooLarge { work });
            }
            let word = crate::compile::range::word_bits(&plans, N);
            let bytes = build_as::<Q<N>>(self.0, None, [0; 32])?;
            let bundle = Bundle::<Q<N>>::from_bytes(bytes.as_bytes()).expect("a bundle built here validates");
            Ok(Generated {
                hls: hls::generate(&bundle, self.2),
                verilog: verilog::generate(&bundle, self.1, word.bits, self.2),
            })
        }
    }
    at_frac_bits(frac_bits, Gen(model, lanes, command)).transpose()
}

/// `template` with each `(token, stateless, stateful)` replaced by its text for a core
/// that does or does not carry decision state.
fn fill(template: &str, stateful: bool, tokens: &[(&str, &str, &str)]) -> String {
    tokens
        .iter()
        .fold(template.to_string(), |t, (token, without, with)| t.replace(token, if stateful { with } else { without }))
}
