//! The documents' command blocks are run and compared with what the commands print today:
//! README.md, docs/tutorial.md and spec/LANGUAGE.md.
//!
//! A fenced block tagged `console` holds commands (`$ sortie ...`) each followed by its
//! expected output (stdout, then stderr), and `[exit N]` as the last line when the status
//! is not 0. In expected lines `[..]` matches any text within the line (timings) and a line
//! `...` any number of lines. Every other fenced block must say what it is (`sh` for
//! commands shown without output, `mission`, `csv`, `ebnf`, or `text no-run` for an excerpt
//! that is not run); an untagged block fails the test. Each document runs in its own scratch
//! folder that sees the repository's `spec/`, `tests/`, `fpga/` and `vectors/`, so files
//! the commands write stay there. `UPDATE_EXPECT=1 cargo test --test docs` rewrites the
//! outputs of the blocks that differ.

use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const KINDS: &[&str] = &["console", "sh", "mission", "csv", "ebnf", "text no-run"];

/// One fenced block: its info string, the line its first content line is on (0-based), and
/// its lines.
struct Block {
    info: String,
    start: usize,
    lines: Vec<String>,
}

fn blocks(text: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (i, line) in text.lines().enumerate() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(info)) => open = Some(Block { info: info.trim().to_string(), start: i + 1, lines: Vec::new() }),
            (Some(_), Some("")) => out.extend(open.take()),
            (Some(b), _) => b.lines.push(line.to_string()),
            (None, None) => {}
        }
    }
    assert!(open.is_none(), "an unclosed fenced block");
    out
}

/// `[..]` within a line matches any text.
fn line_matches(expected: &str, actual: &str) -> bool {
    let parts: Vec<&str> = expected.split("[..]").collect();
    if parts.len() == 1 {
        return expected == actual;
    }
    let mut rest = actual;
    for (k, part) in parts.iter().enumerate() {
        if k == 0 {
            let Some(r) = rest.strip_prefix(part) else { return false };
            rest = r;
        } else if k == parts.len() - 1 {
            return rest.ends_with(part);
        } else {
            let Some(at) = rest.find(part) else { return false };
            rest = &rest[at + part.len()..];
        }
    }
    true
}

/// The expected lines against the actual ones, `...` matching any run of lines.
fn matches(expected: &[String], actual: &[&str]) -> bool {
    match expected.split_first() {
        None => actual.is_empty(),
        Some((e, rest)) if e == "..." => (0..=actual.len()).any(|k| matches(rest, &actual[k..])),
        Some((e, rest)) => actual.split_first().is_some_and(|(a, more)| line_matches(e, a) && matches(rest, more)),
    }
}

/// Splits a command line into words; double quotes group.
fn words(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut any = false;
    for c in line.chars() {
        match c {
            '"' => {
                quoted = !quoted;
                any = true;
            }
            c if c.is_whitespace() && !quoted => {
                if any {
                    out.push(std::mem::take(&mut cur));
                    any = false;
                }
            }
            c => {
                cur.push(c);
                any = true;
            }
        }
    }
    if any {
        out.push(cur);
    }
    out
}

/// A scratch folder that sees the repository's inputs.
fn workdir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sortie-docs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for sub in ["spec", "tests", "fpga", "vectors"] {
        std::os::unix::fs::symlink(Path::new(ROOT).join(sub), dir.join(sub)).unwrap();
    }
    dir
}

/// Runs `line` (`sortie ...`) in `dir`: its output lines and exit status.
fn run(line: &str, dir: &Path) -> (String, i32) {
    let w = words(line);
    assert_eq!(w.first().map(String::as_str), Some("sortie"), "a console command runs sortie: `{line}`");
    let out = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(&w[1..])
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("run sortie");
    let mut text = String::from_utf8_lossy(&out.stdout).to_string();
    text.push_str(&String::from_utf8_lossy(&out.stderr));
    (text, out.status.code().unwrap_or(-1))
}

