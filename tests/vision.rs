//! The vision tasks against ground truth: generated sequences with known targets, jitter
//! and occlusions, brute-force oracles (flood fill, Dijkstra), and constructed geometry.

use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use sortie::vision::distance::{DistanceError, distance};
use sortie::vision::dnf::{Params as DnfParams, Tracker};
use sortie::vision::geometry::{Point, Ransac, apply, ransac_homography, ransac_motion, reprojection_error};
use sortie::vision::labeling::label;
use sortie::vision::motion::{Mog, Params, f_measure};
use sortie::vision::path::{Grid, bfs};
use sortie::vision::synth::{Config, generate};
use sortie::vision::{GrayImage, saliency, stabilize};
use std::collections::{BinaryHeap, VecDeque};

#[test]
fn motion_detection_f_measure_is_at_least_0_9_after_learning() {
    let cfg = Config { frames: 80, seed: 3, illumination: Some((40, 30, 25.0)), ..Config::default() };
    let frames = generate(&cfg);
    let mut mog = Mog::new(720, 480, Params::default());
    let mut scores = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        let d = mog.apply(&f.image, 50).unwrap();
        if k >= 30 {
            scores.push(f_measure(&d.mask, &f.mask).2);
        }
    }
    // Every frame after the 30-frame learning period, through the illumination ramp.
    let worst = scores.iter().copied().fold(1.0, f64::min);
    assert!(worst >= 0.9, "worst F {worst:.3} in {scores:?}");
}

#[test]
fn motion_detection_reports_the_targets_as_the_largest_blobs() {
    let frames = generate(&Config { frames: 40, seed: 5, ..Config::default() });
    let mut mog = Mog::new(720, 480, Params::default());
    let mut last = None;
    for f in &frames {
        last = Some(mog.apply(&f.image, 200).unwrap());
    }
    let d = last.unwrap();
    let truth = &frames.last().unwrap().targets;
    assert_eq!(d.blobs.len(), truth.len(), "{:?}", d.blobs);
    for (tx, ty) in truth {
        let near =
            d.blobs.iter().any(|b| (b.centroid.0 - *tx as f64).abs() < 4.0 && (b.centroid.1 - *ty as f64).abs() < 4.0);
        assert!(near, "no blob at ({tx}, {ty}): {:?}", d.blobs);
    }
}

/// The oracle: flood fill from each unlabelled foreground pixel in raster order.
fn flood_fill(img: &GrayImage) -> Vec<u32> {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let mut labels = vec![0u32; (w * h) as usize];
    let mut next = 0;
    for start in 0..(w * h) {
        if img.as_raw()[start as usize] == 0 || labels[start as usize] != 0 {
            continue;
        }
        next += 1;
        labels[start as usize] = next;
        let mut queue = VecDeque::from([start]);
        while let Some(k) = queue.pop_front() {
            let (x, y) = (k % w, k / w);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && ny >= 0 && nx < w && ny < h {
                        let n = (ny * w + nx) as usize;
                        if img.as_raw()[n] != 0 && labels[n] == 0 {
                            labels[n] = next;
                            queue.push_back(n as i64);
                        }
                    }
                }
            }
        }
    }
    labels
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn labeling_equals_flood_fill(w in 1u32..40, h in 1u32..40, density in 0.0f64..1.0, seed in any::<u64>()) {
        let mut rng = StdRng::seed_from_u64(seed);
        let px = (0..w * h).map(|_| if rng.random::<f64>() < density { 255 } else { 0 }).collect();
        let img = GrayImage::from_raw(w, h, px).unwrap();
        let got = label(&img);
        let want = flood_fill(&img);
        prop_assert_eq!(&got.labels, &want);
        let n = want.iter().copied().max().unwrap_or(0);
        prop_assert_eq!(got.regions.len() as u32, n);
        for r in &got.regions {
            let area = want.iter().filter(|&&l| l == r.label).count() as u32;
            prop_assert_eq!(r.area, area);
        }
    }

    #[test]
    fn bfs_path_length_equals_dijkstra(w in 1usize..30, h in 1usize..30, density in 0.0f64..0.5, seed in any::<u64>()) {
        let mut rng = StdRng::seed_from_u64(seed);
        let occupied: Vec<bool> = (0..w * h).map(|_| rng.random::<f64>() < density).collect();
        let grid = Grid { width: w, height: h, occupied };
        let from = (rng.random_range(0..w), rng.random_range(0..h));
        let to = (rng.random_range(0..w), rng.random_range(0..h));
        let path = bfs(&grid, from, to);
        let want = dijkstra(&grid, from, to);
        prop_assert_eq!(path.as_ref().map(|p| p.len() - 1), want);
        if let Some(p) = path {
            prop_assert_eq!(p[0], from);
            prop_assert_eq!(*p.last().unwrap(), to);
            for s in p.windows(2) {
                let d = s[0].0.abs_diff(s[1].0) + s[0].1.abs_diff(s[1].1);
                prop_assert_eq!(d, 1);
                prop_assert!(!grid.occupied[s[1].1 * w + s[1].0]);
            }
        }
    }
}

