//! The generated Verilog against the Rust fixed-point core: simulated with iverilog
//! (`-g2005`), its testbench runs the golden vectors through the core's register map and
//! must match every output word, and `verilator --lint-only -Wall` must print nothing. On
//! the case study (the checked-in `fpga/uav_case_study/verilog/` must be fresh) and on a few
//! random missions.

mod common;

use proptest::prelude::*;
use sortie::model::Model;
use std::path::Path;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const COMMAND: &str = "sortie fpga spec/uav_case_study.mission --out fpga/uav_case_study";

/// Writes the Verilog and the vectors of `model` into `dir`, simulates; the testbench's stdout.
pub fn simulate(model: &Model, frac_bits: u32, dir: &Path) -> String {
    simulate_on(model, frac_bits, sortie::fpga::DEFAULT_LANES, dir)
}

/// `simulate` on `lanes` multipliers.
pub fn simulate_on(model: &Model, frac_bits: u32, lanes: usize, dir: &Path) -> String {
    let v = sortie::fpga::generate(model, frac_bits, lanes, "test").unwrap().unwrap().verilog;
    let vectors = sortie::vectors::generate_bits(model, frac_bits).unwrap();
    for (name, text) in v
        .files
        .iter()
        .map(|(n, t)| (n.as_str(), t))
        .chain([("inputs.hex", &vectors.inputs), ("outputs.hex", &vectors.outputs)])
    {
        std::fs::write(dir.join(name), text).unwrap();
    }
    common::lint_and_simulate(dir)
}

#[test]
fn the_case_study_verilog_matches_the_rust_fixed_point_core_on_every_vector() {
    let model = common::case_study();
    let out = simulate(&model, 30, &common::scratch_dir("verilog-case"));
    let line: Vec<&str> = out.lines().filter(|l| l.starts_with("TESTBENCH OK") || l.starts_with("FAILED")).collect();
    assert_eq!(line.len(), 1, "{out}");
    assert!(line[0].starts_with("TESTBENCH OK 300 vectors"), "{out}");
    // No case-study vector fails safe, so the longest slice is the nominal one the
    // generator counts.
    let cycles =
        sortie::fpga::generate(&model, 30, sortie::fpga::DEFAULT_LANES, "test").unwrap().unwrap().verilog.cycles;
    assert!(line[0].ends_with(&format!("at most {cycles} cycles a slice")), "{out} (expected {cycles})");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, ..ProptestConfig::default() })]

    #[test]
    fn generated_verilog_matches_the_rust_core_on_random_missions(
        src in common::small_missions(),
        frac_bits in 12u32..=30,
        lanes in 1usize..=6,
    ) {
        let (model, _) = sortie::pipeline::load_model(&src).map_err(|d| TestCaseError::fail(format!("{d:?}")))?;
        let dir = common::scratch_dir(&format!("verilog-random-{frac_bits}-{lanes}"));
        let out = simulate_on(&model, frac_bits, lanes, &dir);
        prop_assert!(out.contains("TESTBENCH OK"), "{}", out);
    }
}

/// More lanes, fewer cycles: the same case study on 1, 2 and 8 multipliers is still
/// bit-exact, and its slice is shorter with every lane added (the schedule uses them).
#[test]
fn the_case_study_is_bit_exact_on_any_number_of_lanes_and_faster_on_more() {
    let model = common::case_study();
    let mut last = usize::MAX;
    for lanes in [1, 2, 8] {
        let out = simulate_on(&model, 30, lanes, &common::scratch_dir(&format!("verilog-lanes-{lanes}")));
        let cycles = sortie::fpga::generate(&model, 30, lanes, "test").unwrap().unwrap().verilog.cycles;
        assert!(out.contains(&format!("TESTBENCH OK 300 vectors, at most {cycles} cycles")), "{lanes} lanes: {out}");
        assert!(cycles < last, "{lanes} lanes: {cycles} cycles, not fewer than {last}");
        last = cycles;
    }
}

#[test]
fn the_checked_in_verilog_is_fresh() {
    let model = common::case_study();
    let v = sortie::fpga::generate(&model, 30, sortie::fpga::DEFAULT_LANES, COMMAND).unwrap().unwrap().verilog;
    let dir = Path::new(ROOT).join("fpga/uav_case_study/verilog");
    let files: Vec<(&str, &String)> = v.files.iter().map(|(n, t)| (n.as_str(), t)).collect();
    common::assert_fresh(&dir, &files, COMMAND);
}

