//! `sortie vision ...` through the binary: the commands a person runs on their own frames,
//! their JSON, and clear errors for bad input.

mod common;

use approx::assert_abs_diff_eq;
use common::sortie;
use serde_json::Value;
use std::path::PathBuf;

fn synth(name: &str, frames: &str, seed: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sortie-vcli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = sortie(&["vision", "synth", "--out", dir.to_str().unwrap(), "--frames", frames, "--seed", seed]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    dir
}

fn json(o: &std::process::Output) -> Value {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Also keeps `docs/motion_overlay.png` (shown in the README) fresh: it is this run's last
/// overlay; `UPDATE_EXPECT=1 cargo test --test vision_cli` rewrites it.
#[test]
fn motion_writes_one_mask_per_frame_with_the_same_stem_and_overlays() {
    let seq = synth("motion", "40", "1");
    let out = seq.with_file_name(format!("{}-masks", seq.file_name().unwrap().to_string_lossy()));
    let v = json(&sortie(&[
        "vision",
        "motion",
        "--frames",
        seq.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--format",
        "json",
    ]));
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 40);
    for k in 0..40 {
        let mask = image::open(out.join(format!("frame{k:04}.png"))).unwrap().to_luma8();
        assert_eq!(mask.dimensions(), (720, 480));
        assert!(mask.as_raw().iter().all(|&p| p == 0 || p == 255));
        assert!(out.join("overlay").join(format!("frame{k:04}.png")).exists());
    }
    // After learning, both synthetic targets are blobs.
    assert_eq!(frames[39]["blobs"].as_array().unwrap().len(), 2, "{}", frames[39]);
    let overlay = std::fs::read(out.join("overlay").join("frame0039.png")).unwrap();
    let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/motion_overlay.png");
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&docs, &overlay).unwrap();
    }
    assert!(
        std::fs::read(&docs).unwrap_or_default() == overlay,
        "docs/motion_overlay.png is stale: UPDATE_EXPECT=1 cargo test --test vision_cli"
    );
}

