//! The ranking and argmax of `compiled::decide::rank`: "the chosen scenario is the argmax
//! of the filtered posterior; ties go to the more urgent priority; the engine also returns
//! the full ranking" (MISSION-NOTES 4).

use sortie::compiled::decide::rank;

/// Assumes: 8 states (the case study's scenarios), posteriors finite in [0, 1] (the filter
/// guarantees this), any priorities.
pub fn check_rank_orders_by_posterior_then_priority(posterior: [f64; 8], priority: [u32; 8]) {
    let mut ranking = [0u16; 8];
    let decision = rank(&posterior, &priority, &mut ranking).expect("8 states, 8 priorities");
    assert_eq!(decision, ranking[0]);
    // A permutation of the states.
    let mut seen = [false; 8];
    for &k in &ranking {
        assert!(!seen[k as usize]);
        seen[k as usize] = true;
    }
    // Sorted: higher posterior first, equal posteriors by priority, then index.
    for w in ranking.windows(2) {
        let (a, b) = (w[0] as usize, w[1] as usize);
        assert!(posterior[a] > posterior[b] || (posterior[a] == posterior[b] && (priority[a], a) < (priority[b], b)));
    }
    // The decision is an argmax.
    assert!(posterior.iter().all(|&p| p <= posterior[decision as usize]));
}

#[cfg(kani)]
#[kani::proof]
#[kani::unwind(10)]
fn kani_rank_orders_by_posterior_then_priority() {
    let posterior: [f64; 8] = kani::any();
    kani::assume(posterior.iter().all(|p| p.is_finite() && (0.0..=1.0).contains(p)));
    check_rank_orders_by_posterior_then_priority(posterior, kani::any());
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn rank_orders_by_posterior_then_priority(
            // Few distinct values, so ties are common.
            posterior in prop::array::uniform8(prop::sample::select(vec![0.0, 0.1, 0.25, 0.5, 1.0])),
            priority in prop::array::uniform8(0u32..4),
        ) {
            check_rank_orders_by_posterior_then_priority(posterior, priority);
        }
    }
}
