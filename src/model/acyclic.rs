//! Arc cycles of a network given as parent lists: a validated network is a DAG, and both
//! lowering's well-formedness check and the BIF reader name the cycle they find.

/// A cycle as a vertex path whose last element is a parent of... the first repeated; None for a DAG.
pub fn find_cycle(parents: &[Vec<usize>]) -> Option<Vec<usize>> {
    // Iterative DFS over child -> parent edges; colour 1 = on the stack, 2 = done.
    let n = parents.len();
    let mut colour = vec![0u8; n];
    for root in 0..n {
        if colour[root] != 0 {
            continue;
        }
        let mut stack: Vec<(usize, usize)> = vec![(root, 0)];
        colour[root] = 1;
        while let Some(&mut (v, ref mut next)) = stack.last_mut() {
            if let Some(&p) = parents[v].get(*next) {
                *next += 1;
                match colour[p] {
                    0 => {
                        colour[p] = 1;
                        stack.push((p, 0));
                    }
                    1 => {
                        let from = stack.iter().position(|&(x, _)| x == p).unwrap_or(0);
                        // The stack runs child -> parent; print it parent -> child, the arc direction.
                        let mut cycle: Vec<usize> = stack[from..].iter().map(|&(x, _)| x).collect();
                        cycle.reverse();
                        cycle.push(cycle[0]);
                        return Some(cycle);
                    }
                    _ => {}
                }
            } else {
                colour[v] = 2;
                stack.pop();
            }
        }
    }
    None
}
