//! The scenario decision: the argmax of the filtered posterior, ties to the more urgent
//! priority (smaller number first), with the full ranking. Allocation-free.

/// Orders the states: higher posterior first; equal posteriors by priority (1 = most
/// urgent), then by state index so the order is total. Writes `ranking[..n]` where
/// `n = posterior.len()`; returns the decision (`ranking[0]`), or `None` when the slices
/// have different lengths or there is no state.
///
/// Ties are exact f64 equality: the decision is a function of the computed posterior,
/// the same function the verifier encodes.
pub fn rank<T: PartialOrd>(posterior: &[T], priority: &[u32], ranking: &mut [u16]) -> Option<u16> {
    let n = posterior.len();
    if n == 0 || priority.len() != n || ranking.len() < n || n > u16::MAX as usize {
        return None;
    }
    for (k, r) in ranking[..n].iter_mut().enumerate() {
        *r = k as u16;
    }
    let before = |a: u16, b: u16| {
        let (pa, pb) = (&posterior[a as usize], &posterior[b as usize]);
        if pa != pb {
            return pa > pb;
        }
        (priority[a as usize], a) < (priority[b as usize], b)
    };
    // Insertion sort: n is the number of scenarios (8 in the case study), and it needs no
    // allocation.
    for i in 1..n {
        let mut j = i;
        while j > 0 && before(ranking[j], ranking[j - 1]) {
            ranking.swap(j, j - 1);
            j -= 1;
        }
    }
    Some(ranking[0])
}

/// The first threshold rule that fires: `thresholds[k] = (state, at_least)` fires when the
/// state's posterior is at least `at_least`. Rules are tried in declared order.
pub fn first_rule<T: PartialOrd>(posterior: &[T], thresholds: &[(u16, T)]) -> Option<usize> {
    thresholds.iter().position(|(s, p)| posterior.get(*s as usize).is_some_and(|x| x >= p))
}

/// A declared rule that decided a slice.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// The failure rule: declared failure `k` (index into the network's `failures`) was observed.
    Failure(usize),
    /// Threshold rule `k` (index into the network's `thresholds`) fired.
    Threshold(usize),
}

/// The first declared failure (`failures[k] = (variable, state)`) that `evidence` observes.
pub fn observed_failure(evidence: &[Option<u16>], failures: &[(usize, u16)]) -> Option<usize> {
    failures.iter().position(|&(v, s)| evidence.get(v).copied().flatten() == Some(s))
}

/// The scenario decision of a slice, before placement: an observed declared failure
/// (`failures[k] = (variable, state)`) decides `emergency` whatever the posterior (the
/// failure rule); otherwise the first threshold rule that fires; otherwise `argmax`.
/// Returns the decision and the rule that made it (`None`: the argmax). With no
/// emergency state the failure rule cannot apply.
pub fn decide_scenario(
    evidence: &[Option<u16>],
    failures: &[(usize, u16)],
    emergency: Option<u16>,
    posterior: &[f64],
    thresholds: &[(u16, f64)],
    argmax: Option<u16>,
) -> (Option<u16>, Option<Rule>) {
    if let (Some(k), Some(e)) = (observed_failure(evidence, failures), emergency) {
        return (Some(e), Some(Rule::Failure(k)));
    }
    match first_rule(posterior, thresholds) {
        Some(k) => (Some(thresholds[k].0), Some(Rule::Threshold(k))),
        None => (argmax, None),
    }
}

/// The network's own decision (no failure rule, no fail-safe): the first threshold rule
/// that fires, else the argmax with ties to the more urgent priority. Returns the state and
/// the rule that chose it. The engine's decision and the obligations' exact procedure both
/// call this, in f64 and in exact rationals.
pub fn network_decision<T: PartialOrd>(
    posterior: &[T],
    priority: &[u32],
    thresholds: &[(u16, T)],
    ranking: &mut [u16],
) -> Option<(u16, Option<usize>)> {
    let argmax = rank(posterior, priority, ranking)?;
    Some(match first_rule(posterior, thresholds) {
        Some(k) => (thresholds[k].0, Some(k)),
        None => (argmax, None),
    })
}

#[cfg(test)]
mod tests {
    use super::rank;

    #[test]
    fn argmax_wins_and_ties_go_to_the_more_urgent() {
        let mut r = [0u16; 3];
        assert_eq!(rank(&[0.2, 0.5, 0.3], &[1, 2, 3], &mut r), Some(1));
        assert_eq!(r, [1, 2, 0]);
        assert_eq!(rank(&[0.4, 0.2, 0.4], &[3, 2, 1], &mut r), Some(2));
        assert_eq!(r, [2, 0, 1]);
        assert_eq!(rank(&[0.5, 0.5], &[1, 2, 3], &mut r), None);
    }
}
