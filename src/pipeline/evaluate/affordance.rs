//! Fig. 2: per object, p(task | O) and the likelihood of grasp directions per task, sampled
//! from the latent mixture reweighted by the network (eq. 9), decoded through the GP and
//! smoothed on a sphere of directions around the object.

use super::rows::row_evidence;
use crate::bn::evidence::Evidence;
use crate::dataset::Dataset;
use crate::pipeline::discrete::rows_of;
use crate::pipeline::model::{PipelineModel, QueryError};
use faer::Mat;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Concentration of the von Mises–Fisher kernel that smooths sampled directions on the sphere
/// (κ = 12: a kernel about 17° wide).
pub(super) const KAPPA: f64 = 12.0;

/// Fig. 2 for one object: p(task | O) and, per task, the likelihood of grasp directions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectAffordance {
    pub object: String,
    pub class: String,
    /// Sphere centre: the mean grasp position of the object's rows, in the position stream's
    /// units (the directions of the map are taken from it).
    pub centre: Vec<f64>,
    /// p(task | the object's O streams), per task.
    pub mass: Vec<f64>,
    /// Per task, per sphere direction: p(task | O) × the smoothed density of the decoded
    /// grasp positions' directions; summed over tasks and directions it is 1.
    pub heat: Vec<Vec<f64>>,
    /// Per pair of tasks, the total-variation distance between their direction densities
    /// (each normalised to 1): how much the maps differ in shape, whatever their mass.
    #[serde(default)]
    pub shape_tv: Vec<Vec<f64>>,
    /// Per task, the mean z of the directions under its density (tools stand on their
    /// handle: negative is towards the handle, positive towards the working part).
    #[serde(default)]
    pub mean_direction_z: Vec<f64>,
}

impl ObjectAffordance {
    /// The largest heat over the object's tasks and directions: dividing by it normalises the
    /// object's maps across tasks to [0, 1] (positive even for an all-zero map).
    pub fn heat_peak(&self) -> f64 {
        self.heat
            .iter()
            .flatten()
            .copied()
            .fold(0.0, f64::max)
            .max(1e-300)
    }
}

/// Fig. 2 data for every object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Affordance {
    pub position: String,
    pub tasks: Vec<String>,
    /// Unit directions (Fibonacci lattice), shared by every object.
    pub directions: Vec<[f64; 3]>,
    pub objects: Vec<ObjectAffordance>,
    /// Per object class, per task: mean of p(task | O) over the class's objects.
    pub by_class: BTreeMap<String, BTreeMap<String, f64>>,
}

/// `n` nearly uniform unit directions (a Fibonacci lattice).
pub fn sphere_directions(n: usize) -> Vec<[f64; 3]> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            [r * a.cos(), r * a.sin(), z]
        })
        .collect()
}

