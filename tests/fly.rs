//! `sortie fly`, the closed loop from pixels: the case study rendered from its timeline and
//! flown reproduces the paper's decisions and placements (the ones `tests/case_study.rs`
//! asserts for the hand-written trace); only the scheduled tasks' sensors are observed; the
//! loop's posteriors are what `run` computes from the evidence it reports; an hour-long
//! sortie runs in bounded memory, and missing or truncated frames leave sensors unobserved
//! with a warning.

mod common;

use approx::assert_abs_diff_eq;
use serde_json::Value;
use sortie::model::{Model, Reads, VarKind};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sortie-fly-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn ok(o: &std::process::Output) -> String {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn synth(spec: &str, timeline: &str, out: &Path, size: Option<(u32, u32)>) {
    let mut args = vec!["vision", "synth", "--mission", spec, "--timeline", timeline, "--out", out.to_str().unwrap()];
    let (w, h) = size.map(|(w, h)| (w.to_string(), h.to_string())).unwrap_or_default();
    if size.is_some() {
        args.extend(["--width", &w, "--height", &h]);
    }
    ok(&common::sortie(&args));
}

fn fly(spec: &str, frames: &Path, format: &str) -> std::process::Output {
    let cam = |c: &str| format!("{c}={}", frames.join(c).display());
    let sources = frames.join("sources.csv");
    common::sortie(&[
        "fly",
        spec,
        "--camera",
        &cam("front"),
        "--camera",
        &cam("bottom"),
        "--sources",
        sources.to_str().unwrap(),
        "--format",
        format,
    ])
}

fn steps(json: &str) -> Vec<Value> {
    let v: Value = serde_json::from_str(json).unwrap();
    v["steps"].as_array().unwrap().clone()
}

fn placement(step: &Value) -> BTreeSet<(String, String)> {
    step["placement"].as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_str().unwrap().to_string())).collect()
}

/// Rendered once per test binary run: three tests read it.
fn case_study_frames() -> PathBuf {
    static ONCE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    ONCE.get_or_init(|| {
        let out = dir("case");
        synth("spec/uav_case_study.mission", "spec/traces/case_study_timeline.csv", &out, None);
        out
    })
    .clone()
}

fn flown_case_study() -> Vec<Value> {
    static ONCE: std::sync::OnceLock<Vec<Value>> = std::sync::OnceLock::new();
    ONCE.get_or_init(|| steps(&ok(&fly("spec/uav_case_study.mission", &case_study_frames(), "json")))).clone()
}

#[test]
fn the_rendered_case_study_flies_the_papers_decisions_and_placements() {
    let flown = flown_case_study();
    let replayed = steps(&ok(&common::sortie(&[
        "run",
        "spec/uav_case_study.mission",
        "--trace",
        "spec/traces/case_study.csv",
        "--format",
        "json",
    ])));
    assert_eq!(flown.len(), replayed.len());
    for (t, (f, r)) in flown.iter().zip(&replayed).enumerate() {
        assert_eq!(f["decision"], r["decision"], "t={t}");
        assert_eq!(placement(f), placement(r), "t={t}");
        // The hand-written trace observes what the scheduled tasks see, so up to the link
        // loss at 9 s (which the trace does not have) the posteriors are the same.
        if t < 9 {
            for (k, p) in r["posterior"].as_object().unwrap() {
                assert!((f["posterior"][k].as_f64().unwrap() - p.as_f64().unwrap()).abs() <= 1e-12, "t={t} {k}");
            }
        }
    }
    // The paper's figures, as tests/case_study.rs asserts them of the trace.
    let want = ["S0", "S0", "S0", "S0", "S1", "S0", "S0", "S0", "Su", "Su"];
    for (t, s) in flown.iter().enumerate() {
        assert_eq!(s["decision"], want[t], "t={t}");
    }
    for s in &flown[..4] {
        let p = s["posterior"]["S0"].as_f64().unwrap();
        assert!((0.85..=0.95).contains(&p), "P(S0 | e) = {p}");
    }
    for s in &flown[8..] {
        assert!(s["posterior"]["Su"].as_f64().unwrap() > 0.999);
    }
    // Each slice flies the previous slice's decision (slice 0: the decision on nothing).
    for t in 1..flown.len() {
        assert_eq!(flown[t]["flown"], flown[t - 1]["decision"], "t={t}");
    }
}

