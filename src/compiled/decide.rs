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

/// Threshold rules as a table: rule `k` fires when the posterior of state `state(k)` is
/// at least `at_least(k)`. Host code keeps `(state, at_least)` pairs; a bundle keeps two
/// parallel arrays (`Thresholds`).
pub trait Rules<T> {
    /// Number of rules.
    fn count(&self) -> usize;
    /// Rule `k` (`k < count()`): the state it chooses and its threshold.
    fn rule(&self, k: usize) -> Option<(u16, &T)>;
    /// Rule `k` is `immediate`: its scenario is flown past hysteresis and dwell.
    fn immediate(&self, k: usize) -> bool {
        let _ = k;
        false
    }
}

impl<T> Rules<T> for [(u16, T)] {
    fn count(&self) -> usize {
        self.len()
    }
    fn rule(&self, k: usize) -> Option<(u16, &T)> {
        self.get(k).map(|(s, p)| (*s, p))
    }
}

/// Threshold rules as two parallel arrays, as a bundle stores them.
#[derive(Clone, Copy, Debug)]
pub struct Thresholds<'a, T> {
    /// Per rule, the decision state it chooses.
    pub state: &'a [u32],
    /// Per rule, the posterior it needs.
    pub at_least: &'a [T],
    /// Per rule, 1 when it is `immediate` (empty: none is).
    pub immediate: &'a [u32],
}

impl<T> Rules<T> for Thresholds<'_, T> {
    fn count(&self) -> usize {
        self.state.len().min(self.at_least.len())
    }
    fn rule(&self, k: usize) -> Option<(u16, &T)> {
        Some((u16::try_from(*self.state.get(k)?).ok()?, self.at_least.get(k)?))
    }
    fn immediate(&self, k: usize) -> bool {
        self.immediate.get(k).is_some_and(|&i| i != 0)
    }
}

/// The declared failures as a table: failure `k` is observing `state` of `var`.
pub trait Failures {
    /// Number of declared failures.
    fn count(&self) -> usize;
    /// Failure `k`: (variable, state).
    fn failure(&self, k: usize) -> Option<(usize, u16)>;
}

impl Failures for [(usize, u16)] {
    fn count(&self) -> usize {
        self.len()
    }
    fn failure(&self, k: usize) -> Option<(usize, u16)> {
        self.get(k).copied()
    }
}

impl Failures for [[u32; 2]] {
    fn count(&self) -> usize {
        self.len()
    }
    fn failure(&self, k: usize) -> Option<(usize, u16)> {
        let [v, s] = *self.get(k)?;
        Some((v as usize, u16::try_from(s).ok()?))
    }
}

/// The first threshold rule that fires. Rules are tried in declared order.
pub fn first_rule<T: PartialOrd, R: Rules<T> + ?Sized>(posterior: &[T], rules: &R) -> Option<usize> {
    (0..rules.count()).find(|&k| rules.rule(k).is_some_and(|(s, p)| posterior.get(s as usize).is_some_and(|x| x >= p)))
}

/// A declared rule that decided a slice.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// The failure rule: declared failure `k` (index into the network's `failures`) was observed.
    Failure(usize),
    /// Threshold rule `k` (index into the network's `thresholds`) fired.
    Threshold(usize),
}

/// The first declared failure that `evidence` observes.
pub fn observed_failure<F: Failures + ?Sized>(evidence: &[Option<u16>], failures: &F) -> Option<usize> {
    (0..failures.count())
        .find(|&k| failures.failure(k).is_some_and(|(v, s)| evidence.get(v).copied().flatten() == Some(s)))
}

/// The scenario decision of a slice, before placement: an observed declared failure
/// decides `emergency` whatever the posterior (the failure rule); otherwise the first
/// threshold rule that fires; otherwise `argmax`. Returns the decision and the rule that
/// made it (`None`: the argmax). With no emergency state the failure rule cannot apply.
pub fn decide_scenario<T: PartialOrd, F: Failures + ?Sized, R: Rules<T> + ?Sized>(
    evidence: &[Option<u16>],
    failures: &F,
    emergency: Option<u16>,
    posterior: &[T],
    thresholds: &R,
    argmax: Option<u16>,
) -> (Option<u16>, Option<Rule>) {
    if let (Some(k), Some(e)) = (observed_failure(evidence, failures), emergency) {
        return (Some(e), Some(Rule::Failure(k)));
    }
    match first_rule(posterior, thresholds).and_then(|k| Some((k, thresholds.rule(k)?.0))) {
        Some((k, s)) => (Some(s), Some(Rule::Threshold(k))),
        None => (argmax, None),
    }
}

