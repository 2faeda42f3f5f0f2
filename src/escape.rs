//! The one escaping rule for text written into another format. Names, titles, paths and
//! notes come from users and other tools; each writer passes them through the function of
//! its format, so no text can end a comment, close a quote or carry a control character
//! that the format forbids. Control characters are written as `\u{XX}`, visible and
//! unambiguous, since XML 1.0 cannot hold most of them at all.

/// `c` as `\u{XX}` when it is a control character other than those `keep` allows.
fn control(c: char, keep: &[char], out: &mut String) -> bool {
    if c.is_control() && !keep.contains(&c) {
        out.push_str(&format!("\\u{{{:x}}}", c as u32));
        return true;
    }
    false
}

/// Text for a one-line comment (`//` in the spec, in C and in Verilog): every control
/// character escaped, so a newline cannot end the comment and start code.
pub fn comment_line(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if !control(c, &[], &mut out) {
            out.push(c);
        }
    }
    out
}

/// Text inside a C block comment: one line, and `*/` cannot close it.
pub fn c_comment(s: &str) -> String {
    comment_line(s).replace("*/", "*\\/")
}

/// XML text or an attribute value (XDSL, SVG, JUnit): the five markup characters as
/// entities, tab, newline and carriage return as character references, every other
/// control character escaped (XML 1.0 forbids them).
pub fn xml(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' => out.push_str("&#9;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            c if control(c, &[], &mut out) => {}
            c => out.push(c),
        }
    }
    out
}

/// A DOT quoted string, quotes included: backslashes and quotes escaped, a newline as
/// DOT's `\n`, other control characters escaped.
pub fn dot(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            c if control(c, &[], &mut out) => {}
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_text_escapes_its_format() {
        let hostile = "a */ b /* c\nchance EVIL {e}\r\u{1}\"' <x> & \\\"";
        assert!(!comment_line(hostile).contains(['\n', '\r', '\u{1}']));
        assert!(!c_comment(hostile).contains("*/"));
        let x = xml(hostile);
        assert!(!x.contains(['<', '>', '"', '\'', '\n', '\u{1}']));
        assert!(roxmltree::Document::parse(&format!("<a b=\"{x}\">{x}</a>")).is_ok());
        let d = dot(hostile);
        // Inside the quotes every quote is escaped by an unescaped backslash.
        let inner = &d[1..d.len() - 1];
        let mut escaped = false;
        for c in inner.chars() {
            assert!(escaped || c != '"', "{d}");
            escaped = !escaped && c == '\\';
        }
        assert!(!escaped, "{d}");
    }
}
