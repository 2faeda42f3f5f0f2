//! The elimination order, on scopes alone: which factors each step multiplies and which
//! variable it sums out. Both plan forms replay it (the scalar circuit in `ve`, the dense
//! factor plan in `factor`), and its table sizes are the estimate a size limit checks
//! before anything is allocated.
//!
//! The order is weighted min-fill (the table sizes of the neighbour pairs that share no
//! factor yet), then the size of the table the elimination makes, then a tie-break: the
//! variable index, or with a seed a pseudo-random key, so a few seeded runs explore
//! other orders among the ties; `improve` and `best` also try min-size, the declared order
//! and its reverse (`Heuristic`), and keep the smallest total.

use std::collections::BTreeSet;

/// One elimination step: multiply `inputs` (factor ids: the initial factors are
/// `0..n_initial`, step k makes factor `n_initial + k`), sum out `var` if any, giving a
/// factor over `scope` (sorted).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Step {
    /// The factors multiplied.
    pub inputs: Vec<usize>,
    /// The variable summed out; `None` for the last step, which keeps `keep`.
    pub var: Option<usize>,
    /// The scope of the factor made.
    pub scope: Vec<usize>,
}

/// A whole elimination.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Order {
    /// The steps, the last one over the kept variables.
    pub steps: Vec<Step>,
    /// How many factors there were before the first step.
    pub n_initial: usize,
    /// The sum, over the steps, of the table each step iterates (its scope with `var`):
    /// the work of one pass, and what a size limit is checked against.
    pub clique_entries: u128,
    /// The largest table a step iterates.
    pub largest_clique: u128,
    /// The search stopped once `clique_entries` passed its bound: the steps are a prefix,
    /// and the totals are a lower bound on the whole elimination's.
    pub cut_short: bool,
}

fn size(scope: &[usize], cards: &[usize]) -> u128 {
    scope.iter().map(|&v| cards[v] as u128).product()
}

