//! Equivalence classes of DAGs and the structural Hamming distance between them.
//!
//! The CPDAG (completed partially directed acyclic graph) keeps the edges of a DAG that every
//! Markov-equivalent DAG shares in direction (compelled edges) and leaves the others undirected:
//! v-structures are oriented, then Meek's rules R1–R3 (Meek 1995) are applied to a fixed point.
//! The SHD (Tsamardinos et al. 2006, bnlearn's `shd`) counts the pairs of variables whose edge
//! status — none, one direction, the other, undirected — differs between two CPDAGs.

/// Edge status between an ordered pair (a, b) with a < b.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    None,
    /// a → b.
    Forward,
    /// b → a.
    Backward,
    Undirected,
}

/// A CPDAG as an n×n table: `dir[a][b]` means a → b is oriented; an undirected edge has both.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Cpdag {
    dir: Vec<Vec<bool>>,
}

impl Cpdag {
    /// The CPDAG of the DAG with these parent lists.
    pub fn of_dag(parents: &[Vec<usize>]) -> Self {
        let n = parents.len();
        let mut adj = vec![vec![false; n]; n];
        for (v, ps) in parents.iter().enumerate() {
            for &p in ps {
                adj[p][v] = true;
                adj[v][p] = true;
            }
        }
        // Start undirected, orient v-structures a → c ← b with a, b non-adjacent.
        let mut dir = adj.clone();
        for (c, ps) in parents.iter().enumerate() {
            for (i, &a) in ps.iter().enumerate() {
                for &b in &ps[i + 1..] {
                    if !adj[a][b] {
                        dir[c][a] = false;
                        dir[c][b] = false;
                    }
                }
            }
        }
        let directed = |d: &Vec<Vec<bool>>, a: usize, b: usize| d[a][b] && !d[b][a];
        let undirected = |d: &Vec<Vec<bool>>, a: usize, b: usize| d[a][b] && d[b][a];
        loop {
            let mut changed = false;
            for a in 0..n {
                for b in 0..n {
                    if a == b || !undirected(&dir, a, b) {
                        continue;
                    }
                    // R1: c → a — b, c and b non-adjacent ⇒ a → b.
                    let r1 = (0..n).any(|c| directed(&dir, c, a) && !adj[c][b] && c != b);
                    // R2: a → c → b and a — b ⇒ a → b.
                    let r2 = (0..n).any(|c| directed(&dir, a, c) && directed(&dir, c, b));
                    // R3: a — c → b, a — d → b, c and d non-adjacent ⇒ a → b.
                    let r3 = (0..n).any(|c| {
                        undirected(&dir, a, c)
                            && directed(&dir, c, b)
                            && (0..n).any(|d| {
                                d != c
                                    && undirected(&dir, a, d)
                                    && directed(&dir, d, b)
                                    && !adj[c][d]
                            })
                    });
                    if r1 || r2 || r3 {
                        dir[b][a] = false;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        Self { dir }
    }

    /// Status of the pair (a, b), a < b.
    pub fn mark(&self, a: usize, b: usize) -> Mark {
        match (self.dir[a][b], self.dir[b][a]) {
            (false, false) => Mark::None,
            (true, false) => Mark::Forward,
            (false, true) => Mark::Backward,
            (true, true) => Mark::Undirected,
        }
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.dir.len()
    }

    /// Whether there are no variables.
    pub fn is_empty(&self) -> bool {
        self.dir.is_empty()
    }
}

/// Structural Hamming distance between the CPDAGs of two DAGs over the same variables.
pub fn shd(a: &[Vec<usize>], b: &[Vec<usize>]) -> usize {
    let (ca, cb) = (Cpdag::of_dag(a), Cpdag::of_dag(b));
    let n = ca.len();
    (0..n)
        .flat_map(|i| ((i + 1)..n).map(move |j| (i, j)))
        .filter(|&(i, j)| ca.mark(i, j) != cb.mark(i, j))
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equivalent_dags_have_distance_zero_and_v_structures_count() {
        // a → b → c and a ← b ← c are equivalent (undirected chain).
        let chain = vec![vec![], vec![0], vec![1]];
        let rev = vec![vec![1], vec![2], vec![]];
        assert_eq!(shd(&chain, &rev), 0);
        // The collider a → b ← c is not.
        let collider = vec![vec![], vec![0, 2], vec![]];
        assert_eq!(shd(&chain, &collider), 2);
        let c = Cpdag::of_dag(&collider);
        assert_eq!(c.mark(0, 1), Mark::Forward);
        assert_eq!(c.mark(1, 2), Mark::Backward);
        // R1: a → b ← c, b — d becomes b → d.
        let r1 = vec![vec![], vec![0, 2], vec![], vec![1]];
        assert_eq!(Cpdag::of_dag(&r1).mark(1, 3), Mark::Forward);
        let empty = vec![vec![]; 4];
        assert_eq!(shd(&r1, &empty), 3);
    }
}
