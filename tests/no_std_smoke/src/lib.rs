//! A `#![no_std]` staticlib that filters a two-slice HMM through `sortie::compiled`, with
//! every table and buffer in static storage, as an onboard core would.

#![no_std]

use sortie::compiled::Node;
use sortie::compiled::filter::{Filter, Memory, PlanRef};

// One variable `rain` {yes, no} observed through itself: P(rain) = (0.3, 0.7). The slice
// circuit is p0 * [rain=yes] + p1 * [rain=no], with one output (no interface).
static NODES: [Node; 7] = [
    Node::Param(0),
    Node::Param(1),
    Node::Indicator(0),
    Node::Indicator(1),
    Node::Mul(0, 2),
    Node::Mul(1, 3),
    Node::Add(4, 5),
];
static PARAMS: [f64; 2] = [0.3, 0.7];
static OFFSET: [u32; 1] = [0];
static INDICATOR_NODE: [Option<u32>; 2] = [Some(2), Some(3)];
static OUTPUTS: [u32; 1] = [6];

/// Filters three slices (rain observed, then unobserved, then no rain) and returns the
/// log-likelihood, or NaN on any error.
#[unsafe(no_mangle)]
pub extern "C" fn sortie_smoke_log_likelihood() -> f64 {
    let plan = PlanRef {
        nodes: &NODES,
        params: &PARAMS,
        indicator_offset: &OFFSET,
        indicator_node: &INDICATOR_NODE,
        n_belief: 0,
        outputs: &OUTPUTS,
        root: 6,
    };
    let mut values = [0.0; 7];
    let mut adjoint = [0.0; 7];
    let mut indicators = [0.0; 2];
    let mut belief = [0.0; 1];
    let mut marginals = [0.0; 2];
    let mem = Memory {
        values: &mut values,
        adjoint: &mut adjoint,
        indicators: &mut indicators,
        belief: &mut belief,
        marginals: &mut marginals,
        prediction: &mut [],
    };
    let Ok(mut filter) = Filter::new(plan, plan, None, mem) else {
        return f64::NAN;
    };
    for ev in [[Some(0u16)], [None], [Some(1)]] {
        if filter.step(&ev).is_err() {
            return f64::NAN;
        }
    }
    filter.log_likelihood()
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}
