//! The slice update allocates nothing: a counting global allocator sees zero allocations
//! over 10^4 slices of the case study (after the engine and the trace are built).

mod common;

use sortie::engine::Engine;
use sortie::engine::sample::Sampler;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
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
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for ev in &trace {
        let step = engine.step(ev).unwrap();
        decisions[step.decision().unwrap() as usize] += 1;
    }
    let during = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert_eq!(during, 0, "{during} allocations in {slices} slices");
    // The run did real work: more than one scenario was chosen along the way.
    assert!(decisions.iter().filter(|&&n| n > 0).count() > 1, "{decisions:?}");
}
