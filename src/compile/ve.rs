//! Symbolic variable elimination: factors whose entries are circuit nodes, eliminated in
//! the order of `order` (weighted min-fill), leaving a factor over the kept variables.

use super::builder::Builder;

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

/// Eliminates every variable not in `keep` in the order `order::order` gives (its
/// deterministic tie-break, so a spec compiles to the same circuit every time), then
/// multiplies what is left into one factor over `keep` (in that order).
pub fn eliminate(b: &mut Builder, factors: Vec<Factor>, cards: &[usize], keep: &[usize]) -> Factor {
    let scopes: Vec<Vec<usize>> = factors.iter().map(|f| f.scope.clone()).collect();
    let order = super::order::order(&scopes, cards, keep, None);
    let mut slots: Vec<Option<Factor>> = factors.into_iter().map(Some).collect();
    let mut last = None;
    for step in &order.steps {
        let with: Vec<Factor> = step.inputs.iter().filter_map(|&k| slots[k].take()).collect();
        let f = combine(b, &with, &step.scope, step.var, cards);
        if step.var.is_none() {
            last = Some(f);
        } else {
            slots.push(Some(f));
        }
    }
    last.unwrap_or_else(|| combine(b, &[], keep, None, cards))
}
