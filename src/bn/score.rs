//! Decomposable structure scores of a DAG on discrete data, family by family, with the formulas
//! pgmpy 1.1.2 implements (Koller & Friedman 2009, §18.3):
//!
//! - log-likelihood LL = Σ_jk N_jk ln(N_jk / N_j);
//! - BIC = LL − ½ ln N · q (r − 1); AIC = LL − q (r − 1);
//! - BDeu (equivalent sample size α): Σ_j [lnΓ(α/q) − lnΓ(N_j + α/q)]
//!   + Σ_jk [lnΓ(N_jk + α/(qr)) − lnΓ(α/(qr))];
//! - K2: Σ_j [lnΓ(r) − lnΓ(N_j + r)] + Σ_jk lnΓ(N_jk + 1).
//!
//! q counts every parent configuration, observed or not. pgmpy's K2 adds q·lnΓ(r) but
//! subtracts lnΓ(N_j + r) only for observed configurations, so for each unobserved one it
//! carries an extra lnΓ(r): pgmpy's K2 = ours + u·lnΓ(r), u the number of unobserved parent
//! configurations (a known defect; ours is the definition, and the tests check that relation).
//! pgmpy's BDeu likewise drops the lnΓ(α/(qr)) terms of child states that never occur in the
//! data, q of them per such state; ours keeps them (the tests apply both corrections).
//! Counts may be weighted (expected counts from soft evidence).

use super::data::DiscreteData;
use super::tree::LeafScore;
use libm::lgamma;
use std::fmt;

/// A decomposable score.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Score {
    LogLikelihood,
    Bic,
    Aic,
    /// BDeu with the given equivalent sample size.
    Bdeu(f64),
    K2,
    /// BIC of the family's CPT as a decision tree over its parents' states (`bn::tree`): it
    /// pays for the leaves the data need, not for every parent configuration.
    BicTree,
    /// BDeu of the family's CPT as a decision tree (`bn::tree`), with the given equivalent
    /// sample size.
    BdeuTree(f64),
}

impl fmt::Display for Score {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Score::LogLikelihood => write!(f, "ll"),
            Score::Bic => write!(f, "bic"),
            Score::Aic => write!(f, "aic"),
            Score::Bdeu(e) => write!(f, "bdeu(ess={e})"),
            Score::K2 => write!(f, "k2"),
            Score::BicTree => write!(f, "bic-tree"),
            Score::BdeuTree(e) => write!(f, "bdeu-tree(ess={e})"),
        }
    }
}

impl Score {
    /// The score its [`Display`](fmt::Display) form names (`bic`, `bdeu(ess=10)`, …), as a
    /// model file records it.
    pub fn from_display(text: &str) -> Option<Score> {
        let ess = |rest: &str| {
            rest.strip_prefix("(ess=")?
                .strip_suffix(')')?
                .parse::<f64>()
                .ok()
                .filter(|e| e.is_finite() && *e > 0.0)
        };
        Some(match text {
            "ll" => Score::LogLikelihood,
            "bic" => Score::Bic,
            "aic" => Score::Aic,
            "k2" => Score::K2,
            "bic-tree" => Score::BicTree,
            t => match t.strip_prefix("bdeu-tree") {
                Some(rest) => Score::BdeuTree(ess(rest)?),
                None => Score::Bdeu(ess(t.strip_prefix("bdeu")?)?),
            },
        })
    }

    /// The score of one family from its q×r counts table (row = parent configuration, the
    /// first of the parents, whose numbers of states are `cards`, most significant).
    pub fn family_from_counts(
        &self,
        counts: &[f64],
        cards: &[usize],
        r: usize,
        n_total: f64,
    ) -> f64 {
        let q = counts.len() / r;
        let ll = || {
            let mut s = 0.0;
            for row in counts.chunks(r) {
                let nj: f64 = row.iter().sum();
                if nj > 0.0 {
                    let ln_nj = nj.ln();
                    for &c in row {
                        if c > 0.0 {
                            s += c * (c.ln() - ln_nj);
                        }
                    }
                }
            }
            s
        };
        let params = (q * (r - 1)) as f64;
        match *self {
            Score::LogLikelihood => ll(),
            Score::Bic => ll() - 0.5 * n_total.ln() * params,
            Score::Aic => ll() - params,
            Score::Bdeu(ess) => {
                let aj = ess / q as f64;
                let ajk = ess / (q * r) as f64;
                let (lg_aj, lg_ajk) = (lgamma(aj), lgamma(ajk));
                // An empty cell (or parent configuration) adds lnΓ(α) − lnΓ(α) = 0 exactly:
                // skipped, most of a large family's cells are empty (lnΓ was a fifth of a
                // retrain's structure searches).
                let mut s = 0.0;
                for row in counts.chunks(r) {
                    let nj: f64 = row.iter().sum();
                    if nj > 0.0 {
                        s += lg_aj - lgamma(nj + aj);
                        for &c in row.iter().filter(|&&c| c > 0.0) {
                            s += lgamma(c + ajk) - lg_ajk;
                        }
                    }
                }
                s
            }
            Score::BicTree | Score::BdeuTree(_) => {
                let leaf = self.leaf_score().expect("a tree score");
                let g = super::tree::grow(counts, cards, r, n_total, leaf);
                if g.uses_every_parent {
                    g.score
                } else {
                    f64::NEG_INFINITY
                }
            }
            Score::K2 => {
                let lg_r = lgamma(r as f64);
                let mut s = 0.0;
                for row in counts.chunks(r) {
                    let nj: f64 = row.iter().sum();
                    s += lg_r - lgamma(nj + r as f64);
                    for &c in row {
                        s += lgamma(c + 1.0);
                    }
                }
                s
            }
        }
    }

