//! Seeded ancestral sampling of a DBN: a mission the model itself would produce, slice by
//! slice, for long-run tests, benchmarks and `sortie trace`. The same seed gives the same
//! trajectory on every machine (`rand`'s `StdRng` is a portable ChaCha).

use crate::model::expand::{expand, parent_cards};
use crate::model::num::to_f64;
use crate::model::{Cpt, Network};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// One CPT ready for sampling: per parent configuration, the cumulative row, all rows in
/// one table (`width` entries each) so a draw reads one contiguous row.
struct Table {
    parents: Vec<(usize, u32)>,
    /// The parents in this slice and in the last, each with its stride in the row index
    /// (the mixed radix of `parent_cards`, last fastest): the index is a sum of products.
    now: Vec<(usize, usize)>,
    before: Vec<(usize, usize)>,
    width: usize,
    cumulative: Vec<f64>,
}

impl Table {
    fn new(net: &Network, cpt: &Cpt) -> Table {
        let ex = expand(net, cpt);
        let width = cpt.rows.first().map_or(1, |r| r.probs.len());
        let mut cumulative = Vec::with_capacity(ex.row_of.len() * width);
        for r in &ex.row_of {
            let row = &cpt.rows[r.expect("a validated CPT covers every configuration")];
            let mut acc = 0.0;
            cumulative.extend(row.probs.iter().map(|q| {
                acc += to_f64(q);
                acc
            }));
        }
        let cards = parent_cards(net, cpt);
        let mut strides = vec![1; cards.len()];
        for k in (0..cards.len().saturating_sub(1)).rev() {
            strides[k] = strides[k + 1] * cards[k + 1];
        }
        let in_slice = |lag0: bool| {
            cpt.parents.iter().zip(&strides).filter(|(p, _)| (p.lag == 0) == lag0).map(|(p, &s)| (p.var, s)).collect()
        };
        Table {
            parents: cpt.parents.iter().map(|p| (p.var, p.lag)).collect(),
            now: in_slice(true),
            before: in_slice(false),
            width,
            cumulative,
        }
    }

    fn draw(&self, now: &[usize], before: &[usize], rng: &mut StdRng) -> usize {
        let config: usize = self.now.iter().map(|&(v, s)| now[v] * s).sum::<usize>()
            + self.before.iter().map(|&(v, s)| before[v] * s).sum::<usize>();
        let row = &self.cumulative[config * self.width..(config + 1) * self.width];
        // Scale by the row's own sum: 1 up to f64 rounding (tolerated rows are renormalised).
        let u = rng.random::<f64>() * row.last().copied().unwrap_or(1.0);
        row.iter().position(|&c| u < c).unwrap_or(row.len() - 1)
    }
}

/// Samples slices of a DBN.
pub struct Sampler {
    initial: Vec<Table>,
    transition: Vec<Table>,
    order_initial: Vec<usize>,
    order_transition: Vec<usize>,
    now: Vec<usize>,
    before: Vec<usize>,
    t: u64,
    rng: StdRng,
}

/// Variables in an order where in-slice parents come first.
fn topological(tables: &[Table]) -> Vec<usize> {
    let n = tables.len();
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let before = order.len();
        for v in 0..n {
            if !done[v] && tables[v].parents.iter().all(|&(p, lag)| lag > 0 || done[p]) {
                done[v] = true;
                order.push(v);
            }
        }
        assert!(order.len() > before, "a validated network is acyclic within a slice");
    }
    order
}

impl Sampler {
    /// A sampler for `net` (validated, so acyclic and covered) with `seed`.
    pub fn new(net: &Network, seed: u64) -> Sampler {
        let n = net.vars.len();
        let initial: Vec<Table> = (0..n).map(|v| Table::new(net, net.cpt_at_start(v).expect("CPT"))).collect();
        let transition: Vec<Table> = (0..n).map(|v| Table::new(net, net.cpt[v].as_ref().expect("CPT"))).collect();
        Sampler {
            order_initial: topological(&initial),
            order_transition: topological(&transition),
            initial,
            transition,
            now: vec![0; n],
            before: vec![0; n],
            t: 0,
            rng: StdRng::seed_from_u64(seed),
        }
    }

    /// Starts a new mission from slice 0 with `seed`: the same draws as `Sampler::new(net,
    /// seed)`, without preparing the tables again.
    pub fn restart(&mut self, seed: u64) {
        self.now.iter_mut().for_each(|x| *x = 0);
        self.before.iter_mut().for_each(|x| *x = 0);
        self.t = 0;
        self.rng = StdRng::seed_from_u64(seed);
    }

    /// Samples the next slice; returns every variable's state.
    pub fn next_slice(&mut self) -> &[usize] {
        std::mem::swap(&mut self.now, &mut self.before);
        let (tables, order) =
            if self.t == 0 { (&self.initial, &self.order_initial) } else { (&self.transition, &self.order_transition) };
        for &v in order {
            let s = tables[v].draw(&self.now, &self.before, &mut self.rng);
            self.now[v] = s;
        }
        self.t += 1;
        &self.now
    }

    /// Every variable's state in the last sampled slice (the hidden truth beside the evidence).
    pub fn state(&self) -> &[usize] {
        &self.now
    }

    /// Samples the next slice and writes the evidence for `observed` (each cell left
    /// unobserved with probability `p_missing`).
    pub fn next_evidence(&mut self, observed: &[usize], p_missing: f64, evidence: &mut [Option<u16>]) {
        self.next_slice();
        evidence.iter_mut().for_each(|e| *e = None);
        for &v in observed {
            let missing = p_missing > 0.0 && self.rng.random::<f64>() < p_missing;
            evidence[v] = (!missing).then_some(self.now[v] as u16);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A restarted sampler draws what a new one with the same seed draws.
    #[test]
    fn a_restart_is_a_fresh_sampler() {
        let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap();
        let model = crate::pipeline::load_model(&src).unwrap().0;
        let mut reused = Sampler::new(&model.dbn, 1);
        for _ in 0..7 {
            reused.next_slice();
        }
        reused.restart(42);
        let mut fresh = Sampler::new(&model.dbn, 42);
        for _ in 0..50 {
            assert_eq!(reused.next_slice().to_vec(), fresh.next_slice().to_vec());
        }
    }
}