/// `sortie fpga --synth --format json` on the case study (yosys `synth_xilinx`): the figures
/// equal the checked-in `fpga/uav_case_study/synth_report.txt` and stay under the paper's
/// Table I (32,172 LUTs, 73 DSP48E1, 36 BRAM).
#[test]
fn synthesis_figures_match_the_checked_in_report() {
    let out = common::scratch_dir("synth");
    let o = common::sortie(&[
        "fpga",
        "spec/uav_case_study.mission",
        "--out",
        out.to_str().unwrap(),
        "--synth",
        "--format",
        "json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let figures: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in ["lut", "ff", "dsp", "bram18", "cycles", "clock_mhz", "us_per_slice", "error_bound", "frac_bits"] {
        assert!(figures[key].is_number(), "{key} missing: {figures}");
    }
    let body = |text: &str| text.lines().filter(|l| !l.starts_with('#')).map(str::to_string).collect::<Vec<_>>();
    let fresh = std::fs::read_to_string(out.join("synth_report.txt")).unwrap();
    let checked_in = std::fs::read_to_string(Path::new(ROOT).join("fpga/uav_case_study/synth_report.txt")).unwrap();
    assert_eq!(
        body(&fresh),
        body(&checked_in),
        "fpga/uav_case_study/synth_report.txt is stale: run `{COMMAND} --synth`"
    );
    // The goals: under 10% of the paper's 32,172 LUTs, at most 300 cycles (3 us at 100 MHz).
    assert!(figures["lut"].as_u64().unwrap() < 3_217 && figures["dsp"].as_u64().unwrap() < 73, "{figures}");
    assert!(figures["cycles"].as_u64().unwrap() <= 300, "{figures}");
    assert!(figures["bram18"].as_u64().unwrap() < 72, "{figures}");
    assert!(figures["us_per_slice"].as_f64().unwrap() < 10.0, "{figures}");
}

/// The C header software includes gives the offsets `regmap.json` lists (the map the slave
/// decodes, which the cocotb suite reads): compiled with `cc`, every register's macro
/// printed and compared.
#[test]
fn the_c_header_and_regmap_json_give_the_same_offsets() {
    let v = sortie::fpga::generate(&common::case_study(), 30, sortie::fpga::DEFAULT_LANES, "test")
        .unwrap()
        .unwrap()
        .verilog;
    let file = |name: &str| v.files.iter().find(|(n, _)| n == name).map(|(_, t)| t.clone()).unwrap();
    let map: serde_json::Value = serde_json::from_str(&file("regmap.json")).unwrap();
    assert_eq!(map["top"], "decision_core");
    let registers = map["registers"].as_array().unwrap();
    // The C expression for each register's offset, by its name in the map.
    let count = |prefix: &str| registers.iter().filter(|r| r["name"].as_str().unwrap().starts_with(prefix)).count();
    let mut exprs: Vec<String> = Vec::new();
    for r in registers {
        let name = r["name"].as_str().unwrap();
        let index = |prefix: &str| {
            registers.iter().filter(|x| x["name"].as_str().unwrap().starts_with(prefix)).position(|x| x == r)
        };
        exprs.push(if name.starts_with("evidence.") {
            format!("SORTIE_REG_EVIDENCE({})", index("evidence.").unwrap())
        } else if name.starts_with("belief[") {
            format!("SORTIE_REG_BELIEF({})", index("belief[").unwrap())
        } else if name.starts_with("posterior.") {
            format!("SORTIE_REG_POSTERIOR({})", index("posterior.").unwrap())
        } else if name.starts_with("external.") {
            format!("SORTIE_REG_EXTERNAL({})", index("external.").unwrap())
        } else {
            format!("SORTIE_REG_{}", name.to_uppercase())
        });
    }
    assert_eq!((count("evidence."), count("belief["), count("posterior."), count("external.")), (15, 32, 8, 4));
    let dir = common::scratch_dir("regs-header");
    std::fs::write(dir.join("decision_core_regs.h"), file("decision_core_regs.h")).unwrap();
    let prints: String = exprs.iter().map(|e| format!("  printf(\"%u\\n\", (unsigned)({e}));\n")).collect();
    std::fs::write(
        dir.join("offsets.c"),
        format!("#include <stdio.h>\n#include \"decision_core_regs.h\"\nint main(void) {{\n{prints}  return 0;\n}}\n"),
    )
    .unwrap();
    let cc = Command::new("cc")
        .args(["-std=c99", "-Wall", "-Werror", "-o", "offsets", "offsets.c"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(cc.status.success(), "{}", String::from_utf8_lossy(&cc.stderr));
    let run = Command::new(dir.join("offsets")).output().unwrap();
    let got: Vec<u64> = String::from_utf8_lossy(&run.stdout).lines().map(|l| l.parse().unwrap()).collect();
    let want: Vec<u64> = registers.iter().map(|r| r["offset"].as_u64().unwrap()).collect();
    assert_eq!(got, want);
    // The control layout is the HLS kernel's.
    assert_eq!(&want[..5], &[0x00, 0x04, 0x08, 0x0c, 0x10]);
}