/// The network's own decision (no failure rule, no fail-safe): the first threshold rule
/// that fires, else the argmax with ties to the more urgent priority. Returns the state and
/// the rule that chose it. The engine's decision and the obligations' exact procedure both
/// call this, in f64 and in exact rationals.
pub fn network_decision<T: PartialOrd, R: Rules<T> + ?Sized>(
    posterior: &[T],
    priority: &[u32],
    thresholds: &R,
    ranking: &mut [u16],
) -> Option<(u16, Option<usize>)> {
    let argmax = rank(posterior, priority, ranking)?;
    Some(match first_rule(posterior, thresholds).and_then(|k| Some((k, thresholds.rule(k)?.0))) {
        Some((k, s)) => (s, Some(k)),
        None => (argmax, None),
    })
}

/// What the decision carries from one slice to the next (`hysteresis` and `dwell`): the
/// scenario decided last and the challenger waiting to replace it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Held {
    /// The scenario the last slice decided, before any fallback (`None` before slice 0).
    pub scenario: Option<u16>,
    /// The scenario that led the held one by its margin in each of the last `streak` slices.
    pub challenger: Option<u16>,
    /// Slices in a row the challenger has led (0 without a challenger).
    pub streak: u32,
}

/// Per scenario, what it needs to replace the held one: a lead in posterior (`margin`; 0:
/// none) and a number of slices in a row with that lead (`dwell`; 0 or 1: none). Indexed by
/// scenario; empty tables hold nothing.
#[derive(Clone, Copy, Debug)]
pub struct Holds<'a, T> {
    /// Per scenario, the lead it needs.
    pub margin: &'a [T],
    /// Per scenario, the slices in a row.
    pub dwell: &'a [u32],
}

/// The arithmetic the hold rules need: whether a margin is positive, and a sum, exact in
/// fixed point and in rationals (`a >= b + m` rather than `a - b >= m`: no sign needed).
pub trait Lead: PartialOrd + Clone {
    /// Above zero.
    fn positive(&self) -> bool;
    /// `self + other`.
    fn plus(&self, other: &Self) -> Self;
}

impl<T: super::Num + PartialOrd> Lead for T {
    fn positive(&self) -> bool {
        *self > T::zero()
    }
    fn plus(&self, other: &Self) -> Self {
        self.add(*other)
    }
}

impl<T: Lead> Holds<'_, T> {
    /// Scenario `s`'s margin (if positive) and dwell (if above one slice).
    fn of(&self, s: u16) -> (Option<&T>, u32) {
        let margin = self.margin.get(s as usize).filter(|m| m.positive());
        (margin, self.dwell.get(s as usize).copied().unwrap_or(0))
    }

    /// Hysteresis and dwell. `proposed` is the slice's decision before them; `bypass` says
    /// the rule that chose it is never held (the failure rule, the fail-safe, an `immediate`
    /// threshold), and neither is the `emergency` scenario. A challenger replaces the held
    /// scenario when its posterior has led the held one's by its margin in each of its last
    /// `dwell` slices. Returns the scenario decided and, when the held one stays, the
    /// proposal it held back (`held.challenger` is set when that one leads); updates `held`.
    pub fn apply(
        &self,
        held: &mut Held,
        proposed: Option<u16>,
        bypass: bool,
        emergency: Option<u16>,
        posterior: &[T],
    ) -> (Option<u16>, Option<u16>) {
        let Some(p) = proposed else { return (None, None) };
        let (margin, dwell) = self.of(p);
        let current = held.scenario.filter(|&h| (h as usize) < posterior.len() && (p as usize) < posterior.len());
        let Some(h) =
            current.filter(|&h| !(bypass || h == p || Some(p) == emergency || (margin.is_none() && dwell <= 1)))
        else {
            *held = Held { scenario: Some(p), challenger: None, streak: 0 };
            return (Some(p), None);
        };
        let leads = margin.is_none_or(|m| posterior[p as usize] >= posterior[h as usize].plus(m));
        if !leads {
            *held = Held { scenario: Some(h), challenger: None, streak: 0 };
            return (Some(h), Some(p));
        }
        let streak = if held.challenger == Some(p) { held.streak.saturating_add(1) } else { 1 };
        if streak >= dwell {
            *held = Held { scenario: Some(p), challenger: None, streak: 0 };
            return (Some(p), None);
        }
        *held = Held { scenario: Some(h), challenger: Some(p), streak };
        (Some(h), Some(p))
    }
}

