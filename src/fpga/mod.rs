//! The FPGA decision core's generators. They read the mission bundle in Q1.N (the one
//! artifact every backend reads): `hls` writes HLS-ready C99 and `verilog` Verilog-2005,
//! each with its testbench; `synth` runs yosys on the Verilog; `range` sizes the words. The golden
//! vectors they are checked against come from `crate::vectors`.

#![deny(missing_docs)]

pub mod hls;
pub mod range;
pub mod schedule;
pub mod synth;
pub mod verilog;

use crate::bundle::{BuildError, build_as};
use crate::compiled::bundle::Bundle;
use crate::compiled::fixed::Q;
use crate::model::Model;

/// Something to run at a fraction width chosen at run time (`Q<N>` needs it at compile time).
pub trait AtFracBits {
    /// What it returns.
    type Out;
    /// Runs in Q1.N.
    fn run<const N: u32>(self) -> Self::Out;
}

/// The widths the generators support: 8 to 30 fraction bits, so a value in [0, 4) is one
/// 32-bit word in the vectors and the hardware.
pub const FRAC_BITS: std::ops::RangeInclusive<u32> = 8..=30;

/// Runs `f` in Q1.`frac_bits`; `None` outside `FRAC_BITS`.
pub fn at_frac_bits<F: AtFracBits>(frac_bits: u32, f: F) -> Option<F::Out> {
    macro_rules! dispatch {
        ($($n:literal)*) => {
            match frac_bits {
                $($n => Some(f.run::<$n>()),)*
                _ => None,
            }
        };
    }
    dispatch!(8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30)
}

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
    /// Sizing the words would take more than `range::MAX_WORK` node evaluations.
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
                range::MAX_WORK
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
            let work = range::work(&plans);
            if work > range::MAX_WORK {
                return Err(GenerateError::TooLarge { work });
            }
            let word = range::word_bits(&plans, N);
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
