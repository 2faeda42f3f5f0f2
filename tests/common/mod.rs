//! Helpers shared by the integration tests: the binary, the case study, scratch files,
//! and CPTs built from random integer weights.

#![allow(dead_code)] // Each test binary uses its own subset.

use sortie::model::expand::decode;
use sortie::model::{Cpt, CptRow, Model, Parent, Q, RowMatch};
use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `sortie` binary from the repository root, without colours.
pub fn sortie(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("NO_COLOR", "1")
        .output()
        .expect("run sortie")
}

/// The shipped case-study model.
pub fn case_study() -> Model {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap();
    sortie::pipeline::load_model(&src).unwrap().0
}

/// Writes `text` to a scratch file unique to this process and returns its path.
pub fn scratch(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sortie-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    // Tests run in parallel and may write the same scratch file: write a private copy and
    // rename it into place, so a reader never sees half a file.
    let tmp = dir.join(format!("{name}.{:?}.tmp", std::thread::current().id()));
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, &path).unwrap();
    path
}

/// A complete CPT: one row per parent configuration (last parent fastest), each the
/// weights normalised as exact rationals (an all-zero row becomes uniform).
pub fn weighted_cpt(parents: Vec<Parent>, parent_cards: &[usize], weights: &[Vec<u32>]) -> Cpt {
    let rows = weights
        .iter()
        .enumerate()
        .map(|(cfg, w)| {
            let total: u32 = w.iter().sum();
            let probs = w
                .iter()
                .map(|&x| {
                    if total == 0 { Q::new(1.into(), (w.len() as i64).into()) } else { Q::new(x.into(), total.into()) }
                })
                .collect();
            CptRow { key: RowMatch::Pattern(decode(cfg, parent_cards).into_iter().map(Some).collect()), probs }
        })
        .collect();
    Cpt { parents, rows }
}