#[test]
fn labels_homography_track_saliency_and_path_answer_in_json() {
    let seq = synth("all", "12", "7");
    let f0 = seq.join("frame0000.png");
    let f3 = seq.join("frame0003.png");
    let truth = seq.join("truth").join("frame0000.png");
    let labels =
        json(&sortie(&["vision", "labels", truth.to_str().unwrap(), "--threshold", "128", "--format", "json"]));
    let regions = labels["regions"].as_array().unwrap();
    assert_eq!(regions.len(), 2);
    assert!(regions.iter().all(|r| r["area"].as_u64().unwrap() > 900));
    let h = json(&sortie(&["vision", "homography", f0.to_str().unwrap(), f3.to_str().unwrap(), "--format", "json"]));
    let m: Vec<f64> = h["h"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(m.len(), 9);
    // A still camera: the identity, up to the estimate's noise.
    for (k, want) in [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0].iter().enumerate() {
        let tol = if k == 2 || k == 5 { 0.5 } else { 1e-3 };
        assert!((m[k] - want).abs() < tol, "h[{k}] = {}", m[k]);
    }
    assert!(h["inliers"].as_u64().unwrap() > 50 && h["inliers"].as_u64() <= h["matches"].as_u64());
    let track = json(&sortie(&["vision", "track", "--frames", seq.to_str().unwrap(), "--format", "json"]));
    assert_eq!(track["frames"].as_array().unwrap().len(), 12);
    let sal = json(&sortie(&["vision", "saliency", f0.to_str().unwrap(), "--format", "json"]));
    assert_eq!(sal["peak"].as_array().unwrap().len(), 2);
    let path = json(&sortie(&[
        "vision",
        "path",
        f0.to_str().unwrap(),
        "--from",
        "0,0",
        "--to",
        "5,0",
        "--cell",
        "80",
        "--threshold",
        "0",
        "--format",
        "json",
    ]));
    assert_eq!(path["length"], 5);
}

#[test]
fn bad_input_is_a_clear_error_with_exit_2() {
    let dir = std::env::temp_dir().join(format!("sortie-vcli-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let run = |args: &[&str]| {
        let o = sortie(args);
        (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let out = dir.with_file_name(format!("{}-out", dir.file_name().unwrap().to_string_lossy()));
    let (code, err) = run(&["vision", "motion", "--frames", dir.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(err.contains("no .png, .pgm, .jpg or .jpeg frames"), "{err}");
    std::fs::write(dir.join("broken.png"), b"\x89PNG\r\n\x1a\n not really").unwrap();
    let (code, err) = run(&["vision", "labels", dir.join("broken.png").to_str().unwrap(), "--threshold", "9"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("broken.png: cannot read the image"), "{err}");
    let (code, err) = run(&["vision", "path", dir.join("broken.png").to_str().unwrap(), "--from", "a", "--to", "1,1"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("cannot read the image") || err.contains("is not a cell"), "{err}");
}

/// A textured frame and its copy shifted by (dx, dy) whole pixels (the scene moves right
/// and down), in a fresh directory.
fn shifted_pair(name: &str, dx: i64, dy: i64) -> PathBuf {
    use rand::SeedableRng;
    let dir = std::env::temp_dir().join(format!("sortie-vcli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let a = sortie::vision::synth::texture(360, 240, &mut rng).to_gray();
    let b = image::GrayImage::from_fn(360, 240, |x, y| {
        let (sx, sy) = ((x as i64 - dx).clamp(0, 359), (y as i64 - dy).clamp(0, 239));
        *a.get_pixel(sx as u32, sy as u32)
    });
    a.save(dir.join("frame0.png")).unwrap();
    b.save(dir.join("frame1.png")).unwrap();
    dir
}

#[test]
fn pose_stabilize_and_distance_answer_in_json() {
    let dir = shifted_pair("steady", 4, -3);
    let (a, b) = (dir.join("frame0.png"), dir.join("frame1.png"));
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    // Stabilisation finds the shift against the first frame and undoes it.
    let out = dir.with_extension("steady");
    let v = json(&sortie(&[
        "vision",
        "stabilize",
        "--frames",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--format",
        "json",
    ]));
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 2);
    let affine: Vec<f64> = frames[1]["affine"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    // The affine maps reference pixels to frame pixels: x' = x + 4, y' = y - 3.
    assert!((affine[2] - 4.0).abs() < 0.1 && (affine[5] + 3.0).abs() < 0.1, "{affine:?}");
    assert!(out.join("frame1.png").is_file());
    // The homography says the same, through the fast path.
    let h = json(&sortie(&["vision", "homography", a, b, "--format", "json"]));
    assert_eq!(h["features"], "harris");
    assert!((h["h"][2].as_f64().unwrap() - 4.0).abs() < 0.1 && (h["h"][5].as_f64().unwrap() + 3.0).abs() < 0.1);
    // A pure image shift is a camera translation parallel to the image plane (for a
    // plane facing it) or a small rotation: either way the rotation is under a degree.
    let p = json(&sortie(&["vision", "pose", a, b, "--focal", "500", "--format", "json"]));
    assert!(p["rotation_deg"].as_f64().unwrap() < 1.0, "{p}");
    let t: Vec<f64> = p["translation"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!((t.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-9, "a unit translation: {t:?}");
    // Distance, paper eq. (1), from numbers and from two images of a disc that grows.
    let d = json(&sortie(&["vision", "distance", "--baseline", "10", "--x1", "80", "--x2", "100", "--format", "json"]));
    assert_abs_diff_eq!(d["distance_m"].as_f64().unwrap(), 50.0, epsilon = 1e-9);
    let disc = |r: f32, name: &str| {
        let img = image::GrayImage::from_fn(200, 200, |x, y| {
            let inside = (x as f32 - 100.0).powi(2) + (y as f32 - 100.0).powi(2) <= r * r;
            image::Luma([if inside { 240 } else { 120 }])
        });
        let p = dir.join(name);
        img.save(&p).unwrap();
        p
    };
    let (near, far) = (disc(50.0, "near.png"), disc(40.0, "far.png"));
    let d = json(&sortie(&[
        "vision",
        "distance",
        far.to_str().unwrap(),
        near.to_str().unwrap(),
        "--baseline",
        "10",
        "--format",
        "json",
    ]));
    assert_eq!((d["x1"].as_f64().unwrap(), d["x2"].as_f64().unwrap()), (81.0, 101.0));
    assert!((d["distance_m"].as_f64().unwrap() - 10.0 / (1.0 - 81.0 / 101.0)).abs() < 1e-9);
    // x1 = x2: no parallax, a clear error.
    let o = sortie(&["vision", "distance", "--baseline", "10", "--x1", "5", "--x2", "5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no parallax"));
}
