//! The closed loop's per-slice wall time on the case study at 720x480, 20 frames per camera
//! per slice: S0 (motion detection on the front camera, pose estimation on the bottom),
//! S1 (region labeling on the front, motion detection on the bottom) and S6 (motion
//! detection on the front, video tracking on the bottom), each forced for every slice
//! (`Flight::force`), frames rendered once in memory from a timeline with an obstacle and a
//! ground target in view. Criterion times whole slices; the split into vision and decision
//! is the loop's own report (`SliceReport`), medians over the measured slices, printed.
//! Run: `cargo bench --bench fly`; figures in BENCHMARKS.md.

use criterion::{Criterion, criterion_group, criterion_main};
use sortie::flight::timeline::Timeline;
use sortie::flight::{FrameProblem, Frames, WallClock};
use sortie::model::CameraId;
use sortie::vision::GrayImage;
use sortie::vision::tasks::TaskError;
use std::time::Duration;

/// Frames in memory, cycled: slice t of a camera reads frames t*n.. modulo what was rendered.
struct InMemory(Vec<Vec<GrayImage>>);

impl Frames for InMemory {
    fn frames(
        &mut self,
        camera: CameraId,
        first: u64,
        count: u32,
        each: &mut dyn FnMut(&GrayImage) -> Result<(), TaskError>,
    ) -> Result<(), FrameProblem> {
        let frames = &self.0[camera.0];
        for i in first..first + count as u64 {
            each(&frames[i as usize % frames.len()]).map_err(FrameProblem::Task)?;
        }
        Ok(())
    }
}

fn render(model: &sortie::model::Model) -> InMemory {
    let text = "start,end,event,what\n0,3,flight,\n0,3,obstacle,front\n0,3,target,bottom\n";
    let timeline = Timeline::parse(text, model).unwrap();
    let dir = std::env::temp_dir().join(format!("sortie-bench-fly-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = sortie::flight::render::Options { width: 720, height: 480, seed: 0 };
    sortie::flight::render::render(model, &timeline, &opts, &dir).unwrap();
    let frames = model
        .cameras
        .iter()
        .map(|c| {
            let mut files: Vec<_> = std::fs::read_dir(dir.join(&c.name)).unwrap().map(|e| e.unwrap().path()).collect();
            files.sort();
            files.iter().map(|p| sortie::vision::frames::read_gray(p).unwrap()).collect()
        })
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    InMemory(frames)
}

fn median(mut xs: Vec<Duration>) -> Duration {
    xs.sort();
    xs[xs.len() / 2]
}

fn slices(c: &mut Criterion) {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap();
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let mut frames = render(&model);
    let d = model.dbn.decision().unwrap();
    let none = vec![None; model.dbn.vars.len()];
    let mcdm_none = vec![None; model.mcdm.as_ref().map_or(0, |m| m.vars.len())];
    for scenario in ["S0", "S1", "S6"] {
        let state = model.dbn.vars[d].states.iter().position(|s| s == scenario).unwrap() as u16;
        let mut flight = sortie::flight::Flight::new(&model).unwrap();
        let mut clock = WallClock::default();
        let (mut vision, mut decision) = (Vec::new(), Vec::new());
        c.bench_function(&format!("fly_slice_{scenario}"), |b| {
            b.iter(|| {
                flight.force(state);
                let r = flight.slice(&mut frames, &none, &mcdm_none, &mut clock).unwrap();
                vision.push(r.tasks.iter().map(|t| t.wall).sum::<Duration>());
                decision.push(r.decision_wall);
            })
        });
        println!(
            "fly_slice_{scenario} split: vision {:.2} ms, decision {:.2} us (medians over {} slices)",
            median(vision.clone()).as_secs_f64() * 1e3,
            median(decision.clone()).as_secs_f64() * 1e6,
            vision.len()
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(10));
    targets = slices
}
criterion_main!(benches);
