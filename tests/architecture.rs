//! The house's shape, read from src/ as syntax (syn): the layer rule (every module imports
//! only modules below it; sibling files of a module import each other without a circle),
//! the size rule (few long functions), and the lean build (the `std` library without the
//! CLI's or the verifier's crates). ARCHITECTURE.md draws the same layers.

use proc_macro2::{TokenStream, TokenTree};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use syn::visit::Visit;

/// The library's top-level modules, lowest first. A module may import modules of lower
/// layers only; modules of one layer are independent of each other. The binary
/// (`main.rs`, `cli/`) sits above them all.
const LAYERS: &[&[&str]] = &[
    &["compiled"],
    &["escape", "spec"],
    &["model"],
    &["compile"],
    &["infer"],
    &["decide"],
    &["bundle"],
    &["engine"],
    &["bif", "graph"],
    &["interop"],
    &["learn"],
    &["obligations"],
    &["vectors"],
    &["fpga"],
    &["pipeline"],
    &["vision"],
    &["flight"],
    &["onboard"],
];

/// Functions allowed over `MAX_LINES`, each clearer whole (a table, or a match over a
/// grammar or a command set); the reason is in a comment at each.
const LONG_ALLOWED: usize = 5;
const MAX_LINES: usize = 80;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Every library source file (not the binary) with its module path under `src/`:
/// `obligations/decisions.rs` -> ["obligations", "decisions"].
fn library_files() -> Vec<(Vec<String>, syn::File)> {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    files.sort();
    let mut out = Vec::new();
    for p in files {
        let rel = p.strip_prefix(root().join("src")).unwrap();
        let mut path: Vec<String> =
            rel.iter().map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string()).collect();
        if path.last().is_some_and(|l| l == "mod") {
            path.pop();
        }
        if matches!(path[0].as_str(), "main" | "cli" | "lib" | "bin") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let file = syn::parse_file(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        out.push((path, file));
    }
    out
}

fn is_test_only(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| match &a.meta {
        syn::Meta::List(l) => l.path.is_ident("cfg") && l.tokens.to_string().contains("test"),
        _ => false,
    })
}

/// The paths a file names, as segment lists (`crate::model::Model`, `super::context::Cx`),
/// from `use` trees, expressions and types, and the tokens of macro calls; test-only
/// items are skipped (a test may reach any layer).
#[derive(Default)]
struct Paths(Vec<Vec<String>>);

impl Paths {
    fn use_tree(&mut self, prefix: &mut Vec<String>, tree: &syn::UseTree) {
        match tree {
            syn::UseTree::Path(p) => {
                prefix.push(p.ident.to_string());
                self.use_tree(prefix, &p.tree);
                prefix.pop();
            }
            syn::UseTree::Name(n) => self.push_with(prefix, &n.ident.to_string()),
            syn::UseTree::Rename(r) => self.push_with(prefix, &r.ident.to_string()),
            syn::UseTree::Glob(_) => self.0.push(prefix.clone()),
            syn::UseTree::Group(g) => g.items.iter().for_each(|t| self.use_tree(prefix, t)),
        }
    }

    fn push_with(&mut self, prefix: &[String], last: &str) {
        let mut p = prefix.to_vec();
        if last != "self" {
            p.push(last.to_string());
        }
        self.0.push(p);
    }

    fn tokens(&mut self, tokens: TokenStream) {
        let list: Vec<TokenTree> = tokens.into_iter().collect();
        let mut i = 0;
        while i < list.len() {
            match &list[i] {
                TokenTree::Group(g) => self.tokens(g.stream()),
                TokenTree::Ident(id) if id == "crate" || id == "super" => {
                    let mut path = vec![id.to_string()];
                    let mut j = i + 1;
                    while j + 2 < list.len() + 1 {
                        let colons = matches!((&list.get(j), &list.get(j + 1)), (Some(TokenTree::Punct(a)), Some(TokenTree::Punct(b))) if a.as_char() == ':' && b.as_char() == ':');
                        match (colons, list.get(j + 2)) {
                            (true, Some(TokenTree::Ident(next))) => {
                                path.push(next.to_string());
                                j += 3;
                            }
                            _ => break,
                        }
                    }
                    self.0.push(path);
                    i = j;
                    continue;
                }
                _ => {}
            }
            i += 1;
        }
    }
}

