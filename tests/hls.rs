//! The generated HLS C against the Rust fixed-point core: compiled with the system C
//! compiler (`-std=c99 -Wall -Wextra -Werror`), its testbench runs the golden vectors and
//! must match every output word. On the case study (the checked-in `vectors/` and
//! `fpga/uav_case_study/hls/`, which must be fresh) and on small random missions.

mod common;

use proptest::prelude::*;
use sortie::model::Model;
use std::path::Path;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const COMMAND: &str = "sortie fpga spec/uav_case_study.mission --out fpga/uav_case_study";

/// Writes the C and the vectors of `model` into `dir`, compiles, runs; the testbench's stdout.
fn simulate(model: &Model, frac_bits: u32, dir: &Path) -> String {
    let hls = sortie::fpga::generate(model, frac_bits, sortie::fpga::DEFAULT_LANES, "test").unwrap().unwrap().hls;
    let v = sortie::vectors::generate_bits(model, frac_bits).unwrap();
    for (name, text) in [
        ("decision_core.h", &hls.header),
        ("decision_core.c", &hls.source),
        ("tb.c", &hls.testbench),
        ("inputs.hex", &v.inputs),
        ("outputs.hex", &v.outputs),
    ] {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let exe = dir.join("tb");
    let cc = Command::new("cc")
        .args(["-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-o"])
        .arg(&exe)
        .arg(dir.join("tb.c"))
        .arg(dir.join("decision_core.c"))
        .output()
        .unwrap();
    assert!(cc.status.success(), "cc: {}", String::from_utf8_lossy(&cc.stderr));
    let run = Command::new(&exe).arg(dir.join("inputs.hex")).arg(dir.join("outputs.hex")).output().unwrap();
    let out = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(run.status.success(), "{out}");
    out
}

#[test]
fn the_case_study_c_matches_the_rust_fixed_point_core_on_every_vector() {
    let model = common::case_study();
    let out = simulate(&model, 30, &common::scratch_dir("hls-case"));
    assert!(out.starts_with("TESTBENCH OK 300 vectors"), "{out}");
}

#[test]
fn the_checked_in_hls_c_is_fresh() {
    let model = common::case_study();
    let hls = sortie::fpga::generate(&model, 30, sortie::fpga::DEFAULT_LANES, COMMAND).unwrap().unwrap().hls;
    let dir = Path::new(ROOT).join("fpga/uav_case_study/hls");
    let files = [("decision_core.h", &hls.header), ("decision_core.c", &hls.source), ("tb.c", &hls.testbench)];
    common::assert_fresh(&dir, &files, COMMAND);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn generated_c_matches_the_rust_core_on_random_missions(
        src in common::small_missions(),
        frac_bits in 12u32..=30,
    ) {
        let (model, _) = sortie::pipeline::load_model(&src).map_err(|d| TestCaseError::fail(format!("{d:?}\n{src}")))?;
        let out = simulate(&model, frac_bits, &common::scratch_dir(&format!("hls-random-{frac_bits}")));
        prop_assert!(out.starts_with("TESTBENCH OK"), "{}", out);
    }
}
