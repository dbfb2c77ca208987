//! The paper's results from a trained pipeline: task classification (Table I) with a direct
//! classifier beside it, grasp-position likelihoods on a sphere per object and task (Fig. 2),
//! inducing-point separation with and without the prior (Fig. 1), and the learned structure.

use super::model::{PipelineModel, QueryError, SeparationStats};
use super::train::rows_of;
use crate::bn::cpdag::shd;
use crate::dataset::{Dataset, StreamKind, StreamValues};
use crate::jtree::Evidence;
use faer::Mat;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Concentration of the von Mises–Fisher kernel that smooths sampled directions on the sphere
/// (κ = 12: a kernel about 17° wide).
const KAPPA: f64 = 12.0;

/// A confusion matrix: rows the true class, columns the predicted one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Confusion {
    pub counts: Vec<Vec<usize>>,
    pub accuracy_per_class: Vec<f64>,
    pub accuracy: f64,
}

impl Confusion {
    fn of(truth: &[usize], predicted: &[usize], classes: usize) -> Self {
        let mut counts = vec![vec![0; classes]; classes];
        for (&t, &p) in truth.iter().zip(predicted) {
            counts[t][p] += 1;
        }
        let accuracy_per_class = counts
            .iter()
            .enumerate()
            .map(|(i, row)| row[i] as f64 / row.iter().sum::<usize>().max(1) as f64)
            .collect();
        let right = (0..classes).map(|i| counts[i][i]).sum::<usize>();
        Confusion {
            counts,
            accuracy_per_class,
            accuracy: right as f64 / truth.len().max(1) as f64,
        }
    }
}

/// Table I: classification of the target from the evidence streams on the test split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Classification {
    pub target: String,
    pub classes: Vec<String>,
    pub evidence: Vec<String>,
    pub test_rows: usize,
    pub network: Confusion,
    pub baseline: Confusion,
    pub baseline_name: String,
}

/// Fig. 2 for one object: p(task | O) and, per task, the likelihood of grasp directions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectAffordance {
    pub object: String,
    pub class: String,
    /// Sphere centre: the mean grasp position of the object's rows.
    pub centre: Vec<f64>,
    /// p(task | the object's O streams), per task.
    pub mass: Vec<f64>,
    /// Per task, per sphere direction: p(task | O) × the smoothed density of the decoded
    /// grasp positions' directions; summed over tasks and directions it is 1.
    pub heat: Vec<Vec<f64>>,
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

/// Fig. 1's numbers for one stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StreamSummary {
    pub name: String,
    pub group: String,
    pub with_prior: SeparationStats,
    pub without_prior: Option<SeparationStats>,
    pub auto_m: Option<super::model::AutoMCurve>,
}

/// The learned structure, and its distance to the true one when the data has it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Structure {
    pub edges: Vec<(String, String)>,
    pub true_edges: Vec<(String, String)>,
    /// Structural Hamming distance between the CPDAGs.
    pub shd: Option<usize>,
    pub search: String,
}

/// Everything evaluated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub classification: Option<Classification>,
    pub affordance: Option<Affordance>,
    pub streams: Vec<StreamSummary>,
    pub structure: Structure,
}

/// Evaluates a trained model on its dataset.
pub fn evaluate(model: &PipelineModel, data: &Dataset) -> Result<Evaluation, QueryError> {
    Ok(Evaluation {
        classification: classify(model, data)?,
        affordance: affordance(model, data)?,
        streams: streams(model),
        structure: structure(model, data),
    })
}

/// Hard evidence of the given streams for the given rows (continuous streams through their
/// GP-LVM's q(x*)).
pub fn row_evidence(
    model: &PipelineModel,
    data: &Dataset,
    rows: &[usize],
    streams: &[usize],
) -> Result<Vec<Vec<(usize, Evidence)>>, QueryError> {
    let mut per_row: Vec<Vec<(usize, Evidence)>> = vec![Vec::new(); rows.len()];
    for &s in streams {
        let states: Vec<usize> = match &data.values[s] {
            StreamValues::Discrete(v) => rows.iter().map(|&r| v[r] as usize).collect(),
            StreamValues::Continuous(_) => model.assign(s, rows_of(data, s, rows).as_ref())?.hard,
        };
        for (e, k) in per_row.iter_mut().zip(states) {
            e.push((s, Evidence::Hard(k)));
        }
    }
    Ok(per_row)
}

