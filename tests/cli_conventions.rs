//! The CLI's conventions: every subcommand's `--help` ends with examples, shell completions
//! and man pages are generated from the same definition, and `--version` names the formats.

mod common;

use common::sortie;

/// The subcommands `sortie --help` lists (without `help`).
fn subcommands() -> Vec<String> {
    let help = String::from_utf8(sortie(&["--help"]).stdout).unwrap();
    let list = help.split("Commands:").nth(1).expect("a Commands section").split("\n\n").next().unwrap().to_string();
    list.lines().filter_map(|l| l.split_whitespace().next()).filter(|c| *c != "help").map(str::to_string).collect()
}

#[test]
fn every_subcommand_help_has_examples_that_name_it() {
    let subs = subcommands();
    assert!(subs.len() >= 12, "{subs:?}");
    for sub in &subs {
        let out = sortie(&[sub, "--help"]);
        assert!(out.status.success(), "{sub}");
        let help = String::from_utf8(out.stdout).unwrap();
        let examples =
            help.split("Examples:\n").nth(1).unwrap_or_else(|| panic!("`sortie {sub} --help` has no examples"));
        assert!(
            examples.lines().next().unwrap().trim_start().starts_with(&format!("sortie {sub}")),
            "{sub}: {examples}"
        );
    }
    let vision = String::from_utf8(sortie(&["vision", "--help"]).stdout).unwrap();
    for sub in ["motion", "labels", "homography", "track", "saliency", "path", "synth"] {
        assert!(vision.contains(sub), "{vision}");
        let help = String::from_utf8(sortie(&["vision", sub, "--help"]).stdout).unwrap();
        assert!(help.contains(&format!("Examples:\n  sortie vision {sub}")), "vision {sub}: {help}");
    }
}

#[test]
fn completions_are_generated_for_each_shell_and_know_every_subcommand() {
    let subs = subcommands();
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let out = sortie(&["completions", shell]);
        assert!(out.status.success(), "{shell}");
        let text = String::from_utf8(out.stdout).unwrap();
        for sub in &subs {
            assert!(text.contains(sub.as_str()), "{shell} completions lack `{sub}`");
        }
        assert!(text.contains("frac-bits") && text.contains("core-report"), "{shell}: options are completed too");
    }
    assert_eq!(sortie(&["completions", "tcsh"]).status.code(), Some(2));
}

#[test]
fn man_pages_are_generated_one_per_subcommand() {
    let dir = common::scratch_dir("man");
    let out = sortie(&["man", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{out:?}");
    for sub in subcommands().iter().map(|s| format!("sortie-{s}")).chain(["sortie".to_string()]) {
        let page = std::fs::read_to_string(dir.join(format!("{sub}.1"))).unwrap_or_else(|_| panic!("no {sub}.1"));
        assert!(page.starts_with(".ie") || page.contains(".TH"), "{sub}.1 is not a man page");
        assert!(page.contains(&sub.replace('-', "\\-")), "{sub}.1 does not name itself");
    }
    let check = std::fs::read_to_string(dir.join("sortie-check.1")).unwrap();
    assert!(check.contains("core\\-report") && check.contains("obligations"), "{check}");
    let top = sortie(&["man"]);
    assert!(String::from_utf8(top.stdout).unwrap().contains(".TH sortie"));
}

#[test]
fn the_version_names_the_language_and_the_formats() {
    let out = String::from_utf8(sortie(&["--version"]).stdout).unwrap();
    assert_eq!(
        out.trim(),
        format!(
            "sortie {} (spec language {}, mission bundle format {}, plan format {})",
            env!("CARGO_PKG_VERSION"),
            sortie::spec::LANGUAGE_VERSION,
            sortie::compiled::bundle::VERSION,
            sortie::compile::dump::VERSION
        )
    );
}
