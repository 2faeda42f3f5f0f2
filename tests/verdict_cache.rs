//! The verdict cache (`src/cli/verdicts.rs`): a clean verdict is remembered and reused, a
//! changed spec is checked again, and a damaged entry is ignored and replaced.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh working folder with its own cache.
fn workdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sortie-verdict-cache-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(dir: &Path, spec: &Path, extra: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .arg("run")
        .arg(spec)
        .arg("--trace")
        .arg(root().join("spec/traces/case_study.csv"))
        .args(extra)
        .env("SORTIE_CACHE_DIR", dir.join("cache"))
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

fn entries(dir: &Path) -> Vec<PathBuf> {
    match std::fs::read_dir(dir.join("cache/verdicts")) {
        Ok(rd) => rd.map(|e| e.unwrap().path()).collect(),
        Err(_) => Vec::new(),
    }
}

#[test]
fn a_clean_verdict_is_reused_and_a_changed_spec_is_checked_again() {
    let dir = workdir("changed");
    let spec = dir.join("mission.mission");
    std::fs::copy(root().join("spec/uav_case_study.mission"), &spec).unwrap();
    let (code, first) = run(&dir, &spec, &[]);
    assert_eq!(code, 0, "{first}");
    assert_eq!(entries(&dir).len(), 1, "a clean check leaves one entry");
    let (code, second) = run(&dir, &spec, &[]);
    assert_eq!((code, &second), (0, &first), "a cached start decides as a checked one");
    // The same path, other bytes: a refuted spec is refused, not flown on the old verdict.
    std::fs::copy(root().join("spec/refuted/false_alarm.mission"), &spec).unwrap();
    let (code, out) = run(&dir, &spec, &[]);
    assert_ne!(code, 0, "{out}");
    assert!(out.contains("refuted obligations; the engine runs only specs that check clean"), "{out}");
    assert_eq!(entries(&dir).len(), 1, "a refuted verdict is not stored");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_damaged_entry_is_ignored_and_replaced() {
    let dir = workdir("damaged");
    let spec = root().join("spec/uav_case_study.mission");
    let (code, first) = run(&dir, &spec, &[]);
    assert_eq!(code, 0, "{first}");
    let entry = entries(&dir).pop().expect("an entry");
    let good = std::fs::read_to_string(&entry).unwrap();
    for bad in [good.replace("clean", "clea_"), String::new(), "sortie verdict 1\nverdict clean\n".into()] {
        std::fs::write(&entry, &bad).unwrap();
        let (code, out) = run(&dir, &spec, &[]);
        assert_eq!((code, &out), (0, &first));
        assert_eq!(std::fs::read_to_string(&entry).unwrap(), good, "the check rewrites the entry");
    }
    // --no-cache neither reads nor writes.
    std::fs::remove_file(&entry).unwrap();
    let (code, _) = run(&dir, &spec, &["--no-cache"]);
    assert_eq!(code, 0);
    assert!(entries(&dir).is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_cache_that_cannot_be_used_is_no_error() {
    let dir = workdir("unusable");
    let spec = root().join("spec/uav_case_study.mission");
    // `SORTIE_CACHE_DIR` names a regular file: nothing can be stored under it.
    std::fs::write(dir.join("cache"), "not a folder").unwrap();
    let (code, out) = run(&dir, &spec, &[]);
    assert_eq!(code, 0, "{out}");
    assert_eq!(std::fs::read_to_string(dir.join("cache")).unwrap(), "not a folder");
    // An oversized file where an entry would be is not read, and is replaced.
    std::fs::remove_file(dir.join("cache")).unwrap();
    run(&dir, &spec, &[]);
    let entry = entries(&dir).pop().expect("an entry");
    let good = std::fs::read_to_string(&entry).unwrap();
    std::fs::write(&entry, good.repeat(100)).unwrap();
    let (code, _) = run(&dir, &spec, &[]);
    assert_eq!(code, 0);
    assert_eq!(std::fs::read_to_string(&entry).unwrap(), good);
    let _ = std::fs::remove_dir_all(&dir);
}