fn classify(model: &PipelineModel, data: &Dataset) -> Result<Option<Classification>, QueryError> {
    let opts = &model.config.evaluate;
    let Ok(target) = model.stream(&opts.target) else {
        return Ok(None);
    };
    let specs = &data.manifest.streams;
    let test = &data.manifest.split.test;
    if specs[target].kind != StreamKind::Discrete || test.is_empty() {
        return Ok(None);
    }
    let evidence: Vec<usize> = (0..specs.len())
        .filter(|&s| s != target && opts.evidence_groups.contains(&specs[s].group))
        .collect();
    let StreamValues::Discrete(labels) = &data.values[target] else {
        unreachable!()
    };
    let truth: Vec<usize> = test.iter().map(|&r| labels[r] as usize).collect();
    let rows_evidence = row_evidence(model, data, test, &evidence)?;
    let predicted: Vec<usize> = rows_evidence
        .par_iter()
        .map(|e| model.posterior(e, target).map(|p| argmax(&p)))
        .collect::<Result<_, _>>()?;
    let classes = specs[target].states.clone();
    let baseline = nearest_neighbours(data, &evidence, target, opts.neighbours);
    Ok(Some(Classification {
        target: opts.target.clone(),
        evidence: evidence.iter().map(|&s| specs[s].name.clone()).collect(),
        test_rows: test.len(),
        network: Confusion::of(&truth, &predicted, classes.len()),
        baseline: Confusion::of(&truth, &baseline, classes.len()),
        baseline_name: format!(
            "{}-nearest-neighbour vote on the raw evidence streams (continuous columns standardised on the training split, discrete streams one-hot)",
            opts.neighbours
        ),
        classes,
    }))
}

fn argmax(p: &[f64]) -> usize {
    p.iter()
        .enumerate()
        .fold(
            (0, f64::NEG_INFINITY),
            |b, (i, &v)| if v > b.1 { (i, v) } else { b },
        )
        .0
}