/// Reference shortest path cost on a unit-cost 4-connected grid.
fn dijkstra(g: &Grid, from: (usize, usize), to: (usize, usize)) -> Option<usize> {
    let free = |x: usize, y: usize| !g.occupied[y * g.width + x];
    if !free(from.0, from.1) || !free(to.0, to.1) {
        return None;
    }
    let mut dist = vec![usize::MAX; g.width * g.height];
    let mut heap = BinaryHeap::new();
    dist[from.1 * g.width + from.0] = 0;
    heap.push(std::cmp::Reverse((0usize, from)));
    while let Some(std::cmp::Reverse((d, (x, y)))) = heap.pop() {
        if (x, y) == to {
            return Some(d);
        }
        if d > dist[y * g.width + x] {
            continue;
        }
        let mut next = Vec::new();
        if x > 0 {
            next.push((x - 1, y));
        }
        if y > 0 {
            next.push((x, y - 1));
        }
        if x + 1 < g.width {
            next.push((x + 1, y));
        }
        if y + 1 < g.height {
            next.push((x, y + 1));
        }
        for (nx, ny) in next {
            if free(nx, ny) && d + 1 < dist[ny * g.width + nx] {
                dist[ny * g.width + nx] = d + 1;
                heap.push(std::cmp::Reverse((d + 1, (nx, ny))));
            }
        }
    }
    None
}

#[test]
fn ransac_recovers_a_known_homography_with_40_percent_outliers() {
    let h = nalgebra::Matrix3::new(1.05, 0.04, 12.0, -0.03, 0.97, -7.0, 2e-5, -1e-5, 1.0);
    let mut rng = StdRng::seed_from_u64(11);
    let (mut src, mut dst): (Vec<Point>, Vec<Point>) = (Vec::new(), Vec::new());
    for k in 0..200 {
        let p = (rng.random_range(0.0..720.0), rng.random_range(0.0..480.0));
        let q = if k % 5 < 2 {
            // 40% outliers: anywhere in the frame.
            (rng.random_range(0.0..720.0), rng.random_range(0.0..480.0))
        } else {
            let q = apply(&h, p);
            // Half-pixel measurement noise on the inliers.
            (q.0 + rng.random_range(-0.5..0.5), q.1 + rng.random_range(-0.5..0.5))
        };
        src.push(p);
        dst.push(q);
    }
    let fit = ransac_homography(&src, &dst, &Ransac { iterations: 500, threshold: 2.0, seed: 1 }).unwrap();
    assert!((115..=125).contains(&fit.inliers.len()), "{} inliers", fit.inliers.len());
    // Mean reprojection error of the true correspondences under the estimate.
    let mut err = 0.0;
    for p in &src {
        err += reprojection_error(&fit.model, *p, apply(&h, *p));
    }
    let mean = err / src.len() as f64;
    assert!(mean < 0.5, "mean reprojection error {mean} px");
}

