//! The DSL's syntax: spans, tree, parser, formatter and diagnostics. Nothing here knows probability.

pub mod ast;
pub mod diag;
pub mod lex;
pub mod parse;
pub mod print;
pub mod render;
pub mod span;

pub use diag::{Diagnostic, Label, Severity};
pub use parse::{Parsed, parse};
pub use span::Span;
