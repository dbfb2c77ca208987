//! Serde adapter that stores a dense matrix as a list of rows, the layout of NumPy's
//! `tolist()`, so model files can be read and written from Python (GPy) as well. A NaN (a
//! missing cell) is written as `null`, which JSON has and NaN not.

use faer::Mat;
use serde::{Deserialize, Deserializer, Serialize, Serializer, de::Error};

/// Serialises `m` as `[[row 0], [row 1], …]`.
pub fn serialize<S: Serializer>(m: &Mat<f64>, s: S) -> Result<S::Ok, S::Error> {
    let rows: Vec<Vec<Option<f64>>> = (0..m.nrows())
        .map(|i| {
            m.row(i)
                .iter()
                .map(|v| (!v.is_nan()).then_some(*v))
                .collect()
        })
        .collect();
    rows.serialize(s)
}

/// Reads a list of equally long rows (`null`: NaN).
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Mat<f64>, D::Error> {
    let rows = Vec::<Vec<Option<f64>>>::deserialize(d)?;
    let rows: Vec<Vec<f64>> = rows
        .into_iter()
        .map(|r| r.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect())
        .collect();
    from_rows(&rows).map_err(D::Error::custom)
}

/// A matrix from rows, which must all have the same length.
pub fn from_rows(rows: &[Vec<f64>]) -> Result<Mat<f64>, String> {
    let ncols = rows.first().map_or(0, Vec::len);
    if let Some((i, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != ncols) {
        return Err(format!(
            "row {i} has {} values where row 0 has {ncols}",
            r.len()
        ));
    }
    Ok(Mat::from_fn(rows.len(), ncols, |i, j| rows[i][j]))
}
