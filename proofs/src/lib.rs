//! Kani-compatible harnesses for the engine core's guarantees; each body also runs under
//! `cargo test` through a proptest driver (Kani cannot be installed on this machine).
//!
//! A harness is a plain function with the assertions; a `#[cfg(kani)]` driver feeds it
//! `kani::any()` values, and a proptest driver feeds it random ones. Harnesses are only as
//! strong as their assumptions, which each one states.
//!
//! `RUSTFLAGS="--cfg kani" cargo check -p proofs --features kani-stub` type-checks every
//! Kani driver against a stub of Kani's API (`kani-stub/`), so a driver Kani could not
//! build fails here too; `scripts/test.sh` runs it.

pub mod core_filter;
pub mod core_rank;
pub mod decision;
pub mod placement;
