//! Fuzzes the whole front half: parse, lower, check, and re-parse of formatted output.
//! Run with `cargo +nightly fuzz run parse_spec` from the repository root (needs cargo-fuzz);
//! `tests/fuzz_replay.rs` replays the same body over a corpus on stable, in CI.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| sortie::pipeline::fuzz_front_half(data));