/// The scenario decision after hysteresis and dwell: `decided` is `decide_scenario`'s. A
/// slice that failed safe proposes the emergency scenario. The failure rule, the fail-safe,
/// `immediate` threshold rules and the emergency scenario pass at once; any other proposal
/// waits as `Holds::apply` says, and while it waits the held scenario is decided with no
/// rule. Returns the decision, its rule, and the challenger that waits.
pub fn hold_scenario<T: Lead, R: Rules<T> + ?Sized>(
    (chosen, rule): (Option<u16>, Option<Rule>),
    fail_safe: bool,
    emergency: Option<u16>,
    rules: &R,
    holds: &Holds<'_, T>,
    held: &mut Held,
    posterior: &[T],
) -> ((Option<u16>, Option<Rule>), Option<u16>) {
    let (chosen, rule) = match rule {
        None | Some(Rule::Threshold(_)) if fail_safe => (emergency, None),
        _ => (chosen, rule),
    };
    let bypass = fail_safe
        || match rule {
            Some(Rule::Failure(_)) => true,
            Some(Rule::Threshold(k)) => rules.immediate(k),
            None => false,
        };
    match holds.apply(held, chosen, bypass, emergency, posterior) {
        (s, None) => ((s, rule), None),
        (s, waiting) => ((s, None), waiting),
    }
}

/// One slice's decision. Plain data, so deciding allocates nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Choice {
    /// The scenario flown next (a state of the DBN's decision variable).
    pub scenario: Option<u16>,
    /// The rule that chose it, if one fired.
    pub rule: Option<Rule>,
    /// The scenario the rules or the argmax chose but hysteresis or dwell held back: the
    /// held scenario is flown instead (`Held` says how long the challenger has led).
    pub waiting: Option<u16>,
    /// The scenario the posterior (or a rule) chose, when it had no eligible placement and
    /// `scenario` is the fallback instead.
    pub fallback_from: Option<u16>,
    /// The chosen alternative of the flown scenario (index into its alternatives).
    pub placement: Option<usize>,
}

/// From the scenario decision to what is flown: a slice that failed safe flies `emergency`
/// (a failure rule still says so); the scenario's best eligible placement is `place(s)`;
/// when it has none, `fallback` is flown (if it differs) with its own placement, and the
/// choice records where it fell back from.
pub fn fly(
    (chosen, rule): (Option<u16>, Option<Rule>),
    fail_safe: bool,
    emergency: Option<u16>,
    fallback: Option<u16>,
    mut place: impl FnMut(u16) -> Option<usize>,
) -> Choice {
    let (chosen, rule) = match rule {
        None | Some(Rule::Threshold(_)) if fail_safe => (emergency, None),
        _ => (chosen, rule),
    };
    let Some(s) = chosen else {
        return Choice { scenario: None, rule, fallback_from: None, placement: None, waiting: None };
    };
    if let Some(k) = place(s) {
        return Choice { scenario: Some(s), rule, fallback_from: None, placement: Some(k), waiting: None };
    }
    let to = fallback.filter(|&f| f != s);
    let placement = to.and_then(&mut place);
    Choice { scenario: to.or(Some(s)), rule, fallback_from: Some(s), placement, waiting: None }
}

/// The code of the MCDM's external evidence: mixed radix over the externals
/// (`externals[k] = (MCDM variable, states)`), digit 0 = unobserved, s + 1 = state s. A
/// state out of range counts as unobserved. The placement table is indexed by it.
pub fn evidence_code(externals: &[[u32; 2]], observed: &[Option<u16>]) -> usize {
    externals.iter().fold(0usize, |code, &[v, card]| {
        let obs = observed.get(v as usize).copied().flatten().filter(|&s| u32::from(s) < card);
        code.wrapping_mul(card as usize + 1).wrapping_add(obs.map_or(0, |s| s as usize + 1))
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
