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
pub fn expand(net: &Network, cpt: &Cpt) -> Expansion {
    let cards = parent_cards(net, cpt);
    let n_configs: usize = cards.iter().product();
    let mut row_of = vec![None; n_configs];
    let mut used = vec![false; cpt.rows.len()];
    for (cfg, slot) in row_of.iter_mut().enumerate() {
        let states = decode(cfg, &cards);
        *slot = cpt.rows.iter().position(|r| match &r.key {
            RowMatch::Otherwise => true,
            RowMatch::Pattern(p) => p.iter().zip(&states).all(|(m, s)| m.is_none_or(|m| m == *s)),
        });
        if let Some(r) = *slot {
            used[r] = true;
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
