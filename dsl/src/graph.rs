//! Check and experiment stages: cycles and dependency order of small directed graphs
//! (parameters reading parameters, experiment inputs reading inputs).
//!
//! `deps[i]` lists the nodes that node `i` reads.

/// The one depth-first search behind [`cycles`] and [`order`], from node 0 upwards, with its
/// own stack (no recursion): a chain of 60,000 parameters each read by the next is as deep as
/// the graph gets, and must not overflow the thread's stack. `back(path, j)` is called for an
/// edge into `j`, a node on the current `path` (a cycle); `finish(i)` when every node `i`
/// reads is done (post-order).
fn depth_first(
    deps: &[Vec<usize>],
    mut back: impl FnMut(&[usize], usize),
    mut finish: impl FnMut(usize),
) {
    let n = deps.len();
    let mut state = vec![0u8; n]; // 0 new, 1 on the path, 2 done
    let mut path: Vec<usize> = Vec::new();
    // The search's frames: a node and how many of its edges have been followed.
    let mut frames: Vec<(usize, usize)> = Vec::new();
    for root in 0..n {
        if state[root] != 0 {
            continue;
        }
        state[root] = 1;
        path.push(root);
        frames.push((root, 0));
        while let Some(frame) = frames.last_mut() {
            let (i, next) = *frame;
            match deps[i].get(next) {
                Some(&j) => {
                    frame.1 += 1;
                    if state[j] == 1 {
                        back(&path, j);
                    } else if state[j] == 0 {
                        state[j] = 1;
                        path.push(j);
                        frames.push((j, 0));
                    }
                }
                None => {
                    frames.pop();
                    path.pop();
                    state[i] = 2;
                    finish(i);
                }
            }
        }
    }
}

/// Every cycle found by a depth-first search from node 0 upwards, each once, starting at the
/// member the search met first.
pub(crate) fn cycles(deps: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let mut cycles = Vec::new();
    depth_first(
        deps,
        |path, j| {
            let from = path.iter().position(|&k| k == j).unwrap_or(0);
            cycles.push(path[from..].to_vec());
        },
        |_| {},
    );
    cycles
}

/// Every node once, each after the nodes it reads (on a cycle, in the order met).
pub(crate) fn order(deps: &[Vec<usize>]) -> Vec<usize> {
    let mut order = Vec::with_capacity(deps.len());
    depth_first(deps, |_, _| {}, |i| order.push(i));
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

    #[test]
    fn a_deep_chain_does_not_overflow_the_stack() {
        // 0 reads 1 reads 2 … reads n-1: the search goes n deep. Run on a small stack so
        // that any recursion per node would overflow it.
        let n = 200_000;
        let deps: Vec<Vec<usize>> = (0..n)
            .map(|i| if i + 1 < n { vec![i + 1] } else { vec![] })
            .collect();
        let (o, c) = std::thread::Builder::new()
            .stack_size(64 * 1024)
            .spawn(move || (order(&deps), cycles(&deps)))
            .expect("thread")
            .join()
            .expect("no overflow");
        assert_eq!(o, (0..n).rev().collect::<Vec<_>>());
        assert!(c.is_empty());
        // A cycle closing the chain is found once, whole.
        let mut deps: Vec<Vec<usize>> = (0..n).map(|i| vec![(i + 1) % n]).collect();
        deps[0].push(0);
        let c = std::thread::Builder::new()
            .stack_size(64 * 1024)
            .spawn(move || cycles(&deps))
            .expect("thread")
            .join()
            .expect("no overflow");
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].len(), n);
        assert_eq!(c[1], vec![0]);
    }
}
