//! The core filter's contract: "the plan evaluator and the slice update ... return errors
//! instead of panicking" and keep the belief normalised (inference issue, "The embedded
//! core"). The plan is a two-state hidden variable with a noisy two-state sensor and a
//! temporal arc, as the core would see it onboard: static tables, caller storage.

use sortie::compiled::filter::{Filter, Memory, PlanRef, StepError};
use sortie::compiled::{EvalError, Inputs, Node, forward};

/// Slice 0: for each x, P(x) [x] (P(y=0|x) [y=0] + P(y=1|x) [y=1]); outputs per x, root
/// their sum. Params: 0 P(x=0), 1 P(x=1), 2 P(y=0|x=0), 3 P(y=1|x=0), 4 P(y=0|x=1),
/// 5 P(y=1|x=1), 6 and 7 the transition's 0.9 and 0.1.
const INITIAL: [Node; 21] = [
    Node::Param(0),
    Node::Param(1),
    Node::Param(2),
    Node::Param(3),
    Node::Param(4),
    Node::Param(5),
    Node::Indicator(0),
    Node::Indicator(1),
    Node::Indicator(2),
    Node::Indicator(3),
    Node::Mul(2, 8),
    Node::Mul(3, 9),
    Node::Add(10, 11),
    Node::Mul(4, 8),
    Node::Mul(5, 9),
    Node::Add(13, 14),
    Node::Mul(0, 6),
    Node::Mul(1, 7),
    Node::Mul(16, 12),
    Node::Mul(17, 15),
    Node::Add(18, 19),
];

/// Slices t >= 1: the belief (b0, b1) through a transition that keeps x with 0.9, then the
/// indicator of x and the sensor term, per x.
const TRANSITION: [Node; 29] = [
    Node::Param(2),
    Node::Param(3),
    Node::Param(4),
    Node::Param(5),
    Node::Param(6),
    Node::Param(7),
    Node::Indicator(0),
    Node::Indicator(1),
    Node::Indicator(2),
    Node::Indicator(3),
    Node::Belief(0),
    Node::Belief(1),
    Node::Mul(4, 10),
    Node::Mul(5, 11),
    Node::Add(12, 13),
    Node::Mul(5, 10),
    Node::Mul(4, 11),
    Node::Add(15, 16),
    Node::Mul(0, 8),
    Node::Mul(1, 9),
    Node::Add(18, 19),
    Node::Mul(2, 8),
    Node::Mul(3, 9),
    Node::Add(21, 22),
    Node::Mul(14, 6),
    Node::Mul(17, 7),
    Node::Mul(24, 20),
    Node::Mul(25, 23),
    Node::Add(26, 27),
];

const PARAMS: [f64; 8] = [0.3, 0.7, 0.8, 0.2, 0.25, 0.75, 0.9, 0.1];
const OFFSET: [u32; 2] = [0, 2];
const INDICATOR_NODE: [u32; 4] = [6, 7, 8, 9];

fn plans() -> (PlanRef<'static>, PlanRef<'static>) {
    static INITIAL_OUT: [u32; 2] = [18, 19];
    static TRANSITION_OUT: [u32; 2] = [26, 27];
    let initial = PlanRef {
        nodes: &INITIAL,
        params: &PARAMS,
        indicator_offset: &OFFSET,
        indicator_node: &INDICATOR_NODE,
        n_belief: 0,
        outputs: &INITIAL_OUT,
        root: 20,
    };
    let transition = PlanRef { nodes: &TRANSITION, n_belief: 2, outputs: &TRANSITION_OUT, root: 28, ..initial };
    (initial, transition)
}