impl<'a> Visit<'a> for Paths {
    fn visit_item(&mut self, item: &'a syn::Item) {
        let attrs: &[syn::Attribute] = match item {
            syn::Item::Mod(m) => &m.attrs,
            syn::Item::Fn(f) => &f.attrs,
            syn::Item::Use(u) => &u.attrs,
            syn::Item::Impl(i) => &i.attrs,
            _ => &[],
        };
        if is_test_only(attrs) {
            return;
        }
        if let syn::Item::Use(u) = item {
            self.use_tree(&mut Vec::new(), &u.tree);
            return;
        }
        syn::visit::visit_item(self, item);
    }

    fn visit_path(&mut self, p: &'a syn::Path) {
        self.0.push(p.segments.iter().map(|s| s.ident.to_string()).collect());
        syn::visit::visit_path(self, p);
    }

    fn visit_macro(&mut self, m: &'a syn::Macro) {
        self.tokens(m.tokens.clone());
        syn::visit::visit_macro(self, m);
    }
}

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The imports between top-level modules: (from, to) -> a file that does it.
fn module_imports(files: &[(Vec<String>, syn::File)]) -> BTreeMap<(String, String), String> {
    let mut edges = BTreeMap::new();
    for (path, file) in files {
        let mut paths = Paths::default();
        paths.visit_file(file);
        for p in &paths.0 {
            if p.len() >= 2 && p[0] == "crate" && p[1] != path[0] {
                edges.entry((path[0].clone(), p[1].clone())).or_insert_with(|| path.join("/"));
            }
        }
    }
    edges
}

#[test]
fn every_module_imports_only_lower_layers() {
    let files = library_files();
    let tops: BTreeSet<&str> = files.iter().map(|(p, _)| p[0].as_str()).collect();
    let unplaced: Vec<_> = tops.iter().filter(|m| layer_of(m).is_none()).collect();
    assert!(unplaced.is_empty(), "modules missing from LAYERS (and ARCHITECTURE.md): {unplaced:?}");
    let edges = module_imports(&files);
    for known in [("engine", "bundle"), ("bundle", "decide"), ("pipeline", "obligations"), ("fpga", "vectors")] {
        assert!(edges.contains_key(&(known.0.into(), known.1.into())), "the scan sees {known:?}");
    }
    let wrong: Vec<String> = edges
        .into_iter()
        .filter_map(|((from, to), file)| {
            let (lf, lt) = (layer_of(&from)?, layer_of(&to)?);
            (lt >= lf).then(|| format!("{file}.rs imports {to} (layer {lt}) from layer {lf}"))
        })
        .collect();
    assert!(wrong.is_empty(), "imports that do not run downward:\n{}", wrong.join("\n"));
}

