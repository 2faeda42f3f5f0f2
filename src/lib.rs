//! sortie: verified UAV mission decision-making.
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "std")]
pub mod bif;
#[cfg(feature = "std")]
pub mod bundle;
#[cfg(feature = "std")]
pub mod compile;
pub mod compiled;
#[cfg(feature = "std")]
pub mod engine;
#[cfg(feature = "std")]
pub mod escape;
#[cfg(feature = "std")]
pub mod flight;
#[cfg(feature = "std")]
pub mod fpga;
#[cfg(feature = "std")]
pub mod graph;
#[cfg(feature = "std")]
pub mod infer;
#[cfg(feature = "std")]
pub mod interop;
#[cfg(feature = "std")]
pub mod learn;
#[cfg(feature = "std")]
pub mod model;
#[cfg(feature = "std")]
pub mod obligations;
#[cfg(feature = "std")]
pub mod pipeline;
#[cfg(feature = "std")]
pub mod spec;
#[cfg(feature = "std")]
pub mod vectors;
#[cfg(feature = "std")]
pub mod vision;