/// Checks (or with `UPDATE_EXPECT`, rewrites) every block of the document at `rel`.
fn check_document(rel: &str) -> usize {
    let path = Path::new(ROOT).join(rel);
    let text = std::fs::read_to_string(&path).unwrap();
    let dir = workdir(&rel.replace('/', "_"));
    let update = std::env::var_os("UPDATE_EXPECT").is_some();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut failures = Vec::new();
    let mut commands = 0;
    // Replacements (first line, lines replaced, new lines), applied bottom-up.
    let mut edits: Vec<(usize, usize, Vec<String>)> = Vec::new();
    for b in blocks(&text) {
        assert!(
            KINDS.contains(&b.info.as_str()),
            "{rel}:{}: a fenced block tagged `{}`: say what it is ({})",
            b.start,
            b.info,
            KINDS.join(", ")
        );
        if b.info != "console" {
            continue;
        }
        let mut k = 0;
        while k < b.lines.len() {
            let Some(cmd) = b.lines[k].strip_prefix("$ ") else {
                panic!("{rel}:{}: a console block's lines start with a `$ ` command", b.start + k + 1)
            };
            let end = (k + 1..b.lines.len()).find(|&j| b.lines[j].starts_with("$ ")).unwrap_or(b.lines.len());
            let mut expected: Vec<String> = b.lines[k + 1..end].to_vec();
            let code_line =
                expected.last().and_then(|l| l.strip_prefix("[exit ")?.strip_suffix(']')?.parse::<i32>().ok());
            let status = match code_line {
                Some(code) => {
                    expected.pop();
                    code
                }
                None => 0,
            };
            let (out, code) = run(cmd, &dir);
            commands += 1;
            let actual: Vec<&str> = out.lines().collect();
            if code != status || !matches(&expected, &actual) {
                failures.push(format!(
                    "{rel}:{}: `{cmd}` exited {code} (expected {status}) and printed:\n{out}\n--- the document expects:\n{}",
                    b.start + k + 1,
                    expected.join("\n")
                ));
                let mut new: Vec<String> = actual.iter().map(|s| s.to_string()).collect();
                if code != 0 {
                    new.push(format!("[exit {code}]"));
                }
                edits.push((b.start + k + 1, end - k - 1, new));
            }
            k = end;
        }
    }
    if update && !edits.is_empty() {
        for (at, n, new) in edits.into_iter().rev() {
            lines.splice(at..at + n, new);
        }
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
        return commands;
    }
    assert!(
        failures.is_empty(),
        "{}\n\nrun `UPDATE_EXPECT=1 cargo test --test docs` if the change is intended",
        failures.join("\n\n")
    );
    commands
}

#[test]
fn the_readme_shows_what_the_commands_print() {
    assert!(check_document("README.md") >= 4);
}

#[test]
fn the_language_reference_shows_what_the_commands_print() {
    check_document("spec/LANGUAGE.md");
}

/// The tutorial, walked end to end from its own files: writing, checking, a refuted
/// obligation, a trace error, running, plotting and building a mission of its own.
#[test]
fn the_tutorial_walks_through_from_its_own_files() {
    let n = check_document("docs/tutorial.md");
    assert!(n >= 8, "{n} commands");
    let text = std::fs::read_to_string(Path::new(ROOT).join("docs/tutorial.md")).unwrap();
    for b in blocks(&text).iter().filter(|b| b.info == "console") {
        for l in b.lines.iter().filter(|l| l.starts_with("$ ")) {
            assert!(!l.contains("uav_case_study"), "the tutorial uses its own mission: {l}");
        }
    }
}

#[test]
fn the_matcher_honours_its_wildcards() {
    assert!(line_matches("took [..] ms", "took 4.2 ms"));
    assert!(!line_matches("took [..] ms", "took 4.2 s"));
    assert!(line_matches("[..] proved [..]", "case: 3 proved of 3"));
    let exp: Vec<String> = ["a", "...", "z"].iter().map(|s| s.to_string()).collect();
    assert!(matches(&exp, &["a", "b", "c", "z"]));
    assert!(matches(&exp, &["a", "z"]));
    assert!(!matches(&exp, &["a", "b"]));
    assert_eq!(words(r#"sortie run "a b" c"#), ["sortie", "run", "a b", "c"]);
}

/// The rows of the field table after `<!-- fields: BLOCK -->`: the backticked names in the
/// first column.
fn table_fields(text: &str, block: &str) -> Vec<String> {
    let marker = format!("<!-- fields: {block} -->");
    let Some(at) = text.find(&marker) else { panic!("spec/LANGUAGE.md has no field table for `{block}` ({marker})") };
    text[at..]
        .lines()
        .skip(3)
        .take_while(|l| l.starts_with('|'))
        .flat_map(|l| {
            l.split('|').nth(1).unwrap_or("").split('`').skip(1).step_by(2).map(str::to_string).collect::<Vec<_>>()
        })
        .collect()
}

/// Each item's table in spec/LANGUAGE.md lists exactly the fields (or clauses) the parser
/// and lowering accept: a field added to the language without its row fails here.
#[test]
fn the_language_reference_tables_list_every_field_the_parser_accepts() {
    let text = std::fs::read_to_string(Path::new(ROOT).join("spec/LANGUAGE.md")).unwrap();
    let mut all: Vec<(&str, &[&str])> = sortie::model::FIELDS.to_vec();
    all.push(("scenario", sortie::spec::parse::SCENARIO_CLAUSES));
    all.push(("variable", sortie::spec::parse::VARIABLE_CLAUSES));
    for (block, fields) in all {
        let mut documented = table_fields(&text, block);
        documented.sort();
        let mut accepted: Vec<String> = fields.iter().map(|f| f.to_string()).collect();
        accepted.sort();
        assert_eq!(documented, accepted, "spec/LANGUAGE.md's `{block}` table against what the parser accepts");
    }
}