/// A cycle among `graph`'s vertices, if any (depth-first search, colour 1 = on the path).
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn dfs(
        v: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        colour: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        colour.insert(v.to_string(), 1);
        stack.push(v.to_string());
        for w in g.get(v).into_iter().flatten() {
            match colour.get(w.as_str()).copied().unwrap_or(0) {
                0 => {
                    if let Some(c) = dfs(w, g, colour, stack) {
                        return Some(c);
                    }
                }
                1 => {
                    let from = stack.iter().position(|x| x == w).unwrap();
                    let mut c = stack[from..].to_vec();
                    c.push(w.clone());
                    return Some(c);
                }
                _ => {}
            }
        }
        stack.pop();
        colour.insert(v.to_string(), 2);
        None
    }
    let mut colour = BTreeMap::new();
    for v in graph.keys() {
        if colour.get(v.as_str()).copied().unwrap_or(0) == 0
            && let Some(c) = dfs(v, graph, &mut colour, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

#[test]
fn sibling_files_import_each_other_without_a_circle() {
    let files = library_files();
    let mut per_module: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    let siblings: BTreeSet<(String, String)> =
        files.iter().filter(|(p, _)| p.len() == 2).map(|(p, _)| (p[0].clone(), p[1].clone())).collect();
    for (path, file) in files.iter().filter(|(p, _)| p.len() == 2) {
        let mut paths = Paths::default();
        paths.visit_file(file);
        let graph = per_module.entry(path[0].clone()).or_default();
        let out = graph.entry(path[1].clone()).or_default();
        for p in &paths.0 {
            let target = match p.as_slice() {
                [s, x, ..] if s == "super" => Some(x),
                [c, m, x, ..] if c == "crate" && *m == path[0] => Some(x),
                _ => None,
            };
            if let Some(x) = target.filter(|x| **x != path[1] && siblings.contains(&(path[0].clone(), (*x).clone()))) {
                out.insert(x.clone());
            }
        }
    }
    let circles: Vec<String> =
        per_module.iter().filter_map(|(m, g)| cycle(g).map(|c| format!("{m}: {}", c.join(" -> ")))).collect();
    assert!(circles.is_empty(), "import circles among a module's files:\n{}", circles.join("\n"));
}

/// Every function of `src/` (the binary too) with its length in lines.
fn function_lengths() -> Vec<(String, usize)> {
    struct Fns<'f>(&'f str, Vec<(String, usize)>);
    impl Fns<'_> {
        fn add(&mut self, name: &syn::Ident, span: proc_macro2::Span) {
            let lines = span.end().line - span.start().line + 1;
            self.1.push((format!("{}:{} {name}", self.0, span.start().line), lines));
        }
    }
    impl<'a> Visit<'a> for Fns<'_> {
        fn visit_item_fn(&mut self, f: &'a syn::ItemFn) {
            self.add(&f.sig.ident, syn::spanned::Spanned::span(f));
            syn::visit::visit_item_fn(self, f);
        }
        fn visit_impl_item_fn(&mut self, f: &'a syn::ImplItemFn) {
            self.add(&f.sig.ident, syn::spanned::Spanned::span(f));
            syn::visit::visit_impl_item_fn(self, f);
        }
        fn visit_trait_item_fn(&mut self, f: &'a syn::TraitItemFn) {
            if f.default.is_some() {
                self.add(&f.sig.ident, syn::spanned::Spanned::span(f));
            }
            syn::visit::visit_trait_item_fn(self, f);
        }
    }
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    files.sort();
    let mut out = Vec::new();
    for p in files {
        let text = std::fs::read_to_string(&p).unwrap();
        let file = syn::parse_file(&text).unwrap();
        let rel = p.strip_prefix(root()).unwrap().display().to_string();
        let mut v = Fns(&rel, Vec::new());
        v.visit_file(&file);
        out.extend(v.1);
    }
    out
}

/// The functions kept whole (file and name), at most `LONG_ALLOWED`, each with a
/// `// Kept whole (tests/architecture.rs ...)` comment at it saying why.
const CLEARER_WHOLE: &[&str] = &["src/main.rs main", "src/fpga/verilog.rs generate"];

