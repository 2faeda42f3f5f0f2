//! Other tools' network formats: what a file is (by content), BIF and GeNIe XDSL in, as
//! the spec's syntax tree (so lowering judges an import like a written spec), and a
//! spec's networks out as XDSL or BIF.

pub mod export;
pub mod names;
pub mod xdsl;

use crate::model::raise::raise_network;
use crate::model::{ID_ATTRIBUTE, Network, VarKind};
use crate::spec::ast::{Ast, Item};
pub use names::Rename;
pub use xdsl::Imported;

/// What a file holds, told by its content.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// The `.mission` language: a mission spec or a network file.
    Mission,
    /// A BIF network (`network NAME { }`, `variable`, `probability`).
    Bif,
    /// GeNIe's XDSL (XML whose root is `<smile>`).
    Xdsl,
}

impl std::fmt::Display for FileKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FileKind::Mission => "a `.mission` spec",
            FileKind::Bif => "a BIF network",
            FileKind::Xdsl => "a GeNIe XDSL network",
        })
    }
}

impl FileKind {
    /// The kind a file name's extension suggests.
    pub fn from_extension(path: &std::path::Path) -> Option<FileKind> {
        match path.extension()?.to_str()? {
            "mission" => Some(FileKind::Mission),
            "bif" => Some(FileKind::Bif),
            "xdsl" => Some(FileKind::Xdsl),
            _ => None,
        }
    }

    /// The kind of `text`, or `hint` (the extension's) when it holds nothing but blanks
    /// and comments.
    pub fn detect(text: &str, hint: Option<FileKind>) -> FileKind {
        match hint {
            Some(h) if text.lines().all(|l| l.trim().is_empty() || l.trim_start().starts_with("//")) => h,
            _ => FileKind::sniff(text),
        }
    }

    /// The kind of `text`, from its first word: `<` starts XML (XDSL), `network NAME {`
    /// and `variable`/`probability` start BIF (the spec's `network` block has no name),
    /// anything else is the spec language.
    pub fn sniff(text: &str) -> FileKind {
        let mut rest = text.trim_start_matches('\u{feff}');
        // Skip blank lines and comments, which both BIF and the spec allow.
        loop {
            rest = rest.trim_start();
            if let Some(r) = rest.strip_prefix("//") {
                rest = r.split_once('\n').map_or("", |(_, r)| r);
            } else if let Some(r) = rest.strip_prefix("/*") {
                rest = r.split_once("*/").map_or("", |(_, r)| r);
            } else {
                break;
            }
        }
        if rest.starts_with('<') {
            return FileKind::Xdsl;
        }
        let first = rest.split(|c: char| c.is_whitespace() || c == '{').next().unwrap_or("");
        let after = rest[first.len()..].trim_start();
        let named_network = first == "network" && !after.is_empty() && !after.starts_with('{');
        if named_network || first == "variable" || first == "probability" { FileKind::Bif } else { FileKind::Mission }
    }
}

/// A BIF network as blocks to print: every name made an identifier (renames reported).
pub fn from_bif(bif: &crate::bif::Bif) -> Imported {
    let mut out = Imported { name: bif.name.clone(), ..Imported::default() };
    let net = spec_named(bif.network.clone(), &mut out.renames);
    out.dbn = raise_network(&net, &|_| unreachable!("a BIF variable reads nothing"));
    out
}

/// `net` with every name made an identifier, as `import` names it: a name the spec cannot
/// hold keeps its spelling as the `id` attribute, so answers give it back.
pub fn spec_named(mut net: Network, renames: &mut Vec<Rename>) -> Network {
    let mut vars = names::Namespace::default();
    for v in &mut net.vars {
        let name = vars.assign("variable", &v.name, renames);
        // A file that already says where its names came from (`property id`) keeps that.
        if name != v.name && v.meta.get(None, ID_ATTRIBUTE).is_none() {
            v.meta.attributes.push((None, ID_ATTRIBUTE.to_string(), v.name.clone()));
        }
        let mut states = names::Namespace::default();
        for (k, s) in v.states.iter_mut().enumerate() {
            let id = states.assign(&format!("state of `{name}`"), s, renames);
            if id != *s && v.meta.get(Some(k), ID_ATTRIBUTE).is_none() {
                v.meta.attributes.push((Some(k), ID_ATTRIBUTE.to_string(), std::mem::replace(s, id)));
            }
        }
        v.name = name;
        v.kind = VarKind::Chance;
    }
    net
}

/// The canonical spec text of an import: a network file, or with `blocks_only` the same
/// blocks to paste into a mission. Renames and the source's notes are comments on the
/// variables; the text is `sortie fmt`'s output, so it is `fmt`-clean.
pub fn spec_text(imp: &Imported, source: &str, blocks_only: bool) -> String {
    let printed = crate::spec::print::print(&Ast { items: blocks(imp) }, "", &[]);
    let mut notes = imp.notes.clone();
    for r in &imp.renames {
        let var = if r.what == "variable" {
            r.to.clone()
        } else {
            r.what.trim_start_matches("state of `").trim_end_matches('`').to_string()
        };
        let line = if r.what == "variable" {
            format!("renamed from `{}`", r.from)
        } else {
            format!("state `{}` renamed from `{}`", r.to, r.from)
        };
        notes.entry(var).or_default().push(line);
    }
    let mut text = String::new();
    if !blocks_only {
        let (source, name) = (crate::escape::comment_line(source), crate::escape::comment_line(&imp.name));
        text.push_str(&format!("// Imported by `sortie import` from {source} (network `{name}`).\n"));
        text.push_str("// A network file: `sortie infer`, `graph` and `export` read it; paste the blocks into a\n");
        text.push_str("// mission (`sortie import --as-network`) to fly it.\n");
    }
    for line in printed.lines() {
        if let Some(var) = declared_var(line) {
            for n in notes.get(var).into_iter().flatten() {
                text.push_str(&format!("  // {}\n", crate::escape::comment_line(n)));
            }
        }
        text.push_str(line);
        text.push('\n');
    }
    // The comments are placed by hand above; parsing and printing again puts the whole
    // text in canonical form.
    let parsed = crate::spec::parse(&text);
    if parsed.diagnostics.is_empty() { crate::spec::print::print(&parsed.ast, &text, &parsed.comments) } else { text }
}

/// The variable a printed line declares (`  chance NAME {..}`), if it declares one.
fn declared_var(line: &str) -> Option<&str> {
    let rest = line.strip_prefix("  ")?;
    let mut w = rest.split_whitespace();
    let kind = w.next()?;
    if !["chance", "sensor", "source", "decision", "external", "subcriterion", "criterion", "input"].contains(&kind) {
        return None;
    }
    w.next().map(|n| n.trim_end_matches(['{', ',']))
}

/// The spec's blocks of an import, for a caller that splices them into a mission: the
/// `network` block (left out when empty beside an `mcdm` block, as for an influence
/// diagram) and the `mcdm` block.
pub fn blocks(imp: &Imported) -> Vec<Item> {
    let mut items = Vec::new();
    if imp.mcdm.is_none() || !imp.dbn.decls.is_empty() {
        items.push(Item::Network(imp.dbn.clone()));
    }
    if let Some(m) = &imp.mcdm {
        items.push(Item::Mcdm(m.clone()));
    }
    items
}