/// A small deterministic generator (SplitMix64) for the seeded tie-breaks.
fn mix(seed: u64, v: usize) -> u64 {
    let mut z = seed.wrapping_add((v as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Eliminates every variable that appears in `scopes` and is not in `keep`.
///
/// Each variable's score is kept in an ordered queue and recomputed only when an
/// elimination can change it: a score depends on the variable's neighbours and on which of
/// them share a factor, and eliminating `x` changes only the neighbours of `x`'s
/// neighbours. So the order is the same as rescoring every variable at every step, in
/// near-linear time on sparse networks.
pub fn order(scopes: &[Vec<usize>], cards: &[usize], keep: &[usize], seed: Option<u64>) -> Order {
    bounded(scopes, cards, keep, seed, u128::MAX)
}

/// As `order`, but stops as soon as the clique entries pass `bound` (`Order::cut_short`):
/// an elimination too large to run is known to be so without finishing its search.
pub fn bounded(scopes: &[Vec<usize>], cards: &[usize], keep: &[usize], seed: Option<u64>, bound: u128) -> Order {
    bounded_by(Heuristic::MinFill, scopes, cards, keep, seed, bound)
}

/// What an elimination step minimises first; the other is the tie-break, then the seed's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Heuristic {
    /// Weighted fill-in: the table sizes of the neighbour pairs that share no factor yet.
    MinFill,
    /// The size of the table the elimination makes (the greedy "min-weight" rule).
    MinSize,
    /// The variables as declared, first to last: a network written in a spatial or causal
    /// order often has a good elimination in it that greedy rules miss (on a 16 x 16 lattice
    /// written row by row, cliques of 2^17 entries where min-fill makes 2^26).
    Declared,
    /// Last declared first: children before parents in a network written causally.
    Reversed,
}

/// For each variable, the scopes (by index) it is in.
fn scopes_of_vars(scopes: &[Vec<usize>], n_vars: usize) -> Vec<BTreeSet<usize>> {
    let mut of_var: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n_vars];
    for (k, s) in scopes.iter().enumerate() {
        for &v in s {
            of_var[v].insert(k);
        }
    }
    of_var
}

/// The variables whose score an elimination that made `scope` may change: those in it and
/// those sharing a live factor with one of them.
fn neighbourhood(scope: &[usize], of_var: &[BTreeSet<usize>], slots: &[Option<Vec<usize>>]) -> BTreeSet<usize> {
    let mut affected = BTreeSet::new();
    for &u in scope {
        affected.insert(u);
        for &k in &of_var[u] {
            affected.extend(slots[k].iter().flatten().copied());
        }
    }
    affected
}

/// As `bounded`, by `heuristic`.
pub fn bounded_by(
    heuristic: Heuristic,
    scopes: &[Vec<usize>],
    cards: &[usize],
    keep: &[usize],
    seed: Option<u64>,
    bound: u128,
) -> Order {
    // The declared orders score by index alone, so rescoring never weighs the graph.
    let score_of = |graph: &Graph, v: usize| match heuristic {
        Heuristic::Declared => (v as u128, 0),
        Heuristic::Reversed => ((cards.len() - v) as u128, 0),
        Heuristic::MinFill | Heuristic::MinSize => {
            let (fill, made) = graph.weigh(v, cards);
            if heuristic == Heuristic::MinFill { (fill, made) } else { (made, fill) }
        }
    };
    let keep_set: BTreeSet<usize> = keep.iter().copied().collect();
    let mut slots: Vec<Option<Vec<usize>>> = scopes.iter().cloned().map(Some).collect();
    let mut of_var = scopes_of_vars(scopes, cards.len());
    let tie = |v: usize| seed.map_or(0, |s| mix(s, v));
    let mut graph = Graph::new(cards.len());
    for s in scopes {
        graph.join(s);
    }
    let mut todo: BTreeSet<usize> =
        (0..cards.len()).filter(|v| !of_var[*v].is_empty() && !keep_set.contains(v)).collect();
    let mut score: Vec<(u128, u128)> = vec![(0, 0); cards.len()];
    let mut queue: BTreeSet<(u128, u128, u64, usize)> = BTreeSet::new();
    for &v in &todo {
        score[v] = score_of(&graph, v);
        queue.insert((score[v].0, score[v].1, tie(v), v));
    }
    let mut steps = Vec::new();
    let (mut clique_entries, mut largest_clique) = (0u128, 0u128);
    while let Some((_, _, _, var)) = queue.pop_first() {
        todo.remove(&var);
        let inputs: Vec<usize> = of_var[var].iter().copied().collect();
        let with: Vec<Vec<usize>> = inputs.iter().filter_map(|&k| slots[k].take()).collect();
        for (s, &k) in with.iter().zip(&inputs) {
            for &v in s {
                of_var[v].remove(&k);
            }
        }
        let scope: BTreeSet<usize> = with.iter().flatten().copied().filter(|&v| v != var).collect();
        let scope: Vec<usize> = scope.into_iter().collect();
        graph.eliminate(var, &scope);
        let made = size(&scope, cards);
        let clique = made.saturating_mul(cards[var] as u128);
        clique_entries = clique_entries.saturating_add(clique);
        largest_clique = largest_clique.max(clique);
        let id = slots.len();
        for &v in &scope {
            of_var[v].insert(id);
        }
        slots.push(Some(scope.clone()));
        for w in neighbourhood(&scope, &of_var, &slots).into_iter().filter(|w| todo.contains(w)) {
            queue.remove(&(score[w].0, score[w].1, tie(w), w));
            score[w] = score_of(&graph, w);
            queue.insert((score[w].0, score[w].1, tie(w), w));
        }
        steps.push(Step { inputs, var: Some(var), scope });
        if clique_entries > bound {
            return Order { steps, n_initial: scopes.len(), clique_entries, largest_clique, cut_short: true };
        }
    }
    let inputs: Vec<usize> = (0..slots.len()).filter(|&k| slots[k].is_some()).collect();
    let made = size(keep, cards);
    clique_entries = clique_entries.saturating_add(made);
    largest_clique = largest_clique.max(made);
    steps.push(Step { inputs, var: None, scope: keep.to_vec() });
    Order { steps, n_initial: scopes.len(), clique_entries, largest_clique, cut_short: clique_entries > bound }
}

/// The deterministic order and `tries` seeded ones, each searched only while it can still
/// beat the best so far and stay within `bound`; the one with the least clique entries (the
/// first among equals, so the deterministic one unless a seed strictly beats it). When
/// every order passes `bound`, the result is cut short and its total a lower bound.
pub fn best(scopes: &[Vec<usize>], cards: &[usize], keep: &[usize], tries: u64, bound: u128) -> Order {
    improve(bounded(scopes, cards, keep, None, bound), scopes, cards, keep, tries, bound)
}

/// As `best`, from the deterministic order already searched (`first`).
pub fn improve(first: Order, scopes: &[Vec<usize>], cards: &[usize], keep: &[usize], tries: u64, bound: u128) -> Order {
    let mut best = first;
    let others = (1..=tries)
        .map(|s| (Heuristic::MinFill, Some(s)))
        .chain([Heuristic::MinSize, Heuristic::Declared, Heuristic::Reversed].map(|h| (h, None)));
    for (heuristic, seed) in others {
        let limit = if best.cut_short { bound } else { best.clique_entries.min(bound) };
        let o = bounded_by(heuristic, scopes, cards, keep, seed, limit);
        let better = match (o.cut_short, best.cut_short) {
            (false, true) => true,
            (false, false) => o.clique_entries < best.clique_entries,
            // Both too large: keep the smaller lower bound, the more honest estimate.
            (true, true) => o.clique_entries < best.clique_entries,
            (true, false) => false,
        };
        if better {
            best = o;
        }
    }
    best
}

/// The interaction graph: two variables are adjacent when they share a live factor. The
/// neighbour lists give a variable's neighbours in order; the bit matrix answers adjacency
/// in constant time, which the fill-in count asks for every pair of neighbours.
struct Graph {
    n: usize,
    nbrs: Vec<BTreeSet<usize>>,
    bits: Vec<u64>,
}

impl Graph {
    fn new(n: usize) -> Graph {
        Graph { n, nbrs: vec![BTreeSet::new(); n], bits: vec![0; (n * n).div_ceil(64)] }
    }

    fn adjacent(&self, a: usize, b: usize) -> bool {
        let k = a * self.n + b;
        self.bits[k / 64] >> (k % 64) & 1 == 1
    }

    fn link(&mut self, a: usize, b: usize, on: bool) {
        for k in [a * self.n + b, b * self.n + a] {
            if on {
                self.bits[k / 64] |= 1 << (k % 64);
            } else {
                self.bits[k / 64] &= !(1 << (k % 64));
            }
        }
        if on {
            self.nbrs[a].insert(b);
            self.nbrs[b].insert(a);
        } else {
            self.nbrs[a].remove(&b);
            self.nbrs[b].remove(&a);
        }
    }

    /// A factor over `scope` makes its variables pairwise adjacent.
    fn join(&mut self, scope: &[usize]) {
        for (i, &a) in scope.iter().enumerate() {
            for &b in &scope[i + 1..] {
                if a != b {
                    self.link(a, b, true);
                }
            }
        }
    }

    /// Eliminating `v` leaves its neighbours (`scope`) in one factor, and `v` in none.
    fn eliminate(&mut self, v: usize, scope: &[usize]) {
        let nb: Vec<usize> = self.nbrs[v].iter().copied().collect();
        for u in nb {
            self.link(v, u, false);
        }
        self.join(scope);
    }

    /// A variable's elimination score: weighted fill-in (the table sizes of the neighbour
    /// pairs not adjacent yet), then the size of the table its elimination makes.
    fn weigh(&self, v: usize, cards: &[usize]) -> (u128, u128) {
        let nb: Vec<usize> = self.nbrs[v].iter().copied().collect();
        let mut fill = 0u128;
        for (i, &a) in nb.iter().enumerate() {
            for &c in &nb[i + 1..] {
                if !self.adjacent(a, c) {
                    fill += (cards[a] * cards[c]) as u128;
                }
            }
        }
        (fill, size(&nb, cards))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain a - b - c - d: every step makes a table of at most two variables, and the
    /// steps consume every factor exactly once.
    #[test]
    fn a_chain_is_eliminated_with_small_tables_and_every_factor_used_once() {
        let scopes = vec![vec![0], vec![0, 1], vec![1, 2], vec![2, 3]];
        let cards = [2, 3, 2, 2];
        for seed in [None, Some(7)] {
            let o = order(&scopes, &cards, &[], seed);
            let mut used = vec![0; o.n_initial + o.steps.len()];
            for s in &o.steps {
                assert!(s.scope.len() <= 2, "{s:?}");
                s.inputs.iter().for_each(|&k| used[k] += 1);
            }
            assert!(used[..used.len() - 1].iter().all(|&n| n == 1), "{used:?}");
            assert_eq!(o.steps.last().unwrap().scope, Vec::<usize>::new());
        }
    }

    /// An n x n lattice written row by row (each variable's CPT over its upper and left
    /// neighbours, plus one indicator each): min-fill alone makes cliques far above the
    /// lattice's width, the declared order keeps them near 2^(n + 1), and `best` finds it.
    #[test]
    fn a_lattice_written_row_by_row_is_eliminated_near_its_width() {
        let n = 12;
        let mut scopes = Vec::new();
        for r in 0..n {
            for c in 0..n {
                let mut s: Vec<usize> =
                    [(r > 0).then(|| (r - 1) * n + c), (c > 0).then(|| r * n + c - 1)].into_iter().flatten().collect();
                s.push(r * n + c);
                scopes.push(s);
            }
        }
        scopes.extend((0..n * n).map(|v| vec![v]));
        let cards = vec![2; n * n];
        let greedy = bounded(&scopes, &cards, &[], None, u128::MAX);
        let declared = bounded_by(Heuristic::Declared, &scopes, &cards, &[], None, u128::MAX);
        let best = best(&scopes, &cards, &[], 4, u128::MAX);
        assert!(declared.largest_clique <= 1 << (n + 2), "{}", declared.largest_clique);
        assert!(
            greedy.largest_clique > declared.largest_clique,
            "{} {}",
            greedy.largest_clique,
            declared.largest_clique
        );
        assert!(best.clique_entries <= declared.clique_entries && best.clique_entries < greedy.clique_entries);
        assert!(!best.cut_short);
    }
}