/// The sensors a task run of `step` may give: those reading its task (on its camera).
fn readable(model: &Model, step: &Value) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for task in step["tasks"].as_array().unwrap() {
        let t = model.tasks.iter().position(|x| x.name == task["task"].as_str().unwrap()).unwrap();
        let cam = task["camera"].as_str().map(|c| model.cameras.iter().position(|k| k.name == c).unwrap());
        for v in &model.dbn.vars {
            if let Some(Reads::Task(rt, rc)) = v.reads
                && rt == t
                && v.above.is_some()
                && (rc.is_none() || cam.is_none() || rc.map(|c| c.0) == cam)
            {
                out.insert(v.name.clone());
            }
        }
    }
    out
}

#[test]
fn only_the_scheduled_tasks_sensors_are_observed_and_they_see_the_world() {
    let model = common::case_study();
    let flown = flown_case_study();
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(case_study_frames().join("truth.json")).unwrap()).unwrap();
    let truth = truth["slices"].as_array().unwrap();
    for (t, s) in flown.iter().enumerate() {
        let observed: BTreeSet<String> = s["tasks"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|x| x["evidence"].as_object().unwrap().keys().cloned().collect::<Vec<_>>())
            .collect();
        assert_eq!(observed, readable(&model, s), "t={t}: every sensor of a task that ran, and only those");
        let objects = |cam: &str| {
            truth[t]["cameras"].as_array().unwrap().iter().find(|c| c["camera"] == cam).unwrap()["objects"]
                .as_array()
                .unwrap()
                .len()
        };
        let front_motion = s["tasks"].as_array().unwrap().iter().find_map(|x| x["evidence"].get("front_motion"));
        if let Some(seen) = front_motion {
            assert_eq!(seen == "yes", objects("front") > 0, "t={t}: front motion against the truth");
        }
    }
    // The obstacle at 4 s is seen by S0's front motion detection; at 5 s S1 labels regions
    // on the front camera and watches the ground, and sees nothing.
    let ev = |t: usize, var: &str| -> Option<String> {
        flown[t]["tasks"].as_array().unwrap().iter().find_map(|x| x["evidence"][var].as_str().map(String::from))
    };
    assert_eq!(ev(4, "front_motion").as_deref(), Some("yes"));
    assert_eq!(ev(5, "obstacle_region").as_deref(), Some("no"));
    assert_eq!(ev(5, "ground_motion").as_deref(), Some("no"));
    assert_eq!(ev(5, "front_motion"), None, "S1 runs no motion detection on the front camera");
    // The ground target from 6 s is in the bottom camera, but S0 runs no motion detection
    // there: nothing observes it.
    assert!(
        truth[6]["cameras"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["camera"] == "bottom" && !c["objects"].as_array().unwrap().is_empty())
    );
    assert_eq!(ev(6, "ground_motion"), None);
}

#[test]
fn the_loop_filters_exactly_the_evidence_it_reports() {
    // An independent replay: the evidence fly reports (its tasks' and the sources'), as a
    // trace for `run`, gives the same posteriors.
    let model = common::case_study();
    let flown = flown_case_study();
    let observed: Vec<&str> = model
        .dbn
        .vars
        .iter()
        .filter(|v| matches!(v.kind, VarKind::Sensor | VarKind::Source))
        .map(|v| v.name.as_str())
        .collect();
    let sources = std::fs::read_to_string(case_study_frames().join("sources.csv")).unwrap();
    let src_rows: Vec<Vec<&str>> = sources.lines().map(|l| l.split(',').collect()).collect();
    let mut trace = format!("t,{}\n", observed.join(","));
    for (t, s) in flown.iter().enumerate() {
        let cells: Vec<String> = observed
            .iter()
            .map(|&name| {
                let from_task = s["tasks"].as_array().unwrap().iter().find_map(|x| x["evidence"][name].as_str());
                let col = src_rows[0].iter().position(|c| *c == name);
                from_task.or(col.map(|c| src_rows[t + 1][c])).unwrap_or("").to_string()
            })
            .collect();
        trace.push_str(&format!("{t},{}\n", cells.join(",")));
    }
    let path = common::scratch("fly_replay.csv", &trace);
    let replayed = steps(&ok(&common::sortie(&[
        "run",
        "spec/uav_case_study.mission",
        "--trace",
        path.to_str().unwrap(),
        "--format",
        "json",
    ])));
    for (t, (f, r)) in flown.iter().zip(&replayed).enumerate() {
        for (k, p) in r["posterior"].as_object().unwrap() {
            let q = f["posterior"][k].as_f64().unwrap();
            assert!((q - p.as_f64().unwrap()).abs() <= 1e-12, "t={t} {k}");
        }
        assert_eq!(f["log_likelihood"], r["log_likelihood"], "t={t}");
    }
}

