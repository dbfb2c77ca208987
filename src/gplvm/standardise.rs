//! The per-column standardisation of a stream's values before its GP-LVM is fitted (as
//! scikit-learn's `StandardScaler`, over the observed cells), kept with the model so that new
//! rows are mapped the same way.

use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

/// Per-column shift and scale applied before fitting: y_model = (y − mean) / sd.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Standardisation {
    pub mean: Vec<f64>,
    pub sd: Vec<f64>,
}

impl Standardisation {
    /// Each column's mean and population standard deviation over its observed cells (NaN:
    /// missing), as scikit-learn's scaler.
    pub fn of(values: MatRef<'_, f64>) -> Self {
        let (mut mean, mut sd) = (Vec::new(), Vec::new());
        for j in 0..values.ncols() {
            let seen = || values.col(j).iter().copied().filter(|v| !v.is_nan());
            let n = seen().count().max(1) as f64;
            let m = seen().sum::<f64>() / n;
            let v = seen().map(|x| (x - m).powi(2)).sum::<f64>() / n;
            mean.push(m);
            sd.push(v.sqrt());
        }
        Self { mean, sd }
    }

    /// (values − mean) / sd, column by column (a missing cell stays missing).
    pub fn apply(&self, values: MatRef<'_, f64>) -> Mat<f64> {
        Mat::from_fn(values.nrows(), values.ncols(), |i, j| {
            (values[(i, j)] - self.mean[j]) / self.sd[j]
        })
    }
}
