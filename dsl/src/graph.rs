//! Check and experiment stages: cycles and dependency order of small directed graphs
//! (parameters reading parameters, experiment inputs reading inputs).
//!
//! `deps[i]` lists the nodes that node `i` reads.

/// Every cycle found by a depth-first search from node 0 upwards, each once, starting at the
/// member the search met first.
pub(crate) fn cycles(deps: &[Vec<usize>]) -> Vec<Vec<usize>> {
    fn dfs(
        i: usize,
        deps: &[Vec<usize>],
        state: &mut [u8],
        stack: &mut Vec<usize>,
        cycles: &mut Vec<Vec<usize>>,
    ) {
        state[i] = 1;
        stack.push(i);
        for &j in &deps[i] {
            if state[j] == 1 {
                let from = stack.iter().position(|&k| k == j).unwrap_or(0);
                cycles.push(stack[from..].to_vec());
            } else if state[j] == 0 {
                dfs(j, deps, state, stack, cycles);
            }
        }
        stack.pop();
        state[i] = 2;
    }
    let n = deps.len();
    let mut state = vec![0u8; n]; // 0 new, 1 on stack, 2 done
    let mut stack = Vec::new();
    let mut cycles = Vec::new();
    for i in 0..n {
        if state[i] == 0 {
            dfs(i, deps, &mut state, &mut stack, &mut cycles);
        }
    }
    cycles
}

/// Every node once, each after the nodes it reads (on a cycle, in the order met).
pub(crate) fn order(deps: &[Vec<usize>]) -> Vec<usize> {
    fn visit(i: usize, deps: &[Vec<usize>], done: &mut [bool], order: &mut Vec<usize>) {
        if done[i] {
            return;
        }
        done[i] = true;
        for &j in &deps[i] {
            visit(j, deps, done, order);
        }
        order.push(i);
    }
    let mut done = vec![false; deps.len()];
    let mut order = Vec::with_capacity(deps.len());
    for i in 0..deps.len() {
        visit(i, deps, &mut done, &mut order);
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycles_and_order() {
        // 0 → 1 → 2 → 0, 3 → 3, 4 → 0
        let deps = vec![vec![1], vec![2], vec![0], vec![3], vec![0]];
        assert_eq!(cycles(&deps), vec![vec![0, 1, 2], vec![3]]);
        let acyclic = vec![vec![2], vec![], vec![1], vec![0, 1]];
        let o = order(&acyclic);
        assert_eq!(o, vec![1, 2, 0, 3]);
        assert!(cycles(&acyclic).is_empty());
    }
}