#[test]
fn pose_estimation_recovers_rotation_and_translation_direction() {
    let (f, c) = (700.0, (360.0, 240.0));
    let angle: f64 = 0.05;
    let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::y_axis(), angle).into_inner();
    let t = nalgebra::Vector3::new(0.3, -0.05, 0.1).normalize();
    let mut rng = StdRng::seed_from_u64(2);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for k in 0..150 {
        let x = nalgebra::Vector3::new(
            rng.random_range(-3.0..3.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(4.0..10.0),
        );
        let y = r * x + t;
        let pa = (f * x.x / x.z + c.0, f * x.y / x.z + c.1);
        let mut pb = (f * y.x / y.z + c.0, f * y.y / y.z + c.1);
        if k % 4 == 0 {
            pb = (rng.random_range(0.0..720.0), rng.random_range(0.0..480.0));
        }
        a.push(pa);
        b.push(pb);
    }
    let (motion, inliers) = ransac_motion(&a, &b, f, c, &Ransac { iterations: 300, threshold: 1e-6, seed: 4 }).unwrap();
    assert!(inliers.len() >= 100, "{} inliers", inliers.len());
    let dr = (motion.rotation.transpose() * r).trace();
    let rot_err = ((dr - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
    assert!(rot_err < 1e-3, "rotation error {rot_err} rad");
    assert!(motion.translation.dot(&t) > 0.999, "translation {:?} vs {:?}", motion.translation, t);
}

#[test]
fn stabilization_removes_at_least_80_percent_of_the_jitter() {
    let frames = generate(&Config { frames: 12, seed: 9, jitter: 6.0, targets: 2, ..Config::default() });
    let reference = &frames[0];
    let (mut before, mut after) = (0.0, 0.0);
    let mut residual_prev = (0.0, 0.0);
    for k in 1..frames.len() {
        let (h, _) = stabilize::estimate(&reference.image, &frames[k].image, k as u64).expect("a motion");
        // The true motion maps reference pixel p to p + j0 - jk in frame k.
        let (j0, jk) = (reference.jitter, frames[k].jitter);
        let est = apply(&h, (360.0, 240.0));
        let truth = (360.0 + (j0.0 - jk.0) as f64, 240.0 + (j0.1 - jk.1) as f64);
        // What is left after compensation: the error of the estimated motion.
        let residual = (est.0 - truth.0, est.1 - truth.1);
        let jprev = frames[k - 1].jitter;
        before += (((jk.0 - jprev.0) as f64).powi(2) + ((jk.1 - jprev.1) as f64).powi(2)).sqrt();
        after += ((residual.0 - residual_prev.0).powi(2) + (residual.1 - residual_prev.1).powi(2)).sqrt();
        residual_prev = residual;
    }
    let reduction = 1.0 - after / before;
    assert!(reduction >= 0.8, "jitter {before:.2} px -> {after:.2} px, reduction {reduction:.3}");
}

#[test]
fn compensation_lines_a_shifted_frame_up_with_the_reference() {
    let frames = generate(&Config { frames: 2, seed: 1, jitter: 5.0, targets: 0, noise: 0.0, ..Config::default() });
    let (h, _) = stabilize::estimate(&frames[0].image, &frames[1].image, 0).unwrap();
    let out = stabilize::compensate(&frames[1].image, &h);
    let diff = |a: &GrayImage, b: &GrayImage| {
        let mut s = 0.0;
        let mut n = 0.0;
        for y in 40..440 {
            for x in 40..680 {
                s += (a.get_pixel(x, y)[0] as f64 - b.get_pixel(x, y)[0] as f64).abs();
                n += 1.0;
            }
        }
        s / n
    };
    let (raw, fixed) = (diff(&frames[0].image, &frames[1].image), diff(&frames[0].image, &out));
    assert!(fixed < raw * 0.25, "mean abs difference {raw:.2} -> {fixed:.2}");
}

#[test]
fn dnf_tracker_keeps_the_target_through_a_10_frame_occlusion() {
    let cfg = Config {
        frames: 60,
        seed: 4,
        targets: 1,
        speed: 2.0,
        occlusion: Some((25, 10)),
        noise: 2.0,
        ..Config::default()
    };
    let frames = generate(&cfg);
    let mut tracker = Tracker::new(720, 480, DnfParams::default());
    for (k, f) in frames.iter().enumerate() {
        // The input is the truth mask: this test is about the field, not the detector.
        let t = tracker.step(&f.mask);
        let (tx, ty) = f.targets[0];
        let err = ((t.peak.0 - tx).powi(2) + (t.peak.1 - ty).powi(2)).sqrt();
        if k >= 5 {
            assert!(t.holds, "frame {k}: track lost (activation {})", t.activation);
        }
        if k >= 5 && !f.occluded && !(35..40).contains(&k) {
            assert!(err < 16.0, "frame {k}: peak {:?} vs target ({tx}, {ty})", t.peak);
        }
        if f.occluded {
            // Held in memory near where it was last seen (the target moves 2 px a frame).
            assert!(err < 16.0 + 2.0 * 10.0, "frame {k}: peak {:?} drifted from ({tx}, {ty})", t.peak);
        }
    }
}

#[test]
fn saliency_finds_the_odd_object_and_the_template_matches_it() {
    // A flat, faintly textured field with one bright textured square.
    let mut rng = StdRng::seed_from_u64(6);
    let mut img = GrayImage::from_fn(720, 480, |_, _| image::Luma([100 + rng.random_range(0..6u8)]));
    for y in 300..340 {
        for x in 500..540 {
            // An aperiodic pattern, so the template has one best position.
            let v = if (x * 7 + y * 13 + (x * y) % 11) % 3 == 0 { 250 } else { 170 };
            img.put_pixel(x, y, image::Luma([v]));
        }
    }
    let s = saliency::most_salient(&img);
    assert!((480..=560).contains(&s.peak.0) && (280..=360).contains(&s.peak.1), "{s:?}");
    let template = image::imageops::crop_imm(&img, 505, 305, 30, 30).to_image();
    let (score, at) = saliency::match_template(&img, &template, s.peak, 40).expect("the template fits");
    assert!(score > 0.99, "{score}");
    assert_eq!(at, (520, 320));
}

#[test]
fn distance_formula_on_constructed_cases() {
    // An object of extent x1 = 50 px seen as x2 = 100 px after moving m = 10 m closer:
    // it was at 20 m, so it is now d = 10 / (1 - 0.5) = 20 m from the first position.
    assert_eq!(distance(10.0, 50.0, 100.0), Ok(20.0));
    assert_eq!(distance(3.0, 90.0, 100.0).map(|d| (d * 1e9).round() / 1e9), Ok(30.0));
    assert_eq!(distance(10.0, 80.0, 80.0), Err(DistanceError::NoParallax));
    assert_eq!(distance(10.0, 80.0, 0.0), Err(DistanceError::ZeroExtent));
    assert_eq!(distance(f64::NAN, 1.0, 2.0), Err(DistanceError::NotFinite));
}

#[test]
fn task_results_become_sensor_evidence_through_the_specs_thresholds() {
    use sortie::model::CameraId;
    use sortie::vision::evidence::{Measure, evidence};
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap();
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let var = |name: &str| model.dbn.var_index(name).unwrap();
    let camera = |name: &str| CameraId(model.cameras.iter().position(|c| c.name == name).unwrap());
    let (front, bottom) = (camera("front"), camera("bottom"));
    let mut mog = Mog::new(720, 480, Params::default());
    let (with_targets, empty) = (
        generate(&Config { frames: 30, seed: 2, ..Config::default() }),
        generate(&Config { frames: 30, seed: 2, targets: 0, ..Config::default() }),
    );
    let mut last = None;
    for f in &with_targets {
        last = Some(mog.apply(&f.image, 100).unwrap());
    }
    // A disc of radius 18 is about 1000 px, above the spec's `above 400`.
    let seen = evidence(&model, "motion_detection", Some(front), Measure::of_detection(last.as_ref().unwrap()));
    assert_eq!(seen, vec![(var("front_motion"), 1)]);
    let mut mog = Mog::new(720, 480, Params::default());
    for f in &empty {
        last = Some(mog.apply(&f.image, 100).unwrap());
    }
    let quiet = evidence(&model, "motion_detection", Some(front), Measure::of_detection(last.as_ref().unwrap()));
    assert_eq!(quiet, vec![(var("front_motion"), 0)]);
    // The bottom camera's motion detection feeds ground_motion instead.
    let bottom = evidence(&model, "motion_detection", Some(bottom), Measure::Motion(5000.0));
    assert_eq!(bottom, vec![(var("ground_motion"), 1)]);
    assert_eq!(evidence(&model, "distance_measurement", None, Measure::Distance(12.0)), vec![(var("far_object"), 0)]);
}

#[test]
fn bad_frames_are_clear_errors() {
    use sortie::vision::frames::{read_gray, read_sequence};
    let dir = std::env::temp_dir().join(format!("sortie-frames-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let empty = read_sequence(&dir).unwrap_err().to_string();
    assert!(empty.contains("no .png, .pgm, .jpg or .jpeg frames"), "{empty}");
    GrayImage::new(8, 6).save(dir.join("a.png")).unwrap();
    GrayImage::new(8, 7).save(dir.join("b.png")).unwrap();
    let size = read_sequence(&dir).unwrap_err().to_string();
    assert!(size.contains("b.png: the frame is 8x7, the sequence is 8x6"), "{size}");
    let bytes = std::fs::read(dir.join("a.png")).unwrap();
    std::fs::write(dir.join("cut.png"), &bytes[..bytes.len() / 2]).unwrap();
    let cut = read_gray(&dir.join("cut.png")).unwrap_err().to_string();
    assert!(cut.contains("cut.png: cannot read the image"), "{cut}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Every task accepts any image, however small or odd, without panicking.
    #[test]
    fn vision_tasks_never_panic_on_small_or_odd_images(w in 0u32..24, h in 0u32..24, seed in any::<u64>()) {
        let mut rng = StdRng::seed_from_u64(seed);
        let img = GrayImage::from_fn(w, h, |_, _| image::Luma([rng.random::<u8>()]));
        let _ = label(&sortie::vision::labeling::threshold(&img, 128));
        let cs = sortie::vision::harris::corners(&img, &sortie::vision::harris::Params::default());
        let _ = sortie::vision::features::describe(&img, &cs);
        let _ = saliency::most_salient(&img);
        let _ = saliency::match_template(&img, &img, (w / 2, h / 2), 3);
        let mut mog = Mog::new(w, h, Params::default());
        let _ = mog.apply(&img, 1);
        let _ = mog.apply(&img, 1);
        let mut tracker = Tracker::new(w, h, DnfParams::default());
        let _ = tracker.step(&img);
        let grid = Grid::from_image(&img, 1 + (seed % 4) as u32, 128);
        let _ = bfs(&grid, (0, 0), (grid.width.saturating_sub(1), grid.height.saturating_sub(1)));
        let hmat = nalgebra::Matrix3::new(rng.random(), rng.random(), 3.0, rng.random(), rng.random(), -2.0, 0.0, 0.0, rng.random());
        let _ = stabilize::compensate(&img, &hmat);
        let wild = nalgebra::Matrix3::new(1e30, -1e30, f64::NAN, f64::INFINITY, 1.0, -1e300, 0.0, 0.0, 1.0);
        let _ = stabilize::compensate(&img, &wild);
        let _ = stabilize::estimate(&img, &img, seed);
    }
}

/// The homography taking the image centre (cx, cy) through a rotation by `deg` and a
/// scale `s`.
fn similarity(deg: f64, s: f64, cx: f64, cy: f64) -> nalgebra::Matrix3<f64> {
    let (sn, c) = deg.to_radians().sin_cos();
    let (c, sn) = (c * s, sn * s);
    nalgebra::Matrix3::new(c, -sn, cx - c * cx + sn * cy, sn, c, cy - sn * cx - c * cy, 0.0, 0.0, 1.0)
}

/// Mean distance between where `got` and `truth` take the corners of the view both images
/// see whole: A's corners when B shows all of A (scale at most 1), B's corners taken back
/// to A when A shows all of B (scale above 1, where A's corners fall outside B).
fn corner_error(got: &nalgebra::Matrix3<f64>, truth: &nalgebra::Matrix3<f64>, s: f64, w: f64, h: f64) -> f64 {
    let (g, t) = if s > 1.0 { (got.try_inverse().unwrap(), truth.try_inverse().unwrap()) } else { (*got, *truth) };
    let corners = [(0.0, 0.0), (w - 1.0, 0.0), (0.0, h - 1.0), (w - 1.0, h - 1.0)];
    corners
        .iter()
        .map(|&p| {
            let (a, b) = (apply(&g, p), apply(&t, p));
            ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
        })
        .sum::<f64>()
        / 4.0
}

#[test]
fn oriented_multiscale_features_register_any_rotation_and_scales_from_half_to_double() {
    use sortie::vision::register::{Features, homography};
    use sortie::vision::stabilize::compensate;
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let img = sortie::vision::synth::texture(720, 480, &mut rng).to_gray();
    // The extremes, then seeded draws: rotation uniform in [-180, 180], scale log-uniform.
    let mut warps = vec![(180.0, 1.0), (180.0, 0.5), (-180.0, 2.0), (90.0, 2.0), (45.0, 0.5), (30.0, 1.0)];
    for _ in 0..6 {
        warps.push((rng.random_range(-180.0..=180.0), 2f64.powf(rng.random_range(-1.0..=1.0))));
    }
    for (deg, s) in warps {
        let truth = similarity(deg, s, 359.5, 239.5);
        // compensate(frame, h) shows frame(h x): the inverse warps A by `truth`.
        let b = compensate(&img, &truth.try_inverse().unwrap());
        let r = homography(&img, &b, 1).unwrap_or_else(|| panic!("{deg} deg, scale {s}: no homography"));
        assert_ne!(r.features, Features::Harris, "{deg} deg, scale {s}: the fast path cannot register this");
        let e = corner_error(&r.h, &truth, s, 720.0, 480.0);
        assert!(
            e <= 1.0,
            "{deg:.1} deg, scale {s:.3}: mean corner error {e:.3} px ({} of {} matches agree)",
            r.inliers,
            r.matches
        );
    }
}

/// A change of viewpoint, not a turn: the Oxford graffiti pair's map from graf1 to graf3
/// (40 degrees of viewpoint), on the texture. The oriented features match where the views
/// differ least; the map they give is refined on the warped view over the whole overlap.
#[test]
fn a_strong_perspective_is_refined_on_the_warped_view() {
    use sortie::vision::register::{Features, homography};
    use sortie::vision::stabilize::compensate;
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let img = sortie::vision::synth::texture(800, 640, &mut rng).to_gray();
    #[rustfmt::skip]
    let truth = nalgebra::Matrix3::new(
        7.6285898e-01, -2.9922929e-01, 2.2567123e+02,
        3.3443473e-01, 1.0143901e+00, -7.6999973e+01,
        3.4663091e-04, -1.4364524e-05, 1.0,
    );
    let b = compensate(&img, &truth.try_inverse().unwrap());
    let r = homography(&img, &b, 1).expect("a homography");
    assert_eq!(r.features, Features::Warped);
    let e = corner_error(&r.h, &truth, 1.0, 800.0, 640.0);
    assert!(e <= 1.0, "mean corner error {e:.3} px ({} of {} matches agree)", r.inliers, r.matches);
}

/// The real pair: graf1 -> graf3 of the Oxford affine-covariant-regions set, with the
/// set's own homography (`tests/data/graffiti/README.md`), under several RANSAC seeds.
#[test]
fn the_graffiti_pair_registers_within_3_px() {
    use sortie::vision::register::{Features, homography};
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/graffiti");
    let open = |n: &str| image::open(format!("{dir}/{n}.png")).unwrap().to_luma8();
    let (a, b) = (open("graf1"), open("graf3"));
    #[rustfmt::skip]
    let truth = nalgebra::Matrix3::new(
        7.6285898e-01, -2.9922929e-01, 2.2567123e+02,
        3.3443473e-01, 1.0143901e+00, -7.6999973e+01,
        3.4663091e-04, -1.4364524e-05, 1.0,
    );
    for seed in 0..4 {
        let r = homography(&a, &b, seed).expect("a homography");
        assert_eq!(r.features, Features::Warped, "seed {seed}");
        let e = corner_error(&r.h, &truth, 1.0, 800.0, 640.0);
        assert!(e <= 3.0, "seed {seed}: mean corner error {e:.3} px ({} of {} matches agree)", r.inliers, r.matches);
    }
}

#[test]
fn small_motions_keep_the_fast_single_scale_path() {
    use sortie::vision::register::{Features, homography};
    let frames = generate(&Config { frames: 2, seed: 1, jitter: 3.0, ..Config::default() });
    let r = homography(&frames[0].image, &frames[1].image, 0).unwrap();
    assert_eq!(r.features, Features::Harris);
    // The jitter is a translation of the scene: H's translation is the jitter's difference.
    let (j0, j1) = (frames[0].jitter, frames[1].jitter);
    let (tx, ty) = (r.h[(0, 2)] / r.h[(2, 2)], r.h[(1, 2)] / r.h[(2, 2)]);
    assert!(
        (tx - (j0.0 - j1.0) as f64).abs() < 0.3 && (ty - (j0.1 - j1.1) as f64).abs() < 0.3,
        "{tx} {ty} vs {j0:?} {j1:?}"
    );
}
