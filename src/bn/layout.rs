//! The layout of a flat table over discrete variables, shared by the junction tree and variable
//! elimination: the last variable varies fastest, and walking a table's entries in order while
//! following another table's index is an odometer over the first table's variables.

/// Strides of a table over `cards`, the last variable fastest.
pub(crate) fn strides(cards: &[usize]) -> Vec<usize> {
    let mut s = vec![1; cards.len()];
    for i in (0..cards.len().saturating_sub(1)).rev() {
        s[i] = s[i + 1] * cards[i + 1];
    }
    s
}

/// For each entry of a table over `cards`, in order, `base + Σ_d idx_d · steps[d]`: the index of
/// the matching entry of another table, in which variable d has stride `steps[d]` (0 when that
/// table does not hold it).
pub(crate) struct Offsets<'a> {
    cards: &'a [usize],
    steps: Vec<usize>,
    idx: Vec<usize>,
    pos: usize,
    left: usize,
}

impl<'a> Offsets<'a> {
    pub(crate) fn new(cards: &'a [usize], steps: Vec<usize>, base: usize) -> Self {
        debug_assert_eq!(cards.len(), steps.len());
        Self {
            cards,
            idx: vec![0; cards.len()],
            steps,
            pos: base,
            left: cards.iter().product(),
        }
    }
}

impl Iterator for Offsets<'_> {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        if self.left == 0 {
            return None;
        }
        self.left -= 1;
        let out = self.pos;
        for d in (0..self.cards.len()).rev() {
            self.idx[d] += 1;
            self.pos += self.steps[d];
            if self.idx[d] < self.cards[d] {
                break;
            }
            self.pos -= self.steps[d] * self.cards[d];
            self.idx[d] = 0;
        }
        Some(out)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left, Some(self.left))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_walk_a_transposed_and_sliced_table() {
        // A 2 × 3 table read in the order of its transpose (3 × 2): strides (1, 3).
        let t: Vec<usize> = Offsets::new(&[3, 2], vec![1, 3], 0).collect();
        assert_eq!(t, vec![0, 3, 1, 4, 2, 5]);
        // Row 1 of a 2 × 3 table: the first variable fixed (base 3), the second walked.
        let r: Vec<usize> = Offsets::new(&[3], vec![1], 3).collect();
        assert_eq!(r, vec![3, 4, 5]);
        assert_eq!(strides(&[2, 3, 4]), vec![12, 4, 1]);
        assert_eq!(Offsets::new(&[], vec![], 7).collect::<Vec<_>>(), vec![7]);
    }
}
