//! `sortie run --plot`: the case-study picture in SVG and PNG, and the copies under `docs/`
//! that the README shows are what the command draws today (`UPDATE_EXPECT=1` rewrites them).

mod common;

use std::path::Path;

fn plot(to: &str) -> std::process::Output {
    common::sortie(&["run", "spec/uav_case_study.mission", "--trace", "spec/traces/case_study.csv", "--plot", to])
}

fn draw(ext: &str) -> Vec<u8> {
    let out = std::env::temp_dir().join(format!("sortie-plot-{}.{ext}", std::process::id()));
    let o = plot(out.to_str().unwrap());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(&out).unwrap()
}

fn fresh(bytes: &[u8], docs: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(docs);
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&path, bytes).unwrap();
    }
    let old = std::fs::read(&path).unwrap_or_default();
    assert!(old == bytes, "{docs} is stale: UPDATE_EXPECT=1 cargo test --test plot");
}

#[test]
fn svg_plot_has_every_scenario_and_the_placements() {
    let svg = draw("svg");
    let text = String::from_utf8(svg.clone()).unwrap();
    assert!(text.starts_with("<svg"), "{}", &text[..80]);
    for s in ["S0", "S1", "S2", "S3", "S4", "S5", "S6", "Su"] {
        assert!(text.contains(&format!(">{s}<")) || text.contains(&format!(">\n{s}\n<")), "legend lacks {s}");
    }
    for label in ["MD=hw", "PE=sw", "RL=sw", "EL=sw", "MD = motion_detection"] {
        assert!(text.contains(label), "placement strip lacks {label}");
    }
    fresh(&svg, "docs/case_study.svg");
}

#[test]
fn png_plot_is_a_png_of_the_expected_size() {
    let png = draw("png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let width = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(png[20..24].try_into().unwrap());
    assert_eq!(width, 1100);
    assert!(height > 500, "{height}");
    fresh(&png, "docs/case_study.png");
}

#[test]
fn a_plot_needs_svg_or_png() {
    let o = plot("x.jpg");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("must end in .svg or .png"));
    assert!(o.stdout.is_empty());
}

#[test]
fn a_long_run_plot_says_where_the_placements_are() {
    let dir = std::env::temp_dir().join(format!("sortie-plot-long-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = common::sortie(&["trace", "spec/uav_case_study.mission", "--slices", "60", "--seed", "3"]);
    let csv = common::scratch("long_plot.csv", std::str::from_utf8(&trace.stdout).unwrap());
    let svg = dir.join("long.svg");
    let o = common::sortie(&[
        "run",
        "spec/uav_case_study.mission",
        "--trace",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("60 slices: the placement per slice is in the text, JSON and CSV output"));
    assert!(!text.contains("flown / placement"));
}
