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
///
/// Each variable's score is kept in an ordered queue and recomputed only when an
/// elimination can change it: a score depends on the variable's neighbours and on which of
/// them share a factor, and eliminating `x` changes only the neighbours of `x`'s
/// neighbours. So the order is the same as rescoring every variable at every step, in
/// near-linear time on sparse networks.
pub fn eliminate(b: &mut Builder, factors: Vec<Factor>, cards: &[usize], keep: &[usize]) -> Factor {
    let keep_set: BTreeSet<usize> = keep.iter().copied().collect();
    // Factors by creation: alive ones in this order are the list the elimination combines.
    let mut slots: Vec<Option<Factor>> = factors.into_iter().map(Some).collect();
    let mut of_var: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); cards.len()];
    for (k, f) in slots.iter().enumerate() {
        for &v in f.iter().flat_map(|f| &f.scope) {
            of_var[v].insert(k);
        }
    }
    let mut todo: BTreeSet<usize> =
        (0..cards.len()).filter(|v| !of_var[*v].is_empty() && !keep_set.contains(v)).collect();
    let mut score: Vec<(u128, u128)> = vec![(0, 0); cards.len()];
    let mut queue: BTreeSet<(u128, u128, usize)> = BTreeSet::new();
    for &v in &todo {
        score[v] = weigh(v, &slots, &of_var, cards);
        queue.insert((score[v].0, score[v].1, v));
    }
    while let Some((_, _, var)) = queue.pop_first() {
        todo.remove(&var);
        let ids: Vec<usize> = of_var[var].iter().copied().collect();
        let with: Vec<Factor> = ids.iter().filter_map(|&k| slots[k].take()).collect();
        for (f, &k) in with.iter().zip(&ids) {
            for &v in &f.scope {
                of_var[v].remove(&k);
            }
        }
        let scope: BTreeSet<usize> = with.iter().flat_map(|f| f.scope.iter().copied()).filter(|&v| v != var).collect();
        let scope: Vec<usize> = scope.into_iter().collect();
        let f = combine(b, &with, &scope, Some(var), cards);
        let id = slots.len();
        for &v in &f.scope {
            of_var[v].insert(id);
        }
        slots.push(Some(f));
        let mut affected = BTreeSet::new();
        for &u in &scope {
            affected.insert(u);
            for &k in &of_var[u] {
                affected.extend(slots[k].iter().flat_map(|f| f.scope.iter().copied()));
            }
        }
        for w in affected.into_iter().filter(|w| todo.contains(w)) {
            queue.remove(&(score[w].0, score[w].1, w));
            score[w] = weigh(w, &slots, &of_var, cards);
            queue.insert((score[w].0, score[w].1, w));
        }
    }
    let rest: Vec<Factor> = slots.into_iter().flatten().collect();
    combine(b, &rest, keep, None, cards)
}

/// A variable's elimination score: weighted fill-in (the table sizes of the neighbour
/// pairs that share no factor yet), then the size of the table its elimination makes.
fn weigh(v: usize, slots: &[Option<Factor>], of_var: &[BTreeSet<usize>], cards: &[usize]) -> (u128, u128) {
    let nb: BTreeSet<usize> = of_var[v]
        .iter()
        .filter_map(|&k| slots[k].as_ref())
        .flat_map(|f| f.scope.iter().copied())
        .filter(|&u| u != v)
        .collect();
    let nb: Vec<usize> = nb.into_iter().collect();
    let mut fill = 0u128;
    for (i, &a) in nb.iter().enumerate() {
        for &c in &nb[i + 1..] {
            if !of_var[a].iter().any(|k| of_var[c].contains(k)) {
                fill += (cards[a] * cards[c]) as u128;
            }
        }
    }
    let size: u128 = nb.iter().map(|&u| cards[u] as u128).product();
    (fill, size)
}
