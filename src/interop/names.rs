//! Foreign names -> spec identifiers: BIF and XDSL allow names (`12+`, `0-3 days`) and
//! keywords (`otherwise`) the spec does not, so each is rewritten once, collisions are
//! resolved by a numeric suffix, and every rename is reported. Names in any script that
//! are identifiers (`燃油油滤1_1`, `défaut`) are kept as written.

use std::collections::{BTreeMap, BTreeSet};

/// Words the network grammar reads as keywords where a name may stand.
const KEYWORDS: &[&str] = &[
    "chance",
    "sensor",
    "source",
    "decision",
    "input",
    "external",
    "subcriterion",
    "criterion",
    "initial",
    "failure",
    "threshold",
    "fallback",
    "otherwise",
    "reads",
    "above",
    "weight",
    "utility",
    "from",
    "network",
    "mcdm",
];

/// The identifier closest to `name` (in NFC): every character that cannot continue an
/// identifier (UAX #31 `XID_Continue`) becomes `_`, a name that cannot start one (a digit,
/// a combining mark, an empty name) gets a leading `_`, a keyword gets a trailing `_`, and
/// the result is cut, on a character boundary, to the spec's identifier limit.
pub fn identifier(name: &str) -> String {
    use crate::spec::lex::{is_ident_char, is_ident_start};
    use unicode_normalization::UnicodeNormalization;
    let mut out: String = name.nfc().map(|c| if is_ident_char(c) { c } else { '_' }).collect();
    if !out.starts_with(is_ident_start) {
        out.insert(0, '_');
    }
    if KEYWORDS.contains(&out.as_str()) {
        out.push('_');
    }
    out.truncate(floor_char_boundary(&out, crate::spec::lex::MAX_IDENT - 4));
    out
}

/// The largest character boundary of `s` at or below `at`.
fn floor_char_boundary(s: &str, at: usize) -> usize {
    (0..=at.min(s.len())).rev().find(|&k| s.is_char_boundary(k)).unwrap_or(0)
}

/// One rename, reported to the user and kept as a comment in the spec.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rename {
    /// What was renamed: `variable`, or `state of VAR`.
    pub what: String,
    /// The name as written.
    pub from: String,
    /// The identifier it became.
    pub to: String,
}

/// Gives each name of one namespace (the variables, or one variable's states) a distinct
/// identifier, in the order the names come.
#[derive(Default)]
pub struct Namespace {
    taken: BTreeSet<String>,
    assigned: BTreeMap<String, String>,
    next: BTreeMap<String, usize>,
}

impl Namespace {
    /// The identifier for `name`, the same on every call; a rename is pushed to `renames`
    /// the first time a name does not survive as written.
    pub fn assign(&mut self, what: &str, name: &str, renames: &mut Vec<Rename>) -> String {
        if let Some(id) = self.assigned.get(name) {
            return id.clone();
        }
        let base = identifier(name);
        let mut id = base.clone();
        if self.taken.contains(&id) {
            // Each base remembers its next suffix, so n names that collide cost n steps,
            // not n^2; the base is cut so that base and suffix stay within the limit.
            let k = self.next.entry(base.clone()).or_insert(2);
            loop {
                let suffix = format!("_{k}");
                *k += 1;
                let keep = floor_char_boundary(&base, crate::spec::lex::MAX_IDENT - suffix.len());
                id = format!("{}{suffix}", &base[..keep]);
                if !self.taken.contains(&id) {
                    break;
                }
            }
        }
        self.taken.insert(id.clone());
        self.assigned.insert(name.to_string(), id.clone());
        if id != name {
            renames.push(Rename { what: what.to_string(), from: name.to_string(), to: id.clone() });
        }
        id
    }

    /// The identifier already given to `name`.
    pub fn get(&self, name: &str) -> Option<&str> {
        self.assigned.get(name).map(String::as_str)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_in_any_script_are_kept_and_others_renamed_on_character_boundaries() {
        for kept in ["燃油油滤1_1", "阻塞", "défaut", "Störung", "ошибка", "故障_あり", "_1"] {
            assert_eq!(identifier(kept), kept);
        }
        assert_eq!(identifier("1.1 燃油油滤"), "_1_1_燃油油滤");
        assert_eq!(identifier("e\u{301}tat"), "\u{e9}tat", "NFC first");
        assert_eq!(identifier("otherwise"), "otherwise_");
        let long = identifier(&"燃".repeat(100));
        assert!(long.len() <= crate::spec::lex::MAX_IDENT && crate::spec::lex::is_identifier(&long), "{long}");
        let mut ns = Namespace::default();
        let mut renames = Vec::new();
        let a = ns.assign("variable", &format!("{}+", "燃".repeat(60)), &mut renames);
        let b = ns.assign("variable", &format!("{}-", "燃".repeat(60)), &mut renames);
        assert!(a != b && crate::spec::lex::is_identifier(&a) && crate::spec::lex::is_identifier(&b), "{a} {b}");
    }

    #[test]
    fn names_that_collide_stay_distinct_identifiers_within_the_limit() {
        let mut ns = Namespace::default();
        let mut renames = Vec::new();
        let long = "x".repeat(300);
        let mut seen = BTreeSet::new();
        // 30,000 names that differ only in characters that become `_`, so all but the
        // first collide with one base; the long ones are cut at the limit first.
        for k in 0..30_000u32 {
            let code: String = (0..15).map(|b| if k >> b & 1 == 1 { '-' } else { '+' }).collect();
            let name = if k % 2 == 0 { format!("{long}{code}") } else { format!("a{code}") };
            let id = ns.assign("variable", &name, &mut renames);
            assert!(id.len() <= crate::spec::lex::MAX_IDENT, "{} bytes: {id}", id.len());
            assert!(seen.insert(id));
        }
    }
}