/// Assumes: any evidence per slice for three slices, each variable unobserved or given
/// any state number (in range or not). Claims: no panic; a slice either errs on its
/// evidence (and leaves the filter where it was) or leaves a belief that sums to 1 and
/// marginals in [0, 1], with a finite log-likelihood that never rises (beyond rounding).
pub fn check_filter_steps_never_panic_and_stay_normalised(evidence: [[Option<u16>; 2]; 3]) {
    let (initial, transition) = plans();
    let (mut values, mut adjoint) = ([0.0; 29], [0.0; 29]);
    let (mut indicators, mut belief, mut marginals) = ([0.0; 4], [0.5; 2], [0.0; 4]);
    let mem = Memory {
        values: &mut values,
        adjoint: &mut adjoint,
        indicators: &mut indicators,
        belief: &mut belief,
        marginals: &mut marginals,
        prediction: &mut [],
    };
    let mut filter = Filter::new(initial, transition, None, mem).expect("the plans fit their storage");
    let mut last = 0.0;
    for ev in &evidence {
        let t = filter.t();
        match filter.step(ev) {
            Ok(s) => {
                assert!((filter.belief().iter().sum::<f64>() - 1.0).abs() <= 1e-12);
                assert!(filter.marginals().iter().all(|m| (0.0..=1.0 + 1e-12).contains(m)));
                // P(e_t | past) <= 1, up to the rounding of a slice with nothing observed.
                assert!(s.log_likelihood.is_finite() && s.log_likelihood <= last + 1e-12);
                last = s.log_likelihood;
            }
            Err(StepError::NoSuchState { var }) => {
                assert!(ev[var as usize].is_some_and(|s| s >= 2));
                assert_eq!(filter.t(), t);
            }
            Err(StepError::ImpossibleEvidence) => assert_eq!(filter.t(), t),
            Err(e) => panic!("unexpected error {e:?}"),
        }
    }
}

/// Assumes: any list of up to 6 nodes, any root. Claims: the evaluator returns a result
/// or a `MalformedPlan`/`InputTooShort` error; it never panics or reads out of bounds.
pub fn check_forward_rejects_malformed_plans(nodes: &[Node]) {
    let mut values = [0.0f64; 6];
    let inputs = Inputs { params: &[0.5], indicators: &[1.0], belief: &[] };
    match forward(nodes, inputs, &mut values) {
        Ok(()) | Err(EvalError::MalformedPlan) | Err(EvalError::InputTooShort) => {}
        Err(EvalError::StorageTooSmall) => assert!(nodes.len() > 6),
    }
}

#[cfg(kani)]
#[kani::proof]
#[kani::unwind(30)]
fn kani_filter_steps_never_panic_and_stay_normalised() {
    check_filter_steps_never_panic_and_stay_normalised(kani::any());
}

/// A node from plain numbers (Kani has no `Arbitrary` for `Node`, and the orphan rule keeps
/// it from being implemented here): the tag picks the kind, `a` and `b` its fields.
pub fn node_from(tag: u8, a: u32, b: u32) -> Node {
    match tag % 7 {
        0 => Node::Zero,
        1 => Node::One,
        2 => Node::Param(a),
        3 => Node::Indicator(a),
        4 => Node::Belief(a),
        5 => Node::Add(a, b),
        _ => Node::Mul(a, b),
    }
}

#[cfg(kani)]
#[kani::proof]
#[kani::unwind(8)]
fn kani_forward_rejects_malformed_plans() {
    let (tags, a, b): ([u8; 4], [u32; 4], [u32; 4]) = (kani::any(), kani::any(), kani::any());
    let nodes: [Node; 4] = std::array::from_fn(|k| node_from(tags[k], a[k], b[k]));
    check_forward_rejects_malformed_plans(&nodes);
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn node() -> impl Strategy<Value = Node> {
        prop_oneof![
            Just(Node::Zero),
            Just(Node::One),
            (0u32..3).prop_map(Node::Param),
            (0u32..3).prop_map(Node::Indicator),
            (0u32..2).prop_map(Node::Belief),
            (0u32..8, 0u32..8).prop_map(|(a, b)| Node::Add(a, b)),
            (0u32..8, 0u32..8).prop_map(|(a, b)| Node::Mul(a, b)),
        ]
    }

    proptest! {
        #[test]
        fn filter_steps_never_panic_and_stay_normalised(
            evidence in prop::array::uniform3(prop::array::uniform2(prop::option::of(0u16..4)))
        ) {
            check_filter_steps_never_panic_and_stay_normalised(evidence);
        }

        #[test]
        fn forward_rejects_malformed_plans(nodes in prop::collection::vec(node(), 0..9)) {
            check_forward_rejects_malformed_plans(&nodes);
        }
    }
}