/// The baseline: k-NN on the raw features of the evidence streams.
fn nearest_neighbours(data: &Dataset, evidence: &[usize], target: usize, k: usize) -> Vec<usize> {
    let train = data.train_rows();
    let test = &data.manifest.split.test;
    let features = |rows: &[usize]| -> Vec<Vec<f64>> {
        let mut out = vec![Vec::new(); rows.len()];
        for &s in evidence {
            match &data.values[s] {
                StreamValues::Continuous(_) => {
                    let all = rows_of(data, s, &train);
                    let x = rows_of(data, s, rows);
                    for j in 0..x.ncols() {
                        let n = all.nrows() as f64;
                        let mean = (0..all.nrows()).map(|i| all[(i, j)]).sum::<f64>() / n;
                        let sd = ((0..all.nrows())
                            .map(|i| (all[(i, j)] - mean).powi(2))
                            .sum::<f64>()
                            / n)
                            .sqrt();
                        let sd = if sd > 0.0 { sd } else { 1.0 };
                        for (i, f) in out.iter_mut().enumerate() {
                            f.push((x[(i, j)] - mean) / sd);
                        }
                    }
                }
                StreamValues::Discrete(v) => {
                    let card = data.manifest.streams[s].states.len();
                    for (f, &r) in out.iter_mut().zip(rows) {
                        f.extend((0..card).map(|c| if v[r] as usize == c { 1.0 } else { 0.0 }));
                    }
                }
            }
        }
        out
    };
    let (ftrain, ftest) = (features(&train), features(test));
    let StreamValues::Discrete(labels) = &data.values[target] else {
        unreachable!()
    };
    let classes = data.manifest.streams[target].states.len();
    ftest
        .par_iter()
        .map(|x| {
            let mut d: Vec<(f64, usize)> = ftrain
                .iter()
                .zip(&train)
                .map(|(f, &r)| {
                    (
                        f.iter().zip(x).map(|(a, b)| (a - b) * (a - b)).sum(),
                        labels[r] as usize,
                    )
                })
                .collect();
            let k = k.min(d.len());
            d.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
            d[..k].sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut votes = vec![0usize; classes];
            d[..k].iter().for_each(|&(_, c)| votes[c] += 1);
            let top = *votes.iter().max().expect("a class");
            // Ties go to the nearest neighbour among the tied classes.
            d[..k]
                .iter()
                .find(|&&(_, c)| votes[c] == top)
                .expect("a neighbour")
                .1
        })
        .collect()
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

fn affordance(model: &PipelineModel, data: &Dataset) -> Result<Option<Affordance>, QueryError> {
    let opts = &model.config.evaluate;
    let m = &data.manifest;
    let (Ok(target), Ok(position), Some(row_objects)) = (
        model.stream(&opts.target),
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
    let evidence = row_evidence(model, data, &reps, &object_streams)?;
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
            for (k, &pk) in mass.iter().enumerate() {
                let mut ek = e.clone();
                ek.push((target, Evidence::Hard(k)));
                let mu = model.posterior(&ek, position)?;
                let mut rng =
                    StdRng::seed_from_u64(model.config.seed ^ ((o as u64) << 8) ^ k as u64);
                let decoded = model.decode(position, &mu, opts.samples, &mut rng)?;
                heat.push(
                    direction_density(&decoded.mean, &centre, &directions)
                        .into_iter()
                        .map(|h| h * pk)
                        .collect(),
                );
            }
            Ok(ObjectAffordance {
                object: m.objects[o].name.clone(),
                class: m.objects[o].class.clone(),
                centre,
                mass,
                heat,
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
fn direction_density(points: &Mat<f64>, centre: &[f64], directions: &[[f64; 3]]) -> Vec<f64> {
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

fn streams(model: &PipelineModel) -> Vec<StreamSummary> {
    model
        .streams
        .iter()
        .zip(&model.models)
        .filter_map(|(s, m)| {
            m.as_ref().map(|m| StreamSummary {
                name: s.name.clone(),
                group: s.group.clone(),
                with_prior: m.with_prior.clone(),
                without_prior: m.without_prior.clone(),
                auto_m: m.auto_m.clone(),
            })
        })
        .collect()
}

fn structure(model: &PipelineModel, data: &Dataset) -> Structure {
    let names: Vec<&str> = model.streams.iter().map(|s| s.name.as_str()).collect();
    let edges = model
        .network
        .edges()
        .into_iter()
        .map(|(p, c)| (names[p].to_string(), names[c].to_string()))
        .collect();
    let true_edges = data.manifest.structure.clone();
    let shd = (!true_edges.is_empty()).then(|| {
        let mut truth = vec![Vec::new(); names.len()];
        for (p, c) in &true_edges {
            let (p, c) = (
                names.iter().position(|n| n == p),
                names.iter().position(|n| n == c),
            );
            if let (Some(p), Some(c)) = (p, c) {
                truth[c].push(p);
            }
        }
        truth.iter_mut().for_each(|ps| ps.sort_unstable());
        shd(&model.network.parents, &truth)
    });
    Structure {
        edges,
        true_edges,
        shd,
        search: model.search.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn confusion_counts_rows_as_truth() {
        let c = Confusion::of(&[0, 0, 1, 1, 1], &[0, 1, 1, 1, 0], 2);
        assert_eq!(c.counts, vec![vec![1, 1], vec![1, 2]]);
        assert_eq!(c.accuracy_per_class, vec![0.5, 2.0 / 3.0]);
        assert!((c.accuracy - 0.6).abs() < 1e-12);
    }
}