    /// How a tree score scores its leaves; `None` for the table scores.
    pub fn leaf_score(&self) -> Option<LeafScore> {
        match *self {
            Score::BicTree => Some(LeafScore::Bic),
            Score::BdeuTree(ess) => Some(LeafScore::Bdeu(ess)),
            _ => None,
        }
    }

    /// The score of `child` with `parents` on `data`.
    pub fn family(&self, data: &DiscreteData, child: usize, parents: &[usize]) -> f64 {
        let counts = data.family_counts(child, parents);
        let cards: Vec<usize> = parents.iter().map(|&p| data.vars[p].card()).collect();
        self.family_from_counts(
            &counts,
            &cards,
            data.vars[child].card(),
            data.total_weight(),
        )
    }

    /// The score of a whole DAG given as parent lists over the data's variables.
    pub fn dag(&self, data: &DiscreteData, parents: &[Vec<usize>]) -> f64 {
        parents
            .iter()
            .enumerate()
            .map(|(v, ps)| self.family(data, v, ps))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_score_reads_back_from_its_display() {
        for s in [
            Score::LogLikelihood,
            Score::Bic,
            Score::Aic,
            Score::Bdeu(0.5),
            Score::Bdeu(50.0),
            Score::K2,
            Score::BicTree,
            Score::BdeuTree(10.0),
        ] {
            assert_eq!(Score::from_display(&s.to_string()), Some(s));
        }
        for bad in [
            "",
            "bdeu",
            "bdeu(ess=0)",
            "bdeu(ess=x)",
            "bic-trees",
            "bdeu-tree(ess=1",
        ] {
            assert_eq!(Score::from_display(bad), None, "{bad}");
        }
    }

    #[test]
    fn hand_computed_family_scores() {
        // b | a with counts a=0: (3, 1), a=1: (0, 4); N = 8.
        let counts = [3.0, 1.0, 0.0, 4.0];
        let ll = 3.0 * (0.75f64).ln() + (0.25f64).ln();
        assert!(
            (Score::LogLikelihood.family_from_counts(&counts, &[2], 2, 8.0) - ll).abs() < 1e-12
        );
        let bic = ll - 0.5 * 8f64.ln() * 2.0;
        assert!((Score::Bic.family_from_counts(&counts, &[2], 2, 8.0) - bic).abs() < 1e-12);
        assert!((Score::Aic.family_from_counts(&counts, &[2], 2, 8.0) - (ll - 2.0)).abs() < 1e-12);
        // K2: Σ_j lnΓ(2) − lnΓ(N_j + 2) + Σ lnΓ(N_jk + 1) = −ln 5! + ln 3! − ln 5! + ln 4!.
        let k2 = -(120f64).ln() + 6f64.ln() - (120f64).ln() + 24f64.ln();
        assert!((Score::K2.family_from_counts(&counts, &[2], 2, 8.0) - k2).abs() < 1e-12);
        // BDeu with ess 4: α_j = 2, α_jk = 1 → lnΓ(2) − lnΓ(6) + lnΓ(4) + lnΓ(2) per row …
        let row =
            |a: f64, b: f64| lgamma(2.0) - lgamma(a + b + 2.0) + lgamma(a + 1.0) + lgamma(b + 1.0);
        let bdeu = row(3.0, 1.0) + row(0.0, 4.0);
        assert!((Score::Bdeu(4.0).family_from_counts(&counts, &[2], 2, 8.0) - bdeu).abs() < 1e-12);
    }
}