pub(super) fn affordance(
    model: &PipelineModel,
    data: &Dataset,
) -> Result<Option<Affordance>, QueryError> {
    let opts = &model.config.evaluate;
    let m = &data.manifest;
    let (Some(target), Ok(position), Some(row_objects)) = (
        model.target(),
        model.stream(&opts.position),
        &data.row_objects,
    ) else {
        return Ok(None);
    };
    if !model.is_continuous(position)
        || model.is_continuous(target)
        || m.streams[position].columns.len() != 3
    {
        return Ok(None);
    }
    let object_streams: Vec<usize> = (0..m.streams.len())
        .filter(|&s| m.streams[s].group == "O")
        .collect();
    // One representative row per object (its O streams are the object's, whatever the row).
    let mut first = vec![None; m.objects.len()];
    for (r, &o) in row_objects.iter().enumerate() {
        first[o].get_or_insert(r);
    }
    let present: Vec<usize> = (0..m.objects.len())
        .filter(|&o| first[o].is_some())
        .collect();
    let reps: Vec<usize> = present
        .iter()
        .map(|&o| first[o].expect("present"))
        .collect();
    let evidence = row_evidence(model, data, &reps, &object_streams)?.hard;
    let positions = rows_of(data, position, &(0..data.rows).collect::<Vec<_>>());
    let directions = sphere_directions(opts.sphere_points);
    let tasks = m.streams[target].states.clone();
    let objects: Vec<ObjectAffordance> = present
        .par_iter()
        .zip(&evidence)
        .map(|(&o, e)| {
            let mine: Vec<usize> = (0..data.rows).filter(|&r| row_objects[r] == o).collect();
            let centre: Vec<f64> = (0..3)
                .map(|j| mine.iter().map(|&r| positions[(r, j)]).sum::<f64>() / mine.len() as f64)
                .collect();
            let mass = model.posterior(e, target)?;
            let mut heat = Vec::with_capacity(tasks.len());
            let mut shapes = Vec::with_capacity(tasks.len());
            for (k, &pk) in mass.iter().enumerate() {
                let mut ek = e.clone();
                ek.push((target, Evidence::Hard(k)));
                let mu = model.posterior(&ek, position)?;
                let mut rng =
                    StdRng::seed_from_u64(model.config.seed ^ ((o as u64) << 8) ^ k as u64);
                let decoded = model.decode(position, &mu, opts.samples, &mut rng)?;
                let shape = direction_density(&decoded.mean, &centre, &directions);
                heat.push(shape.iter().map(|h| h * pk).collect());
                shapes.push(shape);
            }
            let shape_tv = shapes
                .iter()
                .map(|a| {
                    shapes
                        .iter()
                        .map(|b| 0.5 * a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>())
                        .collect()
                })
                .collect();
            let mean_direction_z = shapes
                .iter()
                .map(|h| h.iter().zip(&directions).map(|(w, d)| w * d[2]).sum())
                .collect();
            Ok(ObjectAffordance {
                object: m.objects[o].name.clone(),
                class: m.objects[o].class.clone(),
                centre,
                mass,
                heat,
                shape_tv,
                mean_direction_z,
            })
        })
        .collect::<Result<_, QueryError>>()?;
    let mut by_class: BTreeMap<String, (Vec<f64>, usize)> = BTreeMap::new();
    for a in &objects {
        let entry = by_class
            .entry(a.class.clone())
            .or_insert((vec![0.0; tasks.len()], 0));
        entry.0.iter_mut().zip(&a.mass).for_each(|(s, p)| *s += p);
        entry.1 += 1;
    }
    let by_class = by_class
        .into_iter()
        .map(|(c, (sum, n))| {
            (
                c,
                tasks
                    .iter()
                    .cloned()
                    .zip(sum.into_iter().map(|s| s / n as f64))
                    .collect(),
            )
        })
        .collect();
    Ok(Some(Affordance {
        position: opts.position.clone(),
        tasks,
        directions,
        objects,
        by_class,
    }))
}

/// Smoothed density of the directions of `points` (rows) seen from `centre`, on the lattice
/// `directions`, normalised to sum to 1.
pub(super) fn direction_density(
    points: &Mat<f64>,
    centre: &[f64],
    directions: &[[f64; 3]],
) -> Vec<f64> {
    let units: Vec<[f64; 3]> = (0..points.nrows())
        .filter_map(|i| {
            let v = [0, 1, 2].map(|j| points[(i, j)] - centre[j]);
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            (n > 0.0).then(|| v.map(|x| x / n))
        })
        .collect();
    let mut h: Vec<f64> = directions
        .iter()
        .map(|d| {
            units
                .iter()
                .map(|u| (KAPPA * (d[0] * u[0] + d[1] * u[1] + d[2] * u[2] - 1.0)).exp())
                .sum()
        })
        .collect();
    let total: f64 = h.iter().sum();
    if total > 0.0 {
        h.iter_mut().for_each(|x| *x /= total);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::selection::argmax;

    #[test]
    fn the_lattice_is_unit_and_balanced_and_the_density_peaks_where_the_points_are() {
        let d = sphere_directions(500);
        for v in &d {
            assert!(((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - 1.0).abs() < 1e-12);
        }
        let mean: Vec<f64> = (0..3)
            .map(|j| d.iter().map(|v| v[j]).sum::<f64>() / 500.0)
            .collect();
        assert!(mean.iter().all(|m| m.abs() < 0.01), "{mean:?}");
        // Points straight above the centre: the density peaks at the top direction.
        let pts = Mat::from_fn(10, 3, |i, j| if j == 2 { 1.0 + i as f64 } else { 0.0 });
        let h = direction_density(&pts, &[0.0, 0.0, 0.0], &d);
        assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let top = argmax(&h);
        assert!(d[top][2] > 0.99, "{:?}", d[top]);
    }
}
