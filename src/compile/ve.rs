//! Symbolic variable elimination: factors whose entries are circuit nodes, eliminated in a
//! weighted min-fill order (min-degree breaks ties), leaving a factor over the kept variables.

use super::builder::Builder;
use std::collections::BTreeSet;

/// A factor: a scope (variable ids, last one fastest) and one node per assignment.
#[derive(Clone, Debug)]
pub struct Factor {
    /// The variables, in table order.
    pub scope: Vec<usize>,
    /// One node per assignment, mixed radix with the last variable fastest.
    pub entries: Vec<u32>,
}

/// Strides of `scope` under `cards` (last fastest).
fn strides(scope: &[usize], cards: &[usize]) -> Vec<usize> {
    let mut s = vec![1; scope.len()];
    for k in (0..scope.len().saturating_sub(1)).rev() {
        s[k] = s[k + 1] * cards[scope[k + 1]];
    }
    s
}

/// Multiplies `factors` and sums out `var` (if given), producing a factor over `out_scope`.
fn combine(b: &mut Builder, factors: &[Factor], out_scope: &[usize], var: Option<usize>, cards: &[usize]) -> Factor {
    let out_len: usize = out_scope.iter().map(|&v| cards[v]).product();
    let strides_f: Vec<Vec<usize>> = factors.iter().map(|f| strides(&f.scope, cards)).collect();
    let sum_card = var.map_or(1, |v| cards[v]);
    let mut entries = Vec::with_capacity(out_len);
    let mut assign = vec![0usize; cards.len()];
    let mut terms = Vec::with_capacity(sum_card);
    let mut prods = Vec::with_capacity(factors.len());
    for idx in 0..out_len {
        let mut rest = idx;
        for &v in out_scope.iter().rev() {
            assign[v] = rest % cards[v];
            rest /= cards[v];
        }
        terms.clear();
        for x in 0..sum_card {
            if let Some(v) = var {
                assign[v] = x;
            }
            prods.clear();
            for (f, st) in factors.iter().zip(&strides_f) {
                let off: usize = f.scope.iter().zip(st).map(|(&v, s)| assign[v] * s).sum();
                prods.push(f.entries[off]);
            }
            let p = b.product(&prods);
            terms.push(p);
        }
        let s = b.sum(&terms);
        entries.push(s);
    }
    Factor { scope: out_scope.to_vec(), entries }
}

/// Eliminates every variable not in `keep`, then multiplies what is left into one factor
/// over `keep` (in that order).
pub fn eliminate(b: &mut Builder, mut factors: Vec<Factor>, cards: &[usize], keep: &[usize]) -> Factor {
    let keep_set: BTreeSet<usize> = keep.iter().copied().collect();
    let mut todo: BTreeSet<usize> =
        factors.iter().flat_map(|f| f.scope.iter().copied()).filter(|v| !keep_set.contains(v)).collect();
    while let Some(var) = pick(&factors, &todo, cards) {
        todo.remove(&var);
        let (with, without): (Vec<Factor>, Vec<Factor>) = factors.into_iter().partition(|f| f.scope.contains(&var));
        let scope: BTreeSet<usize> = with.iter().flat_map(|f| f.scope.iter().copied()).filter(|&v| v != var).collect();
        let scope: Vec<usize> = scope.into_iter().collect();
        let f = combine(b, &with, &scope, Some(var), cards);
        factors = without;
        factors.push(f);
    }
    combine(b, &factors, keep, None, cards)
}

/// The next variable to eliminate: least weighted fill-in, then smallest resulting table.
fn pick(factors: &[Factor], todo: &BTreeSet<usize>, cards: &[usize]) -> Option<usize> {
    todo.iter()
        .map(|&v| {
            let nb: BTreeSet<usize> = factors
                .iter()
                .filter(|f| f.scope.contains(&v))
                .flat_map(|f| f.scope.iter().copied())
                .filter(|&u| u != v)
                .collect();
            let nb: Vec<usize> = nb.into_iter().collect();
            let mut fill = 0u128;
            for (i, &a) in nb.iter().enumerate() {
                for &c in &nb[i + 1..] {
                    if !factors.iter().any(|f| f.scope.contains(&a) && f.scope.contains(&c)) {
                        fill += (cards[a] * cards[c]) as u128;
                    }
                }
            }
            let size: u128 = nb.iter().map(|&u| cards[u] as u128).product();
            ((fill, size, v), v)
        })
        .min()
        .map(|(_, v)| v)
}
