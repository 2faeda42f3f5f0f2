//! Feasibility of placements against hand-computed cases: resources (percentages resolved
//! against the XC7Z020's real capacities), the LPT schedule on the CPU cores, and the
//! deadline, each exactly at and just past its limit.

use num_traits::ToPrimitive;
use sortie::model::placement::{Site, fit, lpt_makespan};
use sortie::model::{Model, Q};

/// A mission whose scenario S0 runs `tasks` (declared by `task_items`) on `platform`.
fn model(platform: &str, core: &str, task_items: &str, runs: &str) -> Model {
    let src = format!(
        r#"mission m {{
  slice 1 s
  horizon 2
}}
{platform}
{core}
signal hm "HM"
{task_items}
task emergency_landing {{
  sw {{
    latency 1 ms
  }}
}}
scenario S0 "nominal" {{
  run {runs}
  priority 2
}}
scenario Su "land" {{
  run emergency_landing
  priority 1
  emergency
}}
network {{
  chance health {{ok, failed}}
  sensor alarm {{off, on}} reads hm
  decision scenario {{S0, Su}}
  health {{ ok 0.9 failed 0.1 }}
  alarm | health {{
    ok: {{off 1}}
    failed: {{on 1}}
  }}
  scenario | health {{
    ok: {{S0 1}}
    failed: {{Su 1}}
  }}
}}
"#
    );
    match sortie::pipeline::load_model(&src) {
        Ok((m, _)) => m,
        Err(d) => panic!("test spec does not load: {d:?}\n{src}"),
    }
}

const ZYNQ: &str = "platform xc7z020 {\n  lut 53200\n  ff 106400\n  dsp 220\n  bram18 280\n  cpu_cores 2\n  clock 100 MHz\n  deadline 1000 ms\n}";
const PAPER_CORE: &str = "decision_core {\n  latency 42 ms\n  lut 32172\n  ff 7446\n  dsp 73\n  bram18 36\n}";

fn q(n: i64) -> Q {
    Q::from_integer(n.into())
}

#[test]
fn percentages_resolve_against_53200_luts() {
    let tasks = "task md {\n  sw {\n    latency 78 ms\n  }\n  hw {\n    latency 35 ms\n    lut 13%\n    ff 7%\n    bram18 28%\n  }\n}";
    let m = model(ZYNQ, PAPER_CORE, tasks, "md");
    let f = fit(&m, &m.scenarios[0], &[Site::Hw]);
    // 13% of 53,200 = 6,916 LUTs; 7% of 106,400 = 7,448 FFs; 28% of 280 = 78.4 BRAM18,
    // rounded up to 79 whole blocks.
    assert_eq!(f.fabric.lut, q(32172 + 6916));
    assert_eq!(f.fabric.ff, q(7446 + 7448));
    assert_eq!(f.fabric.bram18, q(36 + 79));
    assert_eq!(f.latency_ms, q(35 + 42));
    assert!(f.fits(), "{:?}", f.reasons);
}

#[test]
fn a_placement_that_exceeds_bram_only() {
    // 50% + 40% of 280 BRAM18 = 252, plus the core's 36 = 288 > 280; LUT, FF, DSP and the
    // deadline are far from their limits.
    let tasks = "task a {\n  hw {\n    latency 10 ms\n    lut 1%\n    bram18 50%\n  }\n}\ntask b {\n  hw {\n    latency 10 ms\n    lut 1%\n    bram18 40%\n  }\n}";
    let m = model(ZYNQ, PAPER_CORE, tasks, "a, b");
    let f = fit(&m, &m.scenarios[0], &[Site::Hw, Site::Hw]);
    let reason = f.infeasible().expect("BRAM is exceeded");
    assert_eq!(reason, "BRAM18 288 exceeds the device's 280");
    assert_eq!(f.fabric.bram18, q(288));
}

#[test]
fn a_placement_that_misses_the_deadline_only_because_both_sw_tasks_share_one_core() {
    let one_core = ZYNQ.replace("cpu_cores 2", "cpu_cores 1").replace("deadline 1000 ms", "deadline 150 ms");
    let two_cores = ZYNQ.replace("deadline 1000 ms", "deadline 150 ms");
    let tasks = "task a {\n  sw {\n    latency 60 ms\n  }\n}\ntask b {\n  sw {\n    latency 50 ms\n  }\n}";
    // One core: 60 + 50 = 110 ms, plus the core's 42 = 152 ms > 150 ms.
    let m = model(&one_core, PAPER_CORE, tasks, "a, b");
    let f = fit(&m, &m.scenarios[0], &[Site::Sw, Site::Sw]);
    assert_eq!(f.latency_ms, q(152));
    let reason = f.infeasible().expect("the deadline is missed");
    assert!(reason.starts_with("latency 152 ms exceeds the 150 ms deadline (SW 110 ms on 1 core(s)"), "{reason}");
    assert!(!reason.contains("exceeds the device"), "resources are fine: {reason}");
    // Two cores: the tasks run side by side, max(60, 50) + 42 = 102 ms.
    let m = model(&two_cores, PAPER_CORE, tasks, "a, b");
    let f = fit(&m, &m.scenarios[0], &[Site::Sw, Site::Sw]);
    assert_eq!(f.latency_ms, q(102));
    assert!(f.fits());
}

