//! Token-level parsers shared by the grammar: trivia, keywords, names, numbers, strings.
//!
//! Every parser skips leading whitespace and comments itself, so the grammar never
//! has to. Errors carry the offset and what was expected there.

use super::ast::{Comment, Ident, Number, Str};
use super::span::Span;
use nom::IResult;
use nom::error::{ErrorKind, ParseError};
use nom_locate::LocatedSpan;

/// Parser input: the remaining source with its byte offset.
pub type In<'a> = LocatedSpan<&'a str>;

/// Result of a grammar parser.
pub type PResult<'a, T> = IResult<In<'a>, T, PErr>;

/// Longest identifier accepted.
pub const MAX_IDENT: usize = 128;
/// Longest numeric literal accepted.
pub const MAX_NUMBER: usize = 64;

/// A parse failure: where, and what would have been accepted there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PErr {
    /// Byte offset of the failure.
    pub offset: usize,
    /// Human descriptions of what was expected, e.g. "`{`" or "a number".
    pub expected: Vec<&'static str>,
    /// A specific message overriding "expected ..." (size limits).
    pub message: Option<String>,
}

impl<'a> ParseError<In<'a>> for PErr {
    fn from_error_kind(input: In<'a>, _kind: ErrorKind) -> Self {
        PErr { offset: input.location_offset(), expected: Vec::new(), message: None }
    }

    fn append(_input: In<'a>, _kind: ErrorKind, other: Self) -> Self {
        other
    }

    fn or(self, other: Self) -> Self {
        // The error that got further is the informative one; at the same place, merge.
        match self.offset.cmp(&other.offset) {
            std::cmp::Ordering::Greater => self,
            std::cmp::Ordering::Less => other,
            std::cmp::Ordering::Equal => {
                let mut expected = self.expected;
                for e in other.expected {
                    if !expected.contains(&e) {
                        expected.push(e);
                    }
                }
                PErr { offset: self.offset, expected, message: self.message.or(other.message) }
            }
        }
    }
}

/// A recoverable failure at `i` expecting `what`.
pub fn fail<'a, T>(i: In<'a>, what: &'static str) -> PResult<'a, T> {
    Err(nom::Err::Error(PErr { offset: i.location_offset(), expected: vec![what], message: None }))
}

