//! Fuzzes the whole front half: parse, lower, check, and re-parse of formatted output.
//! Run with `cargo +nightly fuzz run parse_spec` from the repository root (needs cargo-fuzz).
#![no_main]

use libfuzzer_sys::fuzz_target;
use sortie::pipeline::check_source;
use sortie::spec::print::print;

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else { return };
    let c = check_source(src);
    if c.parsed.diagnostics.is_empty() {
        let out = print(&c.parsed.ast, src, &c.parsed.comments);
        assert!(check_source(&out).parsed.diagnostics.is_empty(), "formatted output does not parse");
    }
});