#[test]
fn at_most_five_functions_are_long() {
    let mut long: Vec<(String, usize)> = function_lengths().into_iter().filter(|(_, n)| *n > MAX_LINES).collect();
    long.sort_by_key(|(_, n)| std::cmp::Reverse(*n));
    // `src/cli/fly.rs:229 fly` -> `src/cli/fly.rs fly`: line numbers move with every edit.
    let key = |f: &str| {
        let (file, name) = f.split_once(' ').unwrap();
        format!("{} {name}", file.rsplit_once(':').unwrap().0)
    };
    let fresh: Vec<String> = long
        .iter()
        .filter(|(f, _)| !CLEARER_WHOLE.contains(&key(f).as_str()))
        .map(|(f, n)| format!("{n:5} {f}"))
        .collect();
    assert!(fresh.is_empty(), "functions over {MAX_LINES} lines (split them):\n{}", fresh.join("\n"));
    let keys: Vec<String> = long.iter().map(|(f, _)| key(f)).collect();
    let split: Vec<&&str> = CLEARER_WHOLE.iter().filter(|k| !keys.contains(&k.to_string())).collect();
    assert!(split.is_empty(), "no longer long; drop them from CLEARER_WHOLE: {split:?}");
    assert!(CLEARER_WHOLE.len() <= LONG_ALLOWED);
    // Each says why, just above its `fn` line (inside or after its doc comment).
    for (f, _) in &long {
        let (file, line) = f.split_once(' ').unwrap().0.rsplit_once(':').unwrap();
        let text = std::fs::read_to_string(root().join(file)).unwrap();
        let start: usize = line.parse().unwrap();
        let near: Vec<&str> = text.lines().skip(start.saturating_sub(4)).take(12).collect();
        assert!(
            near.iter().any(|l| l.contains("// Kept whole (tests/architecture.rs")),
            "{f}: no comment says why it is kept whole"
        );
    }
}

/// ARCHITECTURE.md stays short and draws the layers of `LAYERS`, in order.
#[test]
fn the_architecture_document_lists_the_layers() {
    let doc = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let words = doc.split_whitespace().count();
    assert!(words < 2500, "ARCHITECTURE.md has {words} words; keep it under 2,500");
    let section = doc.split("## Layers").nth(1).expect("a Layers section").split("\n## ").next().unwrap();
    let listed: Vec<Vec<String>> = section
        .lines()
        .filter(|l| l.split_once(". ").is_some_and(|(n, _)| n.parse::<usize>().is_ok()))
        .map(|l| {
            let names = l.split_once(". ").unwrap().1.split(':').next().unwrap();
            names.split(", ").map(|n| n.trim_matches('`').to_string()).collect()
        })
        .collect();
    let layers: Vec<Vec<String>> = LAYERS.iter().map(|l| l.iter().map(|m| m.to_string()).collect()).collect();
    assert_eq!(listed, layers, "ARCHITECTURE.md's layer list differs from LAYERS");
}

/// The test's own parts work: a circle is found, a chain is not.
#[test]
fn the_cycle_search_finds_a_circle() {
    let g = |edges: &[(&str, &str)]| {
        let mut m: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (a, b) in edges {
            m.entry(a.to_string()).or_default().insert(b.to_string());
            m.entry(b.to_string()).or_default();
        }
        m
    };
    assert_eq!(cycle(&g(&[("a", "b"), ("b", "c")])), None);
    let c = cycle(&g(&[("a", "b"), ("b", "c"), ("c", "a")])).unwrap();
    assert_eq!(c.first(), c.last());
    assert_eq!(c.len(), 4);
    let mut p = Paths::default();
    p.tokens("x(crate::model::Model, super::evidence::describe(y))".parse().unwrap());
    assert_eq!(p.0, vec![vec!["crate", "model", "Model"], vec!["super", "evidence", "describe"]]);
}

/// The `std` library alone (what an onboard computer links), and with `onboard` (the
/// MAVLink program's), pulls in none of the heavy crates: no z3, no CLI, plotting or
/// progress crates, no image or XML readers.
#[test]
fn the_lean_build_has_no_heavy_crates() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    for features in ["std", "onboard"] {
        let out = std::process::Command::new(&cargo)
            .args(["tree", "-e", "normal", "--no-default-features", "--features", features])
            .args(["--prefix", "none", "-p", "sortie"])
            .current_dir(root())
            .output()
            .expect("cargo tree runs");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let tree = String::from_utf8_lossy(&out.stdout);
        let names: BTreeSet<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
        assert!(names.contains("nom") && names.contains("serde"), "the tree lists the std crates:\n{tree}");
        assert_eq!(names.contains("mavlink"), features == "onboard", "{features}:\n{tree}");
        for heavy in ["z3", "z3-sys", "clap", "plotters", "indicatif", "image", "nalgebra", "roxmltree", "anyhow"] {
            assert!(!names.contains(heavy), "the {features} build pulls {heavy}:\n{tree}");
        }
    }
}

