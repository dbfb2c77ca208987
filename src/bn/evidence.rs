//! What a query is given and why it may have no answer: the evidence on a variable (hard,
//! virtual, fixed-marginal) and the errors of exact inference, shared by the junction tree
//! ([`crate::bn::jtree`]) and variable elimination ([`crate::bn::elimination`]).

/// One piece of evidence on a variable.
#[derive(Clone, Debug, PartialEq)]
pub enum Evidence {
    /// The variable is in this state.
    Hard(usize),
    /// Likelihood λ(x) of an unseen observation (need not sum to 1).
    Virtual(Vec<f64>),
    /// The posterior of the variable must be this distribution (Jeffrey's rule).
    Marginal(Vec<f64>),
}

/// Why a query has no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InferenceError {
    #[error("the evidence has probability 0")]
    Impossible,
    #[error("fixed-marginal evidence on '{0}' is impossible together with the other evidence")]
    MarginalUnreachable(String),
    #[error("fixed-marginal evidence did not converge in {0} rounds")]
    NoConvergence(usize),
    #[error("evidence on '{var}': {message}")]
    BadEvidence { var: String, message: String },
    #[error(
        "exact inference on this network's junction tree needs {:.2} GiB (tables of \
         {entries:.3e} entries, largest clique {largest:.3e}, with their index maps), more \
         than the {:.2} GiB allowed",
        bytes / GIB,
        limit / GIB
    )]
    TreeTooLarge {
        entries: f64,
        largest: f64,
        bytes: f64,
        limit: f64,
    },
    #[error(
        "exact inference of this query needs elimination tables of {entries:.3e} entries \
         (largest {largest:.3e}), more than the {limit:.3e} allowed"
    )]
    TooLarge {
        entries: f64,
        largest: f64,
        limit: f64,
    },
}

/// Bytes in a GiB, for the sizes the errors report.
pub(crate) const GIB: f64 = (1u64 << 30) as f64;