/// The case study with both cameras at one frame a second, for a long sortie at low
/// resolution.
fn slow_cameras() -> PathBuf {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap();
    let src = src.replace("rate 20 Hz", "rate 1 Hz");
    assert_eq!(src.matches("rate 1 Hz").count(), 2);
    common::scratch("slow_cameras.mission", &src)
}

fn summary_line(stderr: &str) -> &str {
    stderr.lines().find(|l| l.starts_with("flight: ")).expect("a summary line")
}

fn peak_rss(stderr: &str) -> f64 {
    let line = summary_line(stderr);
    let at = line.find("peak RSS ").unwrap() + "peak RSS ".len();
    line[at..].trim_end_matches(" MB").parse().unwrap()
}

#[test]
fn an_hour_long_sortie_runs_in_bounded_memory_and_survives_bad_frames() {
    let spec = slow_cameras();
    let spec = spec.to_str().unwrap();
    let timeline = "start,end,event,what\n0,3600,flight,\n600,660,obstacle,front\n1200,1800,target,bottom\n3000,3010,observe,hm_alarm=on\n";
    let tl = common::scratch("hour.csv", timeline);
    let frames = dir("hour");
    synth(spec, tl.to_str().unwrap(), &frames, Some((160, 120)));
    // A short sortie over the same frames gives the memory baseline.
    let short = {
        let cam = |c: &str| format!("{c}={}", frames.join(c).display());
        common::sortie(&[
            "fly",
            spec,
            "--camera",
            &cam("front"),
            "--camera",
            &cam("bottom"),
            "--slices",
            "360",
            "--format",
            "csv",
        ])
    };
    let short_rss = peak_rss(&String::from_utf8_lossy(&short.stderr));
    // Frames 100 (missing), 101 (missing) and 200 (truncated) of the front camera.
    std::fs::remove_file(frames.join("front/frame000100.png")).unwrap();
    std::fs::remove_file(frames.join("front/frame000101.png")).unwrap();
    let bad = frames.join("front/frame000200.png");
    let bytes = std::fs::read(&bad).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    let o = fly(spec, &frames, "csv");
    let stdout = ok(&o);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    let rows: Vec<&str> = stdout.lines().collect();
    assert_eq!(rows.len(), 3601, "a header and 3600 slices");
    assert!(
        stderr.contains("warning: t=100: motion_detection(front)=hw: frame 100 is missing; its sensors are unobserved"),
        "{stderr}"
    );
    assert!(stderr.contains("warning: t=101: motion_detection(front)=hw: frame 101 is missing"), "{stderr}");
    assert!(
        stderr.contains("warning: t=200: motion_detection(front)=hw: ") && stderr.contains("frame000200.png"),
        "{stderr}"
    );
    assert!(summary_line(&stderr).contains("3600 slices, 3 frame problem(s)"), "{stderr}");
    // Memory does not grow with the sortie's length.
    let hour_rss = peak_rss(&stderr);
    assert!(
        hour_rss <= short_rss * 1.2 + 8.0,
        "peak RSS {hour_rss} MB over an hour against {short_rss} MB over 6 minutes"
    );
}

#[test]
fn the_unobserved_sensor_of_a_missing_frame_is_absent_from_the_evidence() {
    let frames = dir("gap");
    synth("spec/uav_case_study.mission", "spec/traces/case_study_timeline.csv", &frames, Some((96, 64)));
    for i in 40..60 {
        std::fs::remove_file(frames.join(format!("front/frame{i:06}.png"))).unwrap();
    }
    let o = fly("spec/uav_case_study.mission", &frames, "json");
    let flown = steps(&ok(&o));
    let md = flown[2]["tasks"].as_array().unwrap().iter().find(|x| x["task"] == "motion_detection").unwrap().clone();
    assert_eq!(md["problem"], "20 frames from 40 are missing");
    assert!(md["evidence"].as_object().unwrap().is_empty());
    // The other camera's task still observes.
    let pose = flown[2]["tasks"].as_array().unwrap().iter().find(|x| x["task"] == "pose_estimation").unwrap().clone();
    assert!(pose["problem"].is_null() && pose["measure"].as_f64().is_some());
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("warning: t=2: motion_detection(front)=hw: 20 frames from 40 are missing")
    );
}