/// What the library's error types implement, read from its impls: type -> trait names.
fn trait_impls(files: &[(Vec<String>, syn::File)]) -> BTreeMap<String, BTreeSet<String>> {
    struct Impls(BTreeMap<String, BTreeSet<String>>);
    impl<'a> Visit<'a> for Impls {
        fn visit_item_impl(&mut self, i: &'a syn::ItemImpl) {
            if let (Some((_, tr, _)), syn::Type::Path(ty)) = (&i.trait_, &*i.self_ty) {
                let (Some(t), Some(s)) = (tr.segments.last(), ty.path.segments.last()) else { return };
                self.0.entry(s.ident.to_string()).or_default().insert(t.ident.to_string());
            }
        }
    }
    let mut v = Impls(BTreeMap::new());
    for (_, f) in files {
        v.visit_file(f);
    }
    v.0
}

/// The error type of every public function returning `Result<_, E>`: (E, where).
fn public_error_types(files: &[(Vec<String>, syn::File)]) -> Vec<(String, String)> {
    struct Errs<'p>(&'p str, Vec<(String, String)>, BTreeMap<String, String>);
    impl Errs<'_> {
        fn sig(&mut self, vis: &syn::Visibility, sig: &syn::Signature) {
            let (syn::Visibility::Public(_), syn::ReturnType::Type(_, ty)) = (vis, &sig.output) else { return };
            let syn::Type::Path(p) = &**ty else { return };
            let Some(last) = p.path.segments.last().filter(|s| s.ident == "Result") else { return };
            let syn::PathArguments::AngleBracketed(args) = &last.arguments else { return };
            let Some(syn::GenericArgument::Type(syn::Type::Path(e))) = args.args.iter().nth(1) else { return };
            let mut last = e.path.segments.last().unwrap();
            // `Vec<Diagnostic>`: every error found, each an error type of its own.
            if let (true, syn::PathArguments::AngleBracketed(a)) = (last.ident == "Vec", &last.arguments)
                && let Some(syn::GenericArgument::Type(syn::Type::Path(inner))) = a.args.first()
            {
                last = inner.path.segments.last().unwrap();
            }
            // A single capital letter is the function's own type parameter.
            let name = last.ident.to_string();
            if !(name.len() == 1 && sig.generics.type_params().any(|p| p.ident == name)) {
                self.1.push((name, format!("{} {}", self.0, sig.ident)));
            }
        }
    }
    impl<'a> Visit<'a> for Errs<'_> {
        fn visit_item(&mut self, item: &'a syn::Item) {
            match item {
                syn::Item::Mod(m) if is_test_only(&m.attrs) => return,
                syn::Item::Type(t) => {
                    if let syn::Type::Path(p) = &*t.ty {
                        self.2.insert(t.ident.to_string(), p.path.segments.last().unwrap().ident.to_string());
                    }
                }
                _ => {}
            }
            syn::visit::visit_item(self, item);
        }
        fn visit_item_fn(&mut self, f: &'a syn::ItemFn) {
            self.sig(&f.vis, &f.sig);
        }
        fn visit_impl_item_fn(&mut self, f: &'a syn::ImplItemFn) {
            self.sig(&f.vis, &f.sig);
        }
    }
    let mut out = Vec::new();
    let mut aliases = BTreeMap::new();
    for (path, f) in files {
        let at = path.join("/");
        let mut v = Errs(&at, Vec::new(), BTreeMap::new());
        v.visit_file(f);
        out.extend(v.1);
        aliases.extend(v.2);
    }
    out.into_iter().map(|(e, at)| (aliases.get(&e).cloned().unwrap_or(e), at)).collect()
}