#[test]
fn a_placement_exactly_at_every_limit_fits() {
    // LUT: 32,172 + 21,028 = 53,200. FF: 7,446 + 98,954 = 106,400. DSP: 73 + 147 = 220.
    // BRAM18: 36 + 244 = 280. Latency: max(958 SW, 100 HW) + 42 = 1000 ms = the deadline.
    let tasks = "task a {\n  hw {\n    latency 100 ms\n    lut 21028\n    ff 98954\n    dsp 147\n    bram18 244\n  }\n}\ntask b {\n  sw {\n    latency 958 ms\n  }\n}";
    let m = model(ZYNQ, PAPER_CORE, tasks, "a, b");
    let f = fit(&m, &m.scenarios[0], &[Site::Hw, Site::Sw]);
    assert_eq!((f.fabric.lut.to_i64(), f.fabric.ff.to_i64()), (Some(53200), Some(106400)));
    assert_eq!((f.fabric.dsp.to_i64(), f.fabric.bram18.to_i64()), (Some(220), Some(280)));
    assert_eq!(f.latency_ms, q(1000));
    assert!(f.fits(), "{:?}", f.reasons);
    // One LUT more is one too many.
    let m = model(ZYNQ, PAPER_CORE, &tasks.replace("lut 21028", "lut 21029"), "a, b");
    let f = fit(&m, &m.scenarios[0], &[Site::Hw, Site::Sw]);
    assert_eq!(f.infeasible().as_deref(), Some("LUT 53201 exceeds the device's 53200"));
}

#[test]
fn a_task_without_the_chosen_implementation_is_ineligible() {
    let tasks = "task a {\n  sw {\n    latency 10 ms\n  }\n}";
    let m = model(ZYNQ, PAPER_CORE, tasks, "a");
    let f = fit(&m, &m.scenarios[0], &[Site::Hw]);
    assert_eq!(f.infeasible().as_deref(), Some("`a` has no HW implementation"));
}

#[test]
fn lpt_puts_each_task_on_the_least_loaded_core_longest_first() {
    // The textbook case where LPT is not optimal: 5,4,3,3,3 on two cores gives 5+3+... :
    // 5 -> c1, 4 -> c2, 3 -> c2 (7), 3 -> c1 (8), 3 -> c2 (10); the optimum would be 9.
    let jobs: Vec<Q> = [3, 5, 3, 4, 3].into_iter().map(q).collect();
    assert_eq!(lpt_makespan(&jobs, 2), q(10));
    assert_eq!(lpt_makespan(&jobs, 1), q(18));
    assert_eq!(lpt_makespan(&jobs, 8), q(5));
    assert_eq!(lpt_makespan(&[], 2), q(0));
}

/// Every figure a derived criterion can read, on the case study's S0 (motion detection,
/// pose estimation), against the arithmetic by hand: slice latencies with the 42 ms core,
/// fabric shares of what the core (32,172 LUT, 7,446 FF, 73 DSP, 36 BRAM18) leaves, energies
/// from the task blocks.
#[test]
fn placement_figures_match_the_hand_arithmetic() {
    use sortie::model::FigureKind;
    use sortie::model::placement::figure;
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap();
    let (m, _) = sortie::pipeline::load_model(&src).unwrap();
    let s0 = m.scenarios.iter().find(|s| s.id == "S0").unwrap();
    let at = |sites: [Site; 2], kind| {
        let f = fit(&m, s0, &sites);
        figure(&m, s0, &sites, &f, kind).unwrap().to_f64().unwrap()
    };
    let close = |a: f64, b: f64| assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    let (md_hw, all_sw) = ([Site::Hw, Site::Sw], [Site::Sw, Site::Sw]);
    let pe_hw = [Site::Sw, Site::Hw];
    // Latency: max(SW makespan on 2 cores, HW) + 42 ms.
    close(at(md_hw, FigureKind::Latency), 252.0 + 42.0);
    close(at(pe_hw, FigureKind::Latency), 127.0 + 42.0);
    // Speed-up against all-SW (252 + 42 ms).
    close(at(all_sw, FigureKind::Speedup), 1.0);
    close(at(pe_hw, FigureKind::Speedup), 294.0 / 169.0);
    // Area: LUT 6,916 of 21,028 free against BRAM18 79 of 244 free; the larger share.
    close(at(md_hw, FigureKind::Area), 6916.0 / 21028.0);
    close(at(pe_hw, FigureKind::Area), 87.0 / 244.0);
    close(at(all_sw, FigureKind::Area), 0.0);
    // Energy: 20 mJ (HW) + 230 mJ (SW).
    close(at(md_hw, FigureKind::Energy), 250.0);
    // Efficiency: (speed-up - 1) / area; 0 with nothing in fabric.
    close(at(pe_hw, FigureKind::Efficiency), (294.0 / 169.0 - 1.0) / (87.0 / 244.0));
    close(at(md_hw, FigureKind::Efficiency), 0.0);
    close(at(all_sw, FigureKind::Efficiency), 0.0);
}