#[test]
fn bad_flight_inputs_are_clear_errors() {
    let frames = case_study_frames();
    let front = format!("front={}", frames.join("front").display());
    let o = common::sortie(&["fly", "spec/uav_case_study.mission", "--camera", "left=/tmp", "--slices", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("the spec has no camera `left` (it has front, bottom)"));
    for bad in ["0", "100000001"] {
        let o = common::sortie(&["fly", "spec/uav_case_study.mission", "--camera", &front, "--slices", bad]);
        assert_eq!(o.status.code(), Some(2), "--slices {bad}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("100000000"), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let o = common::sortie(&["fly", "spec/uav_case_study.mission", "--camera", &front, "--camera", &front]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--camera front is given twice"));
    let empty = dir("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = common::sortie(&["fly", "spec/uav_case_study.mission", "--camera", &format!("front={}", empty.display())]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no numbered frames"));
    // The sources cannot give what the frames give.
    let trace = common::scratch("vision_in_sources.csv", "t,front_motion\n0,yes\n");
    let o = common::sortie(&[
        "fly",
        "spec/uav_case_study.mission",
        "--camera",
        &front,
        "--sources",
        trace.to_str().unwrap(),
    ]);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("`front_motion` reads motion_detection(front), a vision task"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // A timeline naming what the spec lacks says which line.
    let synth_err = |name: &str, events: &str| {
        let tl = common::scratch(name, &format!("start,end,event,what\n0,10,flight,\n{events}\n"));
        let out = dir(name);
        let (tl, out) = (tl.to_str().unwrap(), out.to_str().unwrap());
        let o = common::sortie(&[
            "vision",
            "synth",
            "--mission",
            "spec/uav_case_study.mission",
            "--timeline",
            tl,
            "--out",
            out,
        ]);
        assert_eq!(o.status.code(), Some(2));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let e = synth_err("bad_camera.csv", "1,2,obstacle,left");
    assert!(e.contains("line 3: `left` is not a camera of the spec (it has front, bottom)"), "{e}");
    let e = synth_err("vision_var.csv", "1,2,observe,front_motion=yes");
    assert!(e.contains("`front_motion` reads a vision task"), "{e}");
    let e = synth_err("backwards.csv", "5,2,obstacle,front");
    assert!(e.contains("line 3: the event ends at 2 s, not after its start at 5 s"), "{e}");
}

#[test]
fn the_readme_flight_plot_is_fresh() {
    let frames = case_study_frames();
    let plot = dir("plot").with_extension("svg");
    let cam = |c: &str| format!("{c}={}", frames.join(c).display());
    let sources = frames.join("sources.csv");
    ok(&common::sortie(&[
        "fly",
        "spec/uav_case_study.mission",
        "--camera",
        &cam("front"),
        "--camera",
        &cam("bottom"),
        "--sources",
        sources.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]));
    let got = std::fs::read(&plot).unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/case_study_flight.svg");
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&path, &got).unwrap();
    }
    assert!(
        std::fs::read(&path).is_ok_and(|want| want == got),
        "docs/case_study_flight.svg is stale: run `UPDATE_EXPECT=1 cargo test --test fly`"
    );
}

#[test]
fn a_forced_scenario_runs_its_own_tasks_where_the_bundle_places_them() {
    let model = common::case_study();
    let d = model.dbn.decision().unwrap();
    let s6 = model.dbn.vars[d].states.iter().position(|s| s == "S6").unwrap() as u16;
    let mut flight = sortie::flight::Flight::new(&model).unwrap();
    flight.force(s6);
    assert_eq!(flight.flown(), Some(s6));
    let ran: Vec<(String, Option<String>, &str)> = flight
        .schedule()
        .iter()
        .map(|s| (model.tasks[s.task].name.clone(), s.camera.map(|c| model.cameras[c.0].name.clone()), s.site.name()))
        .collect();
    let names: Vec<(&str, Option<&str>)> = ran.iter().map(|(t, c, _)| (t.as_str(), c.as_deref())).collect();
    assert_eq!(names, [("motion_detection", Some("front")), ("video_tracking", Some("bottom"))]);
    // The placement is the MCDM's choice for S6 with nothing observed, computed live
    // (the bundle holds it tabulated).
    let mut live = sortie::decide::Decider::new(&model);
    let none = vec![None; model.mcdm.as_ref().unwrap().vars.len()];
    let k = live.place(s6, &none).unwrap();
    let want: Vec<&str> = live.alternatives(s6)[k].sites.iter().map(|s| s.name()).collect();
    assert_eq!(ran.iter().map(|r| r.2).collect::<Vec<_>>(), want);
}

