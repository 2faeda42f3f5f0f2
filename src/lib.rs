//! sortie: verified UAV mission decision-making.
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "std")]
pub mod model;
#[cfg(feature = "std")]
pub mod obligations;
#[cfg(feature = "std")]
pub mod pipeline;
#[cfg(feature = "std")]
pub mod spec;