/// Turns a recoverable failure into a committed one: after a keyword, the item is this one.
pub fn cut<T>(r: PResult<'_, T>) -> PResult<'_, T> {
    r.map_err(|e| match e {
        nom::Err::Error(x) => nom::Err::Failure(x),
        other => other,
    })
}

fn advance(i: In<'_>, n: usize) -> In<'_> {
    use nom::Input;
    i.take_from(n)
}

/// Skips whitespace and comments. An unterminated block comment runs to the end of the
/// file (the comment scanner reports it).
pub fn skip(mut i: In<'_>) -> In<'_> {
    loop {
        let s = *i.fragment();
        let trimmed = s.trim_start();
        i = advance(i, s.len() - trimmed.len());
        let s = *i.fragment();
        if s.starts_with("//") {
            let n = s.find('\n').unwrap_or(s.len());
            i = advance(i, n);
        } else if let Some(body) = s.strip_prefix("/*") {
            let n = body.find("*/").map_or(s.len(), |k| k + 4);
            i = advance(i, n);
        } else {
            return i;
        }
    }
}

/// Whether `s` as a whole is an identifier the lexer reads as written: within
/// `MAX_IDENT`, and in NFC (the lexer normalises, so another form would not survive).
pub fn is_identifier(s: &str) -> bool {
    s.starts_with(is_ident_start)
        && s.chars().all(is_ident_char)
        && s.len() <= MAX_IDENT
        && unicode_normalization::is_nfc(s)
}

/// UAX #31 as Rust has it: `XID_Start` or `_` first, then `XID_Continue`.
pub fn is_ident_start(c: char) -> bool {
    c == '_' || unicode_ident::is_xid_start(c)
}

/// A character an identifier may continue with (`XID_Continue`, which includes `_` and digits).
pub fn is_ident_char(c: char) -> bool {
    unicode_ident::is_xid_continue(c)
}

/// Span of `n` bytes at `i`.
pub fn span_at(i: In<'_>, n: usize) -> Span {
    Span::new(i.location_offset(), i.location_offset() + n)
}

/// True when the next token is the keyword `word`.
pub fn peek_kw(i: In<'_>, word: &str) -> bool {
    let s = *skip(i).fragment();
    s.starts_with(word) && !s[word.len()..].starts_with(is_ident_char)
}

/// True when the next token starts with `c`.
pub fn peek_sym(i: In<'_>, c: char) -> bool {
    skip(i).fragment().starts_with(c)
}

/// The keyword `word` (not a prefix of a longer name).
pub fn kw<'a>(word: &'static str, label: &'static str) -> impl Fn(In<'a>) -> PResult<'a, Span> {
    move |i| {
        let i = skip(i);
        if peek_kw(i, word) {
            let sp = span_at(i, word.len());
            Ok((advance(i, word.len()), sp))
        } else {
            fail(i, label)
        }
    }
}

/// The punctuation character `c`.
pub fn sym<'a>(c: char, label: &'static str) -> impl Fn(In<'a>) -> PResult<'a, Span> {
    move |i| {
        let i = skip(i);
        if i.fragment().starts_with(c) {
            let n = c.len_utf8();
            Ok((advance(i, n), span_at(i, n)))
        } else {
            fail(i, label)
        }
    }
}

/// An identifier: `XID_Start` or `_`, then `XID_Continue` characters, at most `MAX_IDENT`
/// bytes as written; its name is the NFC form, so names that look alike compare equal.
pub fn ident(i: In<'_>) -> PResult<'_, Ident> {
    let i = skip(i);
    let s = *i.fragment();
    if !s.starts_with(is_ident_start) {
        return fail(i, "an identifier");
    }
    let n = s.find(|c: char| !is_ident_char(c)).unwrap_or(s.len());
    if n > MAX_IDENT {
        return Err(nom::Err::Failure(PErr {
            offset: i.location_offset(),
            expected: vec!["an identifier"],
            message: Some(format!("identifier is {n} bytes long, the limit is {MAX_IDENT}")),
        }));
    }
    let written = &s[..n];
    let name = if unicode_normalization::is_nfc(written) {
        written.to_string()
    } else {
        use unicode_normalization::UnicodeNormalization;
        written.nfc().collect()
    };
    Ok((advance(i, n), Ident { name, span: span_at(i, n) }))
}

/// A decimal literal: `-?digits(.digits)?([eE][+-]?digits)?`.
pub fn number(i: In<'_>) -> PResult<'_, Number> {
    let i = skip(i);
    let b = i.fragment().as_bytes();
    let digits = |from: usize| b[from..].iter().take_while(|c| c.is_ascii_digit()).count();
    let mut n = usize::from(b.first() == Some(&b'-'));
    let int = digits(n);
    if int == 0 {
        return fail(i, "a number");
    }
    n += int;
    if b.get(n) == Some(&b'.') {
        let frac = digits(n + 1);
        if frac == 0 {
            return fail(advance(i, n + 1), "a digit after `.`");
        }
        n += 1 + frac;
    }
    if matches!(b.get(n), Some(b'e' | b'E')) {
        let sign = usize::from(matches!(b.get(n + 1), Some(b'+' | b'-')));
        let exp = digits(n + 1 + sign);
        if exp > 0 {
            n += 1 + sign + exp;
        }
    }
    if i.fragment()[n..].starts_with(is_ident_char) && !starts_unit(&i.fragment()[n..]) {
        // `12ab` is neither a number nor a number followed by a unit.
        return fail(advance(i, n), "a separator after the number");
    }
    if n > MAX_NUMBER {
        return Err(nom::Err::Failure(PErr {
            offset: i.location_offset(),
            expected: vec!["a number"],
            message: Some(format!("numeric literal is {n} bytes long, the limit is {MAX_NUMBER}")),
        }));
    }
    let text = i.fragment()[..n].to_string();
    Ok((advance(i, n), Number { text, span: span_at(i, n) }))
}

/// Unit words a field value may carry. `%` is handled separately.
pub const UNITS: &[&str] = &[
    "ns", "us", "ms", "s", "Hz", "kHz", "MHz", "GHz", "uJ", "mJ", "J", "mW", "W", "B", "kB", "KiB", "MB", "MiB", "GB",
];

/// Size units that may be followed by `/s` to make a rate (`400 MB/s`).
const PER_SECOND: &[&str] = &["B", "kB", "KiB", "MB", "MiB", "GB"];

fn starts_unit(s: &str) -> bool {
    let n = s.find(|c: char| !is_ident_char(c)).unwrap_or(s.len());
    UNITS.contains(&&s[..n])
}

/// A unit word or `%` right after a value, if present.
pub fn unit(i: In<'_>) -> PResult<'_, Option<Ident>> {
    let j = skip(i);
    let s = *j.fragment();
    if s.starts_with('%') {
        return Ok((advance(j, 1), Some(Ident { name: "%".into(), span: span_at(j, 1) })));
    }
    if starts_unit(s) {
        let (rest, id) = ident(j)?;
        if PER_SECOND.contains(&id.name.as_str())
            && rest.fragment().starts_with("/s")
            && !rest.fragment()[2..].starts_with(is_ident_char)
        {
            let n = id.name.len() + 2;
            return Ok((advance(rest, 2), Some(Ident { name: format!("{}/s", id.name), span: span_at(j, n) })));
        }
        return Ok((rest, Some(id)));
    }
    Ok((i, None))
}

/// A string literal with `\"` and `\\` escapes, on one line.
pub fn string(i: In<'_>) -> PResult<'_, Str> {
    let i = skip(i);
    let s = *i.fragment();
    if !s.starts_with('"') {
        return fail(i, "a string");
    }
    let mut value = String::new();
    let mut chars = s.char_indices().skip(1);
    while let Some((k, c)) = chars.next() {
        match c {
            '"' => return Ok((advance(i, k + 1), Str { value, span: span_at(i, k + 1) })),
            '\\' => match chars.next() {
                Some((_, e @ ('"' | '\\'))) => value.push(e),
                _ => return fail(advance(i, k), "`\\\"` or `\\\\` (the only escapes)"),
            },
            '\n' => return fail(advance(i, k), "`\"` before the end of the line"),
            c => value.push(c),
        }
    }
    fail(advance(i, s.len()), "`\"` before the end of the file")
}

/// A short description of the token at `offset`, for "found ..." messages.
pub fn describe_at(src: &str, offset: usize) -> (String, usize) {
    let rest = src.get(offset..).unwrap_or("");
    let Some(c) = rest.chars().next() else {
        return ("end of file".into(), 0);
    };
    if is_ident_char(c) || c == '-' || c == '.' {
        let first = c.len_utf8();
        let n = rest[first..].find(|c: char| !(is_ident_char(c) || c == '.')).map_or(rest.len(), |k| k + first);
        (format!("`{}`", &rest[..n]), n)
    } else if c == '\n' || c == '\r' {
        ("end of line".into(), 0)
    } else {
        (format!("`{c}`"), c.len_utf8())
    }
}

/// Collects comments (skipping string literals); reports an unterminated block comment.
pub fn scan_comments(src: &str) -> (Vec<Comment>, Option<Span>) {
    let b = src.as_bytes();
    let mut out = Vec::new();
    let mut k = 0;
    while k < b.len() {
        match b[k] {
            b'"' => {
                k += 1;
                while k < b.len() && b[k] != b'"' && b[k] != b'\n' {
                    k += if b[k] == b'\\' { 2 } else { 1 };
                }
                k += 1;
            }
            b'/' if b.get(k + 1) == Some(&b'/') => {
                let end = src[k..].find('\n').map_or(src.len(), |n| k + n);
                out.push(Comment { text: src[k..end].trim_end().to_string(), span: Span::new(k, end) });
                k = end;
            }
            b'/' if b.get(k + 1) == Some(&b'*') => match src[k + 2..].find("*/") {
                Some(n) => {
                    let end = k + 2 + n + 2;
                    out.push(Comment { text: src[k..end].to_string(), span: Span::new(k, end) });
                    k = end;
                }
                None => return (out, Some(Span::new(k, k + 2))),
            },
            _ => k += 1,
        }
    }
    (out, None)
}
