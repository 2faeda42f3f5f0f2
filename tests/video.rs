//! `sortie fly` on video cameras (`flight::video`): the rendered case study encoded as
//! lossless H.264 in MP4 by ffmpeg flies to the frame folders' decisions, placements and
//! posteriors (with and without a length from elsewhere); an ffmpeg UDP stream on loopback
//! is read live, and killing it mid-flight leaves missing frames while the flight goes on to
//! its end; a source that is neither a folder, a video nor a URL is a clear error, and a
//! file ffmpeg cannot decode leaves the camera's frames missing with ffmpeg's reason, once.

mod common;

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn ok(o: &std::process::Output) -> String {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// The case study rendered from its timeline, with each camera also as a lossless MP4 at
/// its rate (20 frames/s).
fn rendered() -> PathBuf {
    static ONCE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    ONCE.get_or_init(|| {
        let out = common::scratch_dir("video-case");
        let o = common::sortie(&[
            "vision",
            "synth",
            "--mission",
            "spec/uav_case_study.mission",
            "--timeline",
            "spec/traces/case_study_timeline.csv",
            "--out",
            out.to_str().unwrap(),
        ]);
        ok(&o);
        for cam in ["front", "bottom"] {
            let frames = out.join(cam).join("frame%06d.png");
            let o = Command::new("ffmpeg")
                .args(["-y", "-loglevel", "error", "-framerate", "20", "-i"])
                .arg(&frames)
                .args(["-c:v", "libx264", "-qp", "0", "-pix_fmt", "gray"])
                .arg(out.join(format!("{cam}.mp4")))
                .output()
                .expect("ffmpeg is missing: scripts/test.sh installs it (apt-get install ffmpeg)");
            assert!(o.status.success(), "ffmpeg: {}", String::from_utf8_lossy(&o.stderr));
        }
        out
    })
    .clone()
}

/// `fly --format json` on the case study with the cameras `front` and `bottom` and `extra`
/// arguments: its steps.
fn fly(front: &str, bottom: &str, extra: &[&str]) -> Vec<Value> {
    let (front, bottom) = (format!("front={front}"), format!("bottom={bottom}"));
    let mut args = vec!["fly", "spec/uav_case_study.mission", "--camera", &front, "--camera", &bottom];
    args.extend(["--format", "json"]);
    args.extend(extra);
    let v: Value = serde_json::from_str(&ok(&common::sortie(&args))).unwrap();
    v["steps"].as_array().unwrap().clone()
}

/// What a slice decided and saw, without the measured times.
fn decided(step: &Value) -> Value {
    let tasks: Vec<Value> = step["tasks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| serde_json::json!([t["task"], t["site"], t["measure"], t["evidence"], t["problem"]]))
        .collect();
    serde_json::json!([step["decision"], step["flown"], step["placement"], step["posterior"], tasks])
}

fn path(p: PathBuf) -> String {
    p.to_str().unwrap().to_string()
}

#[test]
fn a_lossless_video_flies_as_the_frame_folders() {
    let dir = rendered();
    let sources = path(dir.join("sources.csv"));
    let from_folders = fly(&path(dir.join("front")), &path(dir.join("bottom")), &["--sources", &sources]);
    let from_videos = fly(&path(dir.join("front.mp4")), &path(dir.join("bottom.mp4")), &["--sources", &sources]);
    assert_eq!(from_folders.len(), 10);
    assert_eq!(from_videos.len(), from_folders.len());
    for (t, (a, b)) in from_folders.iter().zip(&from_videos).enumerate() {
        assert_eq!(decided(a), decided(b), "slice {t}");
    }
    // The flight's tasks did see the frames: the obstacle's slice measures motion.
    assert_eq!(from_videos[4]["decision"], "S1");
    // Without sources or --slices the videos set the length: until both streams end (the
    // bottom camera's 200 frames are 10 slices).
    let until_the_end = fly(&path(dir.join("front.mp4")), &path(dir.join("bottom.mp4")), &[]);
    assert_eq!(until_the_end.len(), 10);
}

/// A free UDP port on loopback.
fn free_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// The front camera's video, compressed and streamed to `url` in real time by ffmpeg, as a
/// camera would send it.
fn stream(dir: &std::path::Path, url: &str) -> std::process::Child {
    Command::new("ffmpeg")
        .args(["-loglevel", "error", "-re", "-i"])
        .arg(dir.join("front.mp4"))
        .args(["-c:v", "libx264", "-preset", "ultrafast", "-crf", "18", "-g", "10", "-f", "mpegts"])
        .arg(format!("{url}?pkt_size=1316"))
        .stdin(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn a_live_udp_stream_is_read_and_killing_it_leaves_missing_frames() {
    let dir = rendered();
    let port = free_port();
    let url = format!("udp://127.0.0.1:{port}");
    let (front, bottom) = (format!("front={url}"), format!("bottom={}", path(dir.join("bottom"))));
    let fly = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(["fly", "spec/uav_case_study.mission", "--camera", &front, "--camera", &bottom])
        .args(["--slices", "10", "--format", "json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));
    let mut sender = stream(&dir, &url);
    std::thread::sleep(Duration::from_secs(6));
    sender.kill().unwrap();
    let _ = sender.wait();
    let started = Instant::now();
    let out = wait_bounded(fly, Duration::from_secs(60));
    assert!(started.elapsed() < Duration::from_secs(60), "the flight hung on a dead stream");
    let stdout = ok(&out);
    let v: Value = serde_json::from_str(&stdout).unwrap();
    let steps = v["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 10);
    let front_seen = |s: &Value| {
        s["tasks"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["camera"] == "front" && t["problem"].is_null() && !t["measure"].is_null())
    };
    let seen: Vec<bool> = steps.iter().map(front_seen).collect();
    assert!(seen.iter().any(|&s| s), "no slice saw the live stream: {seen:?}");
    let problems = v["summary"]["frame_problems"].as_u64().unwrap();
    assert!(problems >= 1, "the killed stream left no missing frame: {seen:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("are missing") || stderr.contains("is missing"), "{stderr}");
    // Once the stream is dead no later slice sees it.
    let last_seen = seen.iter().rposition(|&s| s).unwrap();
    assert!(seen[last_seen + 1..].iter().all(|&s| !s), "{seen:?}");
}

/// The child's output (read as it comes, so a full pipe never blocks it), killing it when
/// it runs past `limit`.
fn wait_bounded(child: std::process::Child, limit: Duration) -> std::process::Output {
    let pid = child.id().to_string();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || tx.send(child.wait_with_output().unwrap()));
    rx.recv_timeout(limit).unwrap_or_else(|_| {
        let _ = Command::new("kill").args(["-9", &pid]).status();
        panic!("the flight did not end within {limit:?}")
    })
}

#[test]
fn a_camera_source_that_is_nothing_is_a_clear_error() {
    let o = common::sortie(&[
        "fly",
        "spec/uav_case_study.mission",
        "--camera",
        "front=/nonexistent/front.mp4",
        "--slices",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--camera front") && err.contains("/nonexistent/front.mp4"), "{err}");
    // A file that is no video flies with the camera's frames missing, and says why once.
    let o = common::sortie(&["fly", "spec/uav_case_study.mission", "--camera", "front=README.md", "--slices", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    let said: Vec<&str> = err.lines().filter(|l| l.contains("camera front: the stream ended")).collect();
    assert_eq!(said.len(), 1, "{err}");
    assert!(said[0].contains("after 0 frame(s): ffmpeg: README.md:"), "{err}");
}

/// `sortie onboard` with the same videos as cameras (and no autopilot on its MAVLink port,
/// so only the frames give evidence) decides what `fly` decides on the frame folders, and
/// its log replays through `run` to the same decisions.
#[test]
fn onboard_flies_the_videos_to_the_frame_folders_decisions() {
    let dir = rendered();
    let flown: Vec<Value> = fly(&path(dir.join("front")), &path(dir.join("bottom")), &["--slices", "10"])
        .iter()
        .map(|s| s["decision"].clone())
        .collect();
    let bin = dir.join("case.bin");
    ok(&common::sortie(&["build", "spec/uav_case_study.mission", "-o", &path(bin.clone())]));
    let log = dir.join("onboard.csv");
    let url = format!("udpin:127.0.0.1:{}", free_port());
    let (front, bottom) =
        (format!("front={}", path(dir.join("front.mp4"))), format!("bottom={}", path(dir.join("bottom.mp4"))));
    let args = ["onboard", &path(bin.clone()), "--mavlink", &url, "--camera", &front, "--camera", &bottom];
    ok(&common::sortie(&[&args[..], &["--slice-ms", "100", "--slices", "10", "--log", &path(log.clone())]].concat()));
    let text = std::fs::read_to_string(&log).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "@scenario").unwrap();
    let onboard: Vec<Value> = text.lines().skip(1).map(|l| Value::from(l.split(',').nth(col).unwrap())).collect();
    assert_eq!(onboard, flown, "onboard on the videos decides as fly on the folders");
    assert!(flown.iter().any(|d| d != "S0"), "the frames moved the decision: {flown:?}");
    let replay: Value =
        serde_json::from_str(&ok(&common::sortie(&["run", &path(bin), "--trace", &path(log), "--format", "json"])))
            .unwrap();
    let replayed: Vec<Value> = replay["steps"].as_array().unwrap().iter().map(|s| s["decision"].clone()).collect();
    assert_eq!(replayed, flown, "the log holds the frames' evidence");
}

/// `onboard` reads a live camera stream on its slice clock; killing the stream leaves the
/// front camera's sensors unobserved and the flight goes on to its end.
#[test]
fn onboard_reads_a_live_stream_and_flies_on_when_it_dies() {
    let dir = rendered();
    let bin = dir.join("live.bin");
    ok(&common::sortie(&["build", "spec/uav_case_study.mission", "-o", &path(bin.clone())]));
    let (port, log) = (free_port(), dir.join("live.csv"));
    let url = format!("udp://127.0.0.1:{port}");
    let mavlink = format!("udpin:127.0.0.1:{}", free_port());
    let (front, bottom) = (format!("front={url}"), format!("bottom={}", path(dir.join("bottom"))));
    let onboard = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(["onboard", &path(bin), "--mavlink", &mavlink, "--camera", &front, "--camera", &bottom])
        .args(["--slices", "10", "--log", &path(log.clone())])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));
    let mut sender = stream(&dir, &url);
    std::thread::sleep(Duration::from_secs(5));
    sender.kill().unwrap();
    let _ = sender.wait();
    ok(&wait_bounded(onboard, Duration::from_secs(60)));
    let text = std::fs::read_to_string(&log).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let front_cols: Vec<usize> = ["front_motion", "obstacle_region", "far_object"]
        .iter()
        .map(|c| header.iter().position(|h| h == c).unwrap())
        .collect();
    let seen: Vec<bool> = text
        .lines()
        .skip(1)
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            front_cols.iter().any(|&c| !cells[c].is_empty())
        })
        .collect();
    assert_eq!(seen.len(), 10, "the flight flew on to its end");
    assert!(seen.iter().any(|&s| s), "no slice saw the live stream: {seen:?}");
    assert!(!seen[9], "after the stream died the front camera gives nothing: {seen:?}");
}
