//! Disjoint sets over `0..n` (union-find), for the passes that group things
//! joined pairwise: bridges (spheres joined by mutual supports) and holes
//! (cospherical tetrahedra, overlapping holes).

/// Disjoint sets of the indices `0..n`, each with a root: the smallest index
/// of the set, so that a set's root does not depend on the order of the
/// unions that built it.
#[derive(Debug, Clone)]
pub(crate) struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    /// `n` singletons.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            parent: (0..n as u32).collect(),
        }
    }

    /// The root of `i`'s set (halving the path on the way).
    pub(crate) fn find(&mut self, mut i: u32) -> u32 {
        let parent = &mut self.parent;
        while parent[i as usize] != i {
            let g = parent[parent[i as usize] as usize];
            parent[i as usize] = g;
            i = g;
        }
        i
    }

    /// Joins the sets of `a` and `b`; the smaller root becomes the root.
    pub(crate) fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.parent[hi as usize] = lo;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_are_the_smallest_members_whatever_the_order() {
        for order in [[(4, 2), (2, 7), (5, 6)], [(5, 6), (7, 2), (2, 4)]] {
            let mut s = UnionFind::new(8);
            for (a, b) in order {
                s.union(a, b);
            }
            let roots: Vec<u32> = (0..8).map(|i| s.find(i)).collect();
            assert_eq!(roots, vec![0, 1, 2, 3, 2, 5, 5, 2], "{order:?}");
        }
    }
}