#[test]
fn every_error_type_displays_and_is_an_error() {
    let files = library_files();
    let impls = trait_impls(&files);
    let mut types: BTreeSet<String> = BTreeSet::new();
    for (_, f) in &files {
        for item in &f.items {
            let (syn::Item::Enum(syn::ItemEnum { ident, vis: syn::Visibility::Public(_), .. })
            | syn::Item::Struct(syn::ItemStruct { ident, vis: syn::Visibility::Public(_), .. })) = item
            else {
                continue;
            };
            if ident.to_string().ends_with("Error") {
                types.insert(ident.to_string());
            }
        }
    }
    let returned = public_error_types(&files);
    let strings: Vec<&String> =
        returned.iter().filter(|(e, _)| e == "String" || e == "str").map(|(_, at)| at).collect();
    assert!(strings.is_empty(), "public functions with String errors: {strings:?}");
    // Errors of other crates (io, fmt) are theirs to implement.
    let foreign = ["Error", "io", "Infallible"];
    types.extend(returned.iter().map(|(e, _)| e.clone()).filter(|e| !foreign.contains(&e.as_str())));
    assert!(types.len() >= 25, "the scan finds the error types: {types:?}");
    let lacking: Vec<String> = types
        .iter()
        .filter(|t| {
            let i = impls.get(*t);
            !(i.is_some_and(|i| i.contains("Display") && i.contains("Error")))
        })
        .cloned()
        .collect();
    assert!(lacking.is_empty(), "error types without Display and Error: {lacking:?}");
}

fn expect_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            if !p.ends_with("target") {
                expect_files(&p, out);
            }
        } else if p.extension().is_some_and(|x| x == "expect") {
            out.push(p);
        }
    }
}

/// Codes with no golden case yet. The list only shrinks: a code that gains a case must
/// leave it, and a new code must come with its case.
const NO_GOLDEN_CASE_YET: &[&str] = &[];

/// Every code in `spec::codes` is shown by some golden case: an input beside an `.expect`
/// file of its rendered diagnostics, compared by a test (spec/err, spec/warn,
/// spec/traces/err, tests/interop/err, ...).
#[test]
fn every_diagnostic_code_has_a_golden_case() {
    let mut files = Vec::new();
    expect_files(&root().join("spec"), &mut files);
    expect_files(&root().join("tests"), &mut files);
    let text: String = files.iter().map(|p| std::fs::read_to_string(p).unwrap()).collect();
    let shown = |c: &str| text.contains(&format!("[{c}]")) || text.contains(&format!("\"code\": \"{c}\""));
    let missing: Vec<&str> = sortie::spec::codes::ALL.iter().copied().filter(|c| !shown(c)).collect();
    let fresh: Vec<&&str> = missing.iter().filter(|c| !NO_GOLDEN_CASE_YET.contains(c)).collect();
    assert!(fresh.is_empty(), "codes without a golden case: {fresh:?}");
    let covered: Vec<&&str> = NO_GOLDEN_CASE_YET.iter().filter(|c| !missing.contains(c)).collect();
    assert!(covered.is_empty(), "these have a golden case now; drop them from NO_GOLDEN_CASE_YET: {covered:?}");
}

/// Every code string the library uses is in the registry (used by name, not spelt out).
#[test]
fn codes_are_used_by_name() {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    let spelt: Vec<String> = files
        .iter()
        .filter(|p| !p.ends_with("spec/codes.rs"))
        .flat_map(|p| {
            let text = std::fs::read_to_string(p).unwrap();
            let bytes = text.as_bytes().to_vec();
            (0..bytes.len().saturating_sub(7))
                .filter(|&i| {
                    bytes[i] == b'"'
                        && bytes[i + 1].is_ascii_uppercase()
                        && bytes[i + 2..i + 6].iter().all(u8::is_ascii_digit)
                        && bytes[i + 6] == b'"'
                })
                .map(|i| format!("{}: {}", p.display(), &text[i..i + 7]))
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(spelt.is_empty(), "codes spelt as strings (use spec::codes): {spelt:?}");
}
