//! Row expansion: which declared row covers each parent configuration (first match wins).
//!
//! Configurations are numbered in mixed radix with the last parent varying fastest, the
//! order BIF files and the compiled plan use.

use super::{Cpt, Network, RowMatch};

/// The result of matching every configuration against the rows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Expansion {
    /// Per configuration, the index of the row that covers it.
    pub row_of: Vec<Option<usize>>,
    /// Rows that cover no configuration because earlier rows took them all.
    pub shadowed: Vec<usize>,
}

impl Expansion {
    /// The first configuration no row covers.
    pub fn first_uncovered(&self) -> Option<usize> {
        self.row_of.iter().position(Option::is_none)
    }
}

/// Cardinalities of a CPT's parents, in order.
pub fn parent_cards(net: &Network, cpt: &Cpt) -> Vec<usize> {
    cpt.parents.iter().map(|p| net.vars[p.var].states.len()).collect()
}

/// Decodes configuration `index` into one state per parent.
pub fn decode(mut index: usize, cards: &[usize]) -> Vec<usize> {
    let mut out = vec![0; cards.len()];
    for (slot, card) in out.iter_mut().zip(cards).rev() {
        *slot = index % card;
        index /= card;
    }
    out
}

/// Matches every configuration. The caller has bounded the table size at lowering.
/// Row by row: each row fills the configurations it matches that no earlier row took
/// (an odometer over its wildcards), so a table costs its size, not size x rows.
pub fn expand(net: &Network, cpt: &Cpt) -> Expansion {
    let cards = parent_cards(net, cpt);
    let n_configs: usize = cards.iter().product();
    let mut row_of = vec![None; n_configs];
    let mut left = n_configs;
    let mut used = vec![false; cpt.rows.len()];
    // Place values of the mixed radix, last parent fastest.
    let mut place = vec![1usize; cards.len()];
    for k in (0..cards.len().saturating_sub(1)).rev() {
        place[k] = place[k + 1] * cards[k + 1];
    }
    for (r, row) in cpt.rows.iter().enumerate() {
        if left == 0 {
            break;
        }
        let mut take = |cfg: usize, row_of: &mut Vec<Option<usize>>| {
            if row_of[cfg].is_none() {
                row_of[cfg] = Some(r);
                used[r] = true;
                left -= 1;
            }
        };
        match &row.key {
            RowMatch::Otherwise => (0..n_configs).for_each(|cfg| take(cfg, &mut row_of)),
            RowMatch::Pattern(written) => {
                // A pattern shorter than the parents (the unconditional row) leaves the
                // rest as wildcards.
                let p: Vec<Option<usize>> = (0..cards.len()).map(|k| written.get(k).copied().flatten()).collect();
                if p.iter().zip(&cards).any(|(m, &c)| m.is_some_and(|s| s >= c)) {
                    continue;
                }
                let base: usize = p.iter().zip(&place).map(|(m, &w)| m.unwrap_or(0) * w).sum();
                let wild: Vec<usize> = (0..p.len()).filter(|&k| p[k].is_none()).collect();
                let mut digits = vec![0usize; wild.len()];
                loop {
                    let cfg = base + wild.iter().zip(&digits).map(|(&k, &d)| d * place[k]).sum::<usize>();
                    take(cfg, &mut row_of);
                    // Advance the odometer over the wildcards, last fastest.
                    let mut j = wild.len();
                    loop {
                        if j == 0 {
                            break;
                        }
                        j -= 1;
                        digits[j] += 1;
                        if digits[j] < cards[wild[j]] {
                            break;
                        }
                        digits[j] = 0;
                        if j == 0 {
                            j = usize::MAX;
                            break;
                        }
                    }
                    if j == usize::MAX || wild.is_empty() {
                        break;
                    }
                }
            }
        }
    }
    let shadowed = (0..cpt.rows.len()).filter(|&r| !used[r]).collect();
    Expansion { row_of, shadowed }
}

/// Describes configuration `index` as `parent=state, ...`.
pub fn describe_config(net: &Network, cpt: &Cpt, index: usize) -> String {
    let cards = parent_cards(net, cpt);
    let states = decode(index, &cards);
    cpt.parents
        .iter()
        .zip(states)
        .map(|(p, s)| {
            let v = &net.vars[p.var];
            let lag = if p.lag == 0 { String::new() } else { format!("[t-{}]", p.lag) };
            format!("{}{lag}={}", v.name, v.states[s])
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{CptRow, Parent, Var, VarKind};
    use rand::{Rng, SeedableRng};

    fn var(name: String, states: Vec<String>) -> Var {
        let kind = VarKind::Chance;
        Var {
            name,
            kind,
            states,
            reads: None,
            weight: None,
            utility: Vec::new(),
            above: None,
            derived: None,
            meta: Default::default(),
        }
    }

    /// The definition: per configuration, the first row whose pattern matches.
    fn first_match(cards: &[usize], rows: &[CptRow]) -> Vec<Option<usize>> {
        (0..cards.iter().product())
            .map(|cfg| {
                let states = decode(cfg, cards);
                rows.iter().position(|r| match &r.key {
                    RowMatch::Otherwise => true,
                    RowMatch::Pattern(p) => p.iter().zip(&states).all(|(m, s)| m.is_none_or(|m| m == *s)),
                })
            })
            .collect()
    }

    #[test]
    fn row_by_row_filling_is_first_match() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for _ in 0..400 {
            let n_parents = rng.random_range(0..5);
            let cards: Vec<usize> = (0..n_parents).map(|_| rng.random_range(1..4)).collect();
            let mut vars: Vec<Var> = cards
                .iter()
                .enumerate()
                .map(|(k, &c)| var(format!("p{k}"), (0..c).map(|s| format!("s{s}")).collect()))
                .collect();
            vars.push(var("x".into(), vec!["a".into()]));
            let rows: Vec<CptRow> = (0..rng.random_range(0..6))
                .map(|_| {
                    let key = if rng.random_bool(0.15) {
                        RowMatch::Otherwise
                    } else {
                        RowMatch::Pattern(
                            cards.iter().map(|&c| rng.random_bool(0.6).then(|| rng.random_range(0..c))).collect(),
                        )
                    };
                    CptRow { key, probs: Vec::new(), written_sum: None }
                })
                .collect();
            let net = Network { vars, ..Network::default() };
            let cpt = Cpt { parents: (0..n_parents).map(|var| Parent { var, lag: 0 }).collect(), rows };
            let ex = expand(&net, &cpt);
            let want = first_match(&cards, &cpt.rows);
            assert_eq!(
                ex.row_of,
                want,
                "cards {cards:?} rows {:?}",
                cpt.rows.iter().map(|r| &r.key).collect::<Vec<_>>()
            );
            let used: Vec<usize> = (0..cpt.rows.len()).filter(|r| !want.contains(&Some(*r))).collect();
            assert_eq!(ex.shadowed, used);
        }
    }
}
