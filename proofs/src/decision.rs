//! The decision function's rules (verification issue, "Kani-compatible harnesses"): the
//! failure rule always wins, and the decision is always one of the scenarios. Discharges,
//! at the level of the core function, what `su_on_failure` relies on at run time: an
//! observed declared failure decides the emergency scenario whatever the posterior and
//! the threshold rules say.

use sortie::compiled::decide::{Rule, decide_scenario, rank};

/// Four scenarios, the last the emergency; three observed variables, variable 0's state 1
/// a declared failure; two threshold rules.
///
/// Assumptions: the posterior's entries are finite (NaN compares false everywhere, which
/// the filter never produces); thresholds name scenarios.
pub fn check_failure_rule_always_wins(evidence: [Option<u16>; 3], posterior: [f64; 4], thresholds: [(u16, f64); 2]) {
    let failures = [(0usize, 1u16)];
    let emergency = Some(3u16);
    let priority = [4, 3, 2, 1];
    let mut ranking = [0u16; 4];
    let argmax = rank(&posterior, &priority, &mut ranking);
    let (decision, rule) = decide_scenario(&evidence, &failures[..], emergency, &posterior, &thresholds[..], argmax);
    if evidence[0] == Some(1) {
        assert_eq!(decision, Some(3));
        assert_eq!(rule, Some(Rule::Failure(0)));
    } else {
        assert_ne!(rule, Some(Rule::Failure(0)));
    }
    // The decision is a scenario: the argmax, a rule's state, or the emergency.
    let d = decision.expect("four scenarios always give a decision");
    assert!(d < 4);
    match rule {
        Some(Rule::Threshold(k)) => assert_eq!(d, thresholds[k].0),
        None => assert_eq!(Some(d), argmax),
        Some(Rule::Failure(_)) => assert_eq!(d, 3),
    }
}

#[cfg(kani)]
#[kani::proof]
#[kani::unwind(6)]
fn kani_failure_rule_always_wins() {
    let evidence: [Option<u16>; 3] = kani::any();
    let posterior: [f64; 4] = kani::any();
    kani::assume(posterior.iter().all(|p| p.is_finite()));
    let states: [u16; 2] = kani::any();
    let at: [f64; 2] = kani::any();
    kani::assume(states.iter().all(|&s| s < 4) && at.iter().all(|p| p.is_finite()));
    check_failure_rule_always_wins(evidence, posterior, [(states[0], at[0]), (states[1], at[1])]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn obs() -> impl Strategy<Value = Option<u16>> {
        prop_oneof![Just(None), (0u16..2).prop_map(Some)]
    }

    proptest! {
        #[test]
        fn failure_rule_always_wins(
            evidence in [obs(), obs(), obs()],
            posterior in [0.0f64..=1.0, 0.0f64..=1.0, 0.0f64..=1.0, 0.0f64..=1.0],
            thresholds in [(0u16..4, 0.0f64..=1.0), (0u16..4, 0.0f64..=1.0)],
        ) {
            check_failure_rule_always_wins(evidence, posterior, thresholds);
        }
    }
}
