//! The evidence the decision claims range over: every assignment of the observed
//! variables, the failures it observes, and its description in messages. A leaf of the
//! obligations: every claim reads it, it reads only the context.

use super::context::{Cx, Evidence};

/// The most evidence vectors a claim enumerates before it answers `unknown`.
pub const MAX_EVIDENCE: usize = 1 << 16;

/// Every assignment of the observed variables, each in one of its states (`partial`:
/// or unobserved), as full evidence vectors; `None` above `MAX_EVIDENCE`.
pub fn evidence_space(cx: &Cx<'_>, partial: bool) -> Option<Vec<Evidence>> {
    let extra = usize::from(partial);
    let cards: Vec<usize> = cx.observed.iter().map(|&v| cx.net.vars[v].states.len() + extra).collect();
    let total = cards.iter().try_fold(1usize, |a, &c| a.checked_mul(c).filter(|&n| n <= MAX_EVIDENCE))?;
    let mut out = Vec::with_capacity(total);
    for mut code in 0..total {
        let mut ev = vec![None; cx.net.vars.len()];
        for (k, &v) in cx.observed.iter().enumerate().rev() {
            let digit = code % cards[k];
            code /= cards[k];
            ev[v] = if partial { digit.checked_sub(1).map(|s| s as u16) } else { Some(digit as u16) };
        }
        out.push(ev);
    }
    Some(out)
}

/// The evidence vectors that observe some declared failure.
pub fn failure_evidence(cx: &Cx<'_>, partial: bool) -> Option<Vec<Evidence>> {
    let all = evidence_space(cx, partial)?;
    Some(all.into_iter().filter(|ev| observed_failure(cx, ev).is_some()).collect())
}

/// The first declared failure that `ev` observes (the engine's own test of it).
pub fn observed_failure(cx: &Cx<'_>, ev: &[Option<u16>]) -> Option<usize> {
    crate::compiled::decide::observed_failure(ev, &cx.failures[..])
}

/// `a=x, b=y` of the observed part of `ev`.
pub fn describe(cx: &Cx<'_>, ev: &[Option<u16>]) -> String {
    let m = cx.describe_evidence(ev);
    let parts: Vec<String> = m.iter().map(|(k, v)| format!("{k}={}", v.as_str().unwrap_or("?"))).collect();
    if parts.is_empty() { "no evidence".into() } else { parts.join(", ") }
}
