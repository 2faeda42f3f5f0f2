//! Kani-compatible harnesses for the obligations; each body also runs under cargo test.
