//! The onboard core from C: `sortie build --emit-c` writes the case study's bundle as a
//! header, `tests/no_std_smoke` (a `#![no_std]` staticlib with no allocator) is linked into
//! `replay.c`, and the C program replays the shipped traces. Every slice's decision,
//! placement, posterior, prediction and log-likelihood must agree with `sortie run` from
//! the spec and from the `.bin` bundle, and with the golden decision file
//! `vectors/case_study_decisions.csv` (1e-12; regenerate with `UPDATE_EXPECT=1`).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
/// The paper's V.D trace, a nominal flight, and 200 sampled slices
/// (`sortie trace spec/uav_case_study.mission --slices 200 --seed 11 --missing 0.1`) that
/// visit seven scenarios and the failure rule.
const TRACES: [&str; 3] = ["spec/traces/case_study.csv", "spec/traces/nominal.csv", "spec/traces/sampled_200.csv"];

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(out.status.success(), "{cmd:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

fn sortie_ok(args: &[&str]) -> String {
    let out = common::sortie(args);
    assert!(out.status.success(), "sortie {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

/// Builds the staticlib (for `target`, or the host) and links the replay program against
/// `dir/mission.h` with `cc` and its flags.
fn replay_binary(dir: &Path, target: Option<&str>, cc: &str, flags: &[&str]) -> PathBuf {
    let manifest = Path::new(ROOT).join("tests/no_std_smoke/Cargo.toml");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut build = Command::new(cargo);
    build.args(["build", "--quiet", "--release", "--manifest-path"]).arg(&manifest);
    if let Some(t) = target {
        build.args(["--target", t]);
    }
    run(&mut build);
    let lib = match target {
        Some(t) => format!("tests/no_std_smoke/target/{t}/release/libno_std_smoke.a"),
        None => "tests/no_std_smoke/target/release/libno_std_smoke.a".into(),
    };
    let exe = dir.join(if target.is_some() { "replay.elf" } else { "replay" });
    run(Command::new(cc)
        .args(flags)
        .args(["-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(dir)
        .arg("-o")
        .arg(&exe)
        .arg(Path::new(ROOT).join("tests/no_std_smoke/replay.c"))
        .arg(Path::new(ROOT).join(lib))
        .args(["-lm", "-Wl,--gc-sections"]));
    exe
}

/// Rows of cells; numbers compared to 1e-12, everything else exactly.
fn assert_same(what: &str, got: &str, want: &str) {
    let (g, w): (Vec<&str>, Vec<&str>) = (got.lines().collect(), want.lines().collect());
    assert_eq!(g.len(), w.len(), "{what}: {} rows, expected {}", g.len(), w.len());
    assert!(g.len() > 1, "{what}: no slices");
    for (k, (a, b)) in g.iter().zip(&w).enumerate() {
        let (ca, cb): (Vec<&str>, Vec<&str>) = (a.split(',').collect(), b.split(',').collect());
        assert_eq!(ca.len(), cb.len(), "{what} row {k}: {a} vs {b}");
        for (x, y) in ca.iter().zip(&cb) {
            let same = match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(p), Ok(q)) => p == q || (p - q).abs() <= 1e-12,
                _ => x == y,
            };
            assert!(same, "{what} row {k}: `{x}` vs `{y}`\n  {a}\n  {b}");
        }
    }
}

/// The C replay's rows with its one `placement` column (the bundle's name of the
/// alternative, `task=site ...`) spread over `sortie run`'s one column per task, whose
/// header `want_header` names them (`place_TASK`).
fn per_task(c_csv: &str, want_header: &str) -> String {
    let tasks: Vec<&str> = want_header.split(',').filter_map(|c| c.strip_prefix("place_")).collect();
    let mut lines = c_csv.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let at = header.iter().position(|c| *c == "placement").expect("the C replay prints a placement column");
    let mut out = format!("{want_header}\n");
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let pairs: Vec<(&str, &str)> = cells[at].split(' ').filter_map(|p| p.split_once('=')).collect();
        let sites: Vec<&str> =
            tasks.iter().map(|t| pairs.iter().find(|(n, _)| n == t).map_or("", |(_, s)| *s)).collect();
        let row: Vec<String> = cells[..at]
            .iter()
            .map(|c| c.to_string())
            .chain([sites.join(",")])
            .chain(cells[at + 1..].iter().map(|c| c.to_string()))
            .collect();
        out.push_str(&format!("{}\n", row.join(",")));
    }
    out
}

#[test]
fn the_c_replay_of_the_bundle_agrees_with_sortie_run_on_every_slice() {
    let dir = std::env::temp_dir().join(format!("sortie-c-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (bin, header) = (dir.join("mission.bin"), dir.join("mission.h"));
    let spec = "spec/uav_case_study.mission";
    sortie_ok(&["build", spec, "-o", bin.to_str().unwrap(), "--emit-c", header.to_str().unwrap()]);
    let replay = replay_binary(&dir, None, "cc", &[]);
    let mut golden = String::new();
    for trace in TRACES {
        let from_spec = sortie_ok(&["run", spec, "--trace", trace, "--format", "csv"]);
        let from_bundle = sortie_ok(&["run", bin.to_str().unwrap(), "--trace", trace, "--format", "csv"]);
        let from_c = run(Command::new(&replay).arg(Path::new(ROOT).join(trace)));
        let from_c = per_task(&from_c, from_spec.lines().next().unwrap_or_default());
        assert_eq!(from_bundle, from_spec, "{trace}: `run` from the bundle differs from `run` from the spec");
        assert_same(&format!("{trace}: C replay vs sortie run"), &from_c, &from_spec);
        golden.push_str(&format!("# {trace}\n{from_spec}"));
    }
    let path = Path::new(ROOT).join("vectors/case_study_decisions.csv");
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&path, &golden).unwrap();
    }
    let want = std::fs::read_to_string(&path)
        .unwrap_or_else(|_| panic!("{} is missing: run UPDATE_EXPECT=1 cargo test --test c_replay", path.display()));
    assert_same("golden vectors/case_study_decisions.csv (UPDATE_EXPECT=1 cargo test --test c_replay)", &golden, &want);
}

/// Hysteresis and dwell run in the C core too: the flickering target of
/// `spec/examples/hysteresis.mission` is held the same slices, with the same waiting scenario.
#[test]
fn the_c_replay_holds_the_scenarios_sortie_run_holds() {
    let dir = std::env::temp_dir().join(format!("sortie-c-replay-hold-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (bin, header) = (dir.join("mission.bin"), dir.join("mission.h"));
    let (spec, trace) = ("spec/examples/hysteresis.mission", "spec/traces/flicker.csv");
    sortie_ok(&["build", spec, "-o", bin.to_str().unwrap(), "--emit-c", header.to_str().unwrap()]);
    let replay = replay_binary(&dir, None, "cc", &[]);
    let from_spec = sortie_ok(&["run", spec, "--trace", trace, "--format", "csv"]);
    let from_c = run(Command::new(&replay).arg(Path::new(ROOT).join(trace)));
    let from_c = per_task(&from_c, from_spec.lines().next().unwrap_or_default());
    assert_same("hysteresis: C replay vs sortie run", &from_c, &from_spec);
    let held = from_spec.lines().filter(|l| l.ends_with(",S0")).count();
    assert!(held >= 3, "the flicker holds S1 against S0 in several slices:\n{from_spec}");
}

/// What the regions hold is core state in C too: the reconfiguration example loads the
/// same bitstreams the same slices, with the same load times.
#[test]
fn the_c_replay_loads_what_sortie_run_loads() {
    let dir = std::env::temp_dir().join(format!("sortie-c-replay-regions-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (bin, header) = (dir.join("mission.bin"), dir.join("mission.h"));
    let spec = "spec/examples/reconfiguration.mission";
    let csv = "t,target_seen,hm_alarm\n0,yes,off\n1,no,off\n2,no,off\n3,yes,off\n4,yes,off\n5,no,on\n";
    let trace = dir.join("switching.csv");
    std::fs::write(&trace, csv).unwrap();
    sortie_ok(&["build", spec, "-o", bin.to_str().unwrap(), "--emit-c", header.to_str().unwrap()]);
    let replay = replay_binary(&dir, None, "cc", &[]);
    let from_spec = sortie_ok(&["run", spec, "--trace", trace.to_str().unwrap(), "--format", "csv"]);
    let from_c = run(Command::new(&replay).arg(&trace));
    let from_c = per_task(&from_c, from_spec.lines().next().unwrap_or_default());
    assert_same("regions: C replay vs sortie run", &from_c, &from_spec);
    let loading = from_spec.lines().skip(1).filter(|l| !l.ends_with(",0")).count();
    assert!(loading >= 2, "the trace switches the region: \n{from_spec}");
}

/// A mission named in five scripts (`spec/examples/rescue_unicode.mission`): the header's
/// `#define`s escape the names into portable C (compiled with `-Wall -Wextra -Werror`, so a
/// macro defined twice fails), and the replay prints the bundle's UTF-8 names as `run` does.
#[test]
fn the_c_replay_of_a_mission_named_in_any_script_prints_its_names() {
    let dir = std::env::temp_dir().join(format!("sortie-c-replay-unicode-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (bin, header) = (dir.join("mission.bin"), dir.join("mission.h"));
    let (spec, trace) = ("spec/examples/rescue_unicode.mission", "spec/traces/rescue_unicode.csv");
    sortie_ok(&["build", spec, "-o", bin.to_str().unwrap(), "--emit-c", header.to_str().unwrap()]);
    let h = std::fs::read_to_string(&header).unwrap();
    for define in [
        "#define SORTIE_SCENARIO__u635c_u7d22 0 /* 捜索 */",
        "#define SORTIE_SCENARIO_suivre 1",
        "#define SORTIE_VAR_Person 1",
    ] {
        assert!(h.contains(define), "`{define}` in the header:\n{h}");
    }
    let macros: Vec<&str> =
        h.lines().filter_map(|l| l.strip_prefix("#define ")).filter_map(|l| l.split(' ').next()).collect();
    assert!(macros.iter().all(|m| m.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')), "{macros:?}");
    let replay = replay_binary(&dir, None, "cc", &[]);
    let from_spec = sortie_ok(&["run", spec, "--trace", trace, "--format", "csv"]);
    let from_c = run(Command::new(&replay).arg(Path::new(ROOT).join(trace)));
    for name in ["捜索", "посадка", "動き検出=hw"] {
        assert!(from_c.contains(name), "the replay prints `{name}`:\n{from_c}");
    }
    let from_c = per_task(&from_c, from_spec.lines().next().unwrap_or_default());
    assert_same("rescue_unicode: C replay vs sortie run", &from_c, &from_spec);
}

#[test]
fn a_corrupt_bundle_is_exit_2_with_the_byte_offset_and_a_refuted_spec_is_not_built() {
    let dir = std::env::temp_dir().join(format!("sortie-bad-bundle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bin = dir.join("mission.bin");
    sortie_ok(&["build", "spec/uav_case_study.mission", "-o", bin.to_str().unwrap()]);
    let mut bytes = std::fs::read(&bin).unwrap();
    bytes[300] ^= 0x40;
    let bad = dir.join("bad.bin");
    std::fs::write(&bad, &bytes).unwrap();
    let out = common::sortie(&["run", bad.to_str().unwrap(), "--trace", "spec/traces/case_study.csv"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("invalid bundle at byte 20: checksum mismatch"), "{err}");
    assert!(out.stdout.is_empty(), "nothing is printed from a bad bundle");
    let truncated = dir.join("short.bin");
    std::fs::write(&truncated, &bytes[..1000]).unwrap();
    let out = common::sortie(&["run", truncated.to_str().unwrap(), "--trace", "spec/traces/case_study.csv"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("invalid bundle at byte 16: the bundle declares"), "{err}");
    // A bundle without the spec's text cannot be reported from; `build` needs an output,
    // and two different ones.
    let stripped = dir.join("stripped.bin");
    sortie_ok(&["build", "spec/uav_case_study.mission", "-o", stripped.to_str().unwrap(), "--no-source"]);
    let out = common::sortie(&["run", stripped.to_str().unwrap(), "--trace", "spec/traces/case_study.csv"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("built with --no-source"), "{err}");
    let same = dir.join("same");
    let out = common::sortie(&[
        "build",
        "spec/uav_case_study.mission",
        "-o",
        same.to_str().unwrap(),
        "--emit-c",
        same.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("name the same file") && !same.exists());
    let out = common::sortie(&["build", "spec/uav_case_study.mission"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nothing to write"));
    let refuted = dir.join("refuted.bin");
    let out = common::sortie(&["build", "spec/refuted/false_alarm.mission", "-o", refuted.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("refuted obligations"), "{err}");
    assert!(!refuted.exists(), "no bundle is written for a refuted spec");
}

/// The same replay on an emulated Cortex-A9, bare metal: the staticlib for
/// `armv7a-none-eabi` (soft float), newlib with semihosting for the C side, QEMU's
/// `realview-pbx-a9` board. Not in CI (it needs `rustup target add armv7a-none-eabi` and
/// the Debian packages gcc-arm-none-eabi, libnewlib-arm-none-eabi and qemu-system-arm):
/// `cargo test --test c_replay -- --ignored`.
#[test]
#[ignore = "needs the armv7a-none-eabi target, gcc-arm-none-eabi and qemu-system-arm"]
fn the_replay_on_an_emulated_cortex_a9_agrees_with_sortie_run() {
    let dir = std::env::temp_dir().join(format!("sortie-a9-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let header = dir.join("mission.h");
    let spec = "spec/uav_case_study.mission";
    sortie_ok(&["build", spec, "--emit-c", header.to_str().unwrap()]);
    let flags = ["-mcpu=cortex-a9", "-marm", "-mfloat-abi=soft", "-mno-unaligned-access", "--specs=rdimon.specs"];
    let elf = replay_binary(&dir, Some("armv7a-none-eabi"), "arm-none-eabi-gcc", &flags);
    for trace in TRACES {
        let from_spec = sortie_ok(&["run", spec, "--trace", trace, "--format", "csv"]);
        let semihosting = format!("enable=on,target=native,arg=replay,arg={trace}");
        let from_a9 = run(Command::new("qemu-system-arm")
            .args(["-M", "realview-pbx-a9", "-cpu", "cortex-a9", "-m", "256M", "-nographic"])
            .args(["-monitor", "none", "-serial", "none", "-semihosting-config", &semihosting, "-kernel"])
            .arg(&elf)
            .env("QEMU_AUDIO_DRV", "none")
            .current_dir(ROOT));
        let from_a9 = per_task(&from_a9, from_spec.lines().next().unwrap_or_default());
        assert_same(&format!("{trace}: Cortex-A9 replay vs sortie run"), &from_a9, &from_spec);
    }
}
