//! The DSL's syntax: spans, tree, parser, formatter and diagnostics. Nothing here knows probability.

pub mod ast;
pub mod codes;
pub mod diag;
pub mod lex;
pub mod parse;
pub mod print;
pub mod render;
pub mod span;

/// The version of the `.mission` language this parser reads (`spec/LANGUAGE.md`).
pub const LANGUAGE_VERSION: u32 = 2;

pub use diag::{Diagnostic, Label, Severity};
pub use parse::{Parsed, parse};
pub use span::Span;