#[test]
fn a_slice_whose_measured_sw_time_passes_the_deadline_is_flagged() {
    use sortie::flight::frames::{Directories, FrameDir};
    use sortie::flight::{Flight, TickClock};
    use std::time::Duration;
    let model = common::case_study();
    let frames = case_study_frames();
    let dirs = model.cameras.iter().map(|c| Some(FrameDir::open(&frames.join(&c.name)).unwrap())).collect();
    let mut dirs = Directories(dirs);
    let none = vec![None; model.dbn.vars.len()];
    let mcdm_none = vec![None; model.mcdm.as_ref().unwrap().vars.len()];
    // Each clock reading advances by `step`: a task is measured at one step per frame it is
    // fed (two readings) and one for its measure.
    let fly = |step: Duration, dirs: &mut Directories| {
        let mut flight = Flight::new(&model).unwrap();
        let mut clock = TickClock { now: Duration::ZERO, step };
        flight.slice(dirs, &none, &mcdm_none, &mut clock).unwrap()
    };
    // S0: motion detection in fabric (35 ms declared), pose estimation in SW, measured at
    // one step: 1 ms per reading is 1 ms of SW time, far inside the 1000 ms deadline.
    let fast = fly(Duration::from_millis(1), &mut dirs);
    let pose = fast.tasks.iter().find(|t| model.tasks[t.run.task].name == "pose_estimation").unwrap();
    assert_eq!(pose.wall, Duration::from_millis(1) * 21, "20 frames and the measure, one step each");
    // The slice: max(SW on 2 cores = 21 ms, HW declared 35 ms) + the decision core's 42 ms.
    assert_abs_diff_eq!(fast.measured_ms, 77.0, epsilon = 1e-9);
    assert!(!fast.overrun);
    // At 50 ms a reading, pose estimation alone takes 1050 ms on a core: over the deadline.
    let slow = fly(Duration::from_millis(50), &mut dirs);
    assert_abs_diff_eq!(slow.measured_ms, 1050.0 + 42.0, epsilon = 1e-9);
    assert!(slow.overrun);
}

#[test]
fn the_new_inputs_refuse_their_bad_values() {
    let refused = |args: &[&str], want: &str| {
        let o = common::sortie(args);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    };
    let spec = "spec/uav_case_study.mission";
    let tl = "spec/traces/case_study_timeline.csv";
    let out = dir("bad_size");
    let out = out.to_str().unwrap();
    refused(
        &["vision", "synth", "--mission", spec, "--timeline", tl, "--out", out, "--width", "10"],
        "frames are 32x32 to 4096x4096",
    );
    refused(
        &["vision", "synth", "--mission", spec, "--timeline", tl, "--out", out, "--height", "100000"],
        "frames are 32x32 to 4096x4096",
    );
    // A timeline time that is not a number of seconds in range.
    for bad in ["nan", "inf", "-1", "90000"] {
        let t =
            common::scratch("bad_time.csv", &format!("start,end,event,what\n0,10,flight,\n{bad},5,obstacle,front\n"));
        refused(
            &["vision", "synth", "--mission", spec, "--timeline", t.to_str().unwrap(), "--out", out],
            "is not a time in seconds",
        );
    }
    // The plot may not replace the spec.
    let frames = case_study_frames();
    let front = format!("front={}", frames.join("front").display());
    let copy = common::scratch("plot_over.svg", &std::fs::read_to_string(spec).unwrap());
    let copy = copy.to_str().unwrap();
    refused(&["fly", copy, "--camera", &front, "--slices", "1", "--plot", copy], "is the input");
    // The vision commands' numbers.
    let a = frames.join("front/frame000000.png");
    let a = a.to_str().unwrap();
    refused(&["vision", "pose", a, a, "--focal", "0"], "--focal 0");
    refused(&["vision", "pose", a, a, "--focal", "NaN"], "--focal NaN");
    refused(&["vision", "pose", a, a, "--focal", "500", "--centre", "1"], "expected `x,y`");
    refused(&["vision", "pose", a, a, "--focal", "500", "--centre", "1,y"], "`y` is not a number");
    refused(&["vision", "distance", "--baseline=-3", "--x1", "1", "--x2", "2"], "--baseline -3");
    refused(&["vision", "distance", "--baseline", "inf", "--x1", "1", "--x2", "2"], "--baseline inf");
    refused(&["vision", "distance", "--baseline", "10"], "give two images, or --x1 and --x2");
}
