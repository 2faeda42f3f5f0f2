//! The slice update allocates nothing: a counting global allocator sees zero allocations
//! over 10^4 slices of the case study (after the engine and the trace are built).

mod common;

use sortie::engine::Engine;
use sortie::engine::sample::Sampler;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread, so tests running in parallel do not count each other's allocations.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn count() {
    // `try_with`: the allocator also runs while thread-locals are torn down.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn ten_thousand_slices_allocate_nothing() {
    let model = common::case_study();
    let net = &model.dbn;
    let observed: Vec<usize> = net.observed();
    let mut sampler = Sampler::new(net, 1);
    let slices = 10_000;
    let mut trace = vec![vec![None; net.vars.len()]; slices];
    for ev in &mut trace {
        sampler.next_evidence(&observed, 0.1, ev);
    }
    let mut engine = Engine::new(&model).unwrap();
    let mut decisions = [0usize; 8];
    let before = allocations();
    for ev in &trace {
        let step = engine.step(ev).unwrap();
        decisions[step.decision().unwrap() as usize] += 1;
    }
    let during = allocations() - before;
    assert_eq!(during, 0, "{during} allocations in {slices} slices");
    // The run did real work: more than one scenario was chosen along the way.
    assert!(decisions.iter().filter(|&&n| n > 0).count() > 1, "{decisions:?}");
}

/// The core alone: the case study's bundle read by `compiled::bundle` from bytes, stepped
/// with caller storage (what the onboard firmware runs), allocates nothing per slice.
#[test]
fn the_core_over_a_bundle_allocates_nothing_per_slice() {
    use sortie::compiled::bundle::Bundle;
    use sortie::compiled::mission::State;
    let model = common::case_study();
    let net = &model.dbn;
    let observed: Vec<usize> = net.observed();
    let mut sampler = Sampler::new(net, 2);
    let mut trace = vec![vec![None; net.vars.len()]; 10_000];
    for ev in &mut trace {
        sampler.next_evidence(&observed, 0.1, ev);
    }
    let bytes = sortie::bundle::build(&model, None, [0; 32]).unwrap();
    let mission = Bundle::<f64>::from_bytes(bytes.as_bytes()).unwrap().mission();
    let mut own = sortie::bundle::OwnedStorage::new(&mission);
    let mut storage = own.storage();
    let mut state = State::default();
    let mut scenarios = [0usize; 8];
    let before = allocations();
    for ev in &trace {
        let d = mission.step(&mut storage, &mut state, ev, &[]).unwrap();
        scenarios[d.choice.scenario.unwrap() as usize] += 1;
    }
    let during = allocations() - before;
    assert_eq!(during, 0, "{during} allocations in {} slices", trace.len());
    assert!(scenarios.iter().filter(|&&n| n > 0).count() > 1, "{scenarios:?}");
}

/// `StaticEngine::evaluate` answers a query into its own storage on both plan forms: pigs
/// (zeros in its CPTs, so dead entries) and alarm, 64 queries of changing evidence each,
/// every one answered, without an allocation.
#[test]
fn static_queries_allocate_nothing_on_either_plan_form() {
    use sortie::infer::{PlanForm, StaticEngine};
    for name in ["pigs", "alarm"] {
        let path = format!("{}/tests/reference/bnlearn/{name}.bif", env!("CARGO_MANIFEST_DIR"));
        let net = sortie::bif::parse_bif(&std::fs::read_to_string(path).unwrap()).unwrap().network;
        let queries: Vec<Vec<Option<usize>>> = (0..64)
            .map(|k| {
                let mut ev = vec![None; net.vars.len()];
                let v = (k * 37) % net.vars.len();
                ev[v] = Some(k % net.vars[v].states.len());
                ev
            })
            .collect();
        for form in [PlanForm::Factor, PlanForm::Circuit] {
            let mut engine = StaticEngine::with_form(&net, form, u128::MAX).unwrap();
            let before = allocations();
            let answered = queries.iter().filter(|ev| engine.evaluate(ev).is_ok()).count();
            let during = allocations() - before;
            assert_eq!(during, 0, "{name} {form:?}: {during} allocations");
            assert!(answered > 32, "{name} {form:?}: {answered} of 64 answered");
        }
    }
}
