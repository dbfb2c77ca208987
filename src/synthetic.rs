//! A multi-stream world whose truth is known at every level: the benchmark and test bed for
//! how well the method recovers what is there (`latentbn streams generate`).
//!
//! A random DAG over S discrete variables (variable v's parents drawn among 0..v, at most
//! `max_parents`), each variable with its own number of states and Dirichlet(α) CPT rows, is
//! forward-sampled N times. Each variable is observed as one stream:
//!
//! - a *discrete* stream: the state itself;
//! - a *continuous* stream of D dimensions: the state is a cluster in a latent space of Q ≤ D
//!   dimensions — centres at least `separation` cluster standard deviations apart, each row a
//!   draw from N(c_s, I) — pushed through a random smooth map y = A z + a sin(Ω z + φ) (A with
//!   N(0, 1/Q) entries; Ω with N(0, (π/E)²) entries, E the layout's extent, so about one bend
//!   across it; a = w E/2, w the warp) and observed with Gaussian noise of `noise` times each
//!   column's standard deviation.
//!
//! The dataset directory is the ordinary one (`streams.json` + CSV, `latentbn run --data` reads
//! it unchanged) plus the truth: `structure` in the manifest, every row's true state of every
//! stream in `truth.csv` and the true network over the true states in `truth.bif`.

use crate::bn::{Network, Variable};
use crate::dataset::{
    Dataset, FORMAT, Manifest, Split, StreamKind, StreamSpec, StreamValues, Truth, TruthFiles,
    VERSION,
};
use rand::rngs::StdRng;
use rand::seq::{IndexedRandom, SliceRandom};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Gamma, StandardNormal};

/// What to generate. Ranges are inclusive.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntheticConfig {
    /// Number of streams (variables) S.
    pub streams: usize,
    /// Number of rows N.
    pub rows: usize,
    pub seed: u64,
    /// Largest in-degree of the DAG.
    pub max_parents: usize,
    /// Range of each variable's number of states.
    pub states: (usize, usize),
    /// Range of a continuous stream's dimension D.
    pub dims: (usize, usize),
    /// Range of a continuous stream's latent dimension Q (at most its D).
    pub latent: (usize, usize),
    /// Share of the streams observed as discrete.
    pub discrete_fraction: f64,
    /// Least distance between two cluster centres, in cluster standard deviations.
    pub separation: f64,
    /// Amplitude of the map's nonlinear part, relative to its linear part.
    pub warp: f64,
    /// Observation noise, as a fraction of each column's standard deviation.
    pub noise: f64,
    /// Dirichlet concentration α of every CPT row (small: strong dependencies).
    pub concentration: f64,
    /// Share of the rows held out as the test split.
    pub test_fraction: f64,
}

impl Default for SyntheticConfig {
    fn default() -> Self {
        SyntheticConfig {
            streams: 10,
            rows: 5000,
            seed: 1,
            max_parents: 3,
            states: (2, 8),
            dims: (2, 10),
            latent: (1, 3),
            discrete_fraction: 0.25,
            separation: 6.0,
            warp: 0.5,
            noise: 0.05,
            concentration: 1.0,
            test_fraction: 0.3,
        }
    }
}

impl SyntheticConfig {
    /// The first out-of-range setting, as a one-line message naming it.
    pub fn validate(&self) -> Result<(), String> {
        let range = |name: &str, (lo, hi): (usize, usize), min: usize, max: usize| {
            if lo < min || hi > max || lo > hi {
                Err(format!(
                    "--{name} {lo}-{hi} is not a range within {min}-{max}"
                ))
            } else {
                Ok(())
            }
        };
        if !(1..=1000).contains(&self.streams) {
            return Err(format!("--streams {} is not in 1..=1000", self.streams));
        }
        if self.rows < 10 {
            return Err(format!("--rows {} is fewer than 10", self.rows));
        }
        range("states", self.states, 2, 64)?;
        range("dims", self.dims, 1, 1000)?;
        range("latent", self.latent, 1, 10)?;
        let unit = |name: &str, x: f64, hi_open: bool| {
            if x.is_finite() && x >= 0.0 && (if hi_open { x < 1.0 } else { x <= 1.0 }) {
                Ok(())
            } else {
                Err(format!(
                    "--{name} {x} is not in [0, 1{}",
                    if hi_open { ")" } else { "]" }
                ))
            }
        };
        unit("discrete-fraction", self.discrete_fraction, false)?;
        unit("test-fraction", self.test_fraction, true)?;
        let positive = |name: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(format!("--{name} {x} must be a positive number"))
            }
        };
        positive("separation", self.separation)?;
        positive("concentration", self.concentration)?;
        for (name, x) in [("warp", self.warp), ("noise", self.noise)] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(format!("--{name} {x} must be a number ≥ 0"));
            }
        }
        Ok(())
    }
}

/// One continuous stream's hidden geometry.
struct Emission {
    /// Cluster centres, one row of Q per state.
    centres: Vec<Vec<f64>>,
    /// D × Q, row-major: the linear part.
    linear: Vec<f64>,
    /// D × Q, row-major: the frequencies of the nonlinear part.
    freq: Vec<f64>,
    phase: Vec<f64>,
    /// Amplitude of the nonlinear part.
    amplitude: f64,
    dims: usize,
}

impl Emission {
    fn draw(
        rng: &mut StdRng,
        states: usize,
        latent: usize,
        dims: usize,
        c: &SyntheticConfig,
    ) -> Self {
        let centres = centres(rng, states, latent, c.separation);
        // The layout's extent sets the nonlinear part's wavelength: about one bend across it.
        let extent = centres
            .iter()
            .flat_map(|a| centres.iter().map(move |b| dist(a, b)))
            .fold(c.separation, f64::max);
        let gauss = |rng: &mut StdRng, sd: f64| sd * rng.sample::<f64, _>(StandardNormal);
        let linear: Vec<f64> = (0..dims * latent)
            .map(|_| gauss(rng, (1.0 / latent as f64).sqrt()))
            .collect();
        let freq: Vec<f64> = (0..dims * latent)
            .map(|_| gauss(rng, std::f64::consts::PI / extent))
            .collect();
        let phase = (0..dims)
            .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
            .collect();
        let amplitude = c.warp * extent / 2.0;
        Emission {
            centres,
            linear,
            freq,
            phase,
            amplitude,
            dims,
        }
    }

    /// The noise-free observation of latent point `z`.
    fn map(&self, z: &[f64], out: &mut Vec<f64>) {
        let q = z.len();
        for d in 0..self.dims {
            let row = d * q..(d + 1) * q;
            let lin: f64 = self.linear[row.clone()]
                .iter()
                .zip(z)
                .map(|(a, x)| a * x)
                .sum();
            let arg: f64 = self.freq[row].iter().zip(z).map(|(w, x)| w * x).sum();
            out.push(lin + self.amplitude * (arg + self.phase[d]).sin());
        }
    }
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// `k` points in `q` dimensions, each pair at least `sep` apart: uniform in a cube just large
/// enough, by rejection (the cube grows when a point does not fit).
fn centres(rng: &mut StdRng, k: usize, q: usize, sep: f64) -> Vec<Vec<f64>> {
    let mut side = sep * (k as f64).powf(1.0 / q as f64) * 1.5;
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(k);
    let mut misses = 0;
    while out.len() < k {
        let p: Vec<f64> = (0..q).map(|_| rng.random_range(0.0..side)).collect();
        if out.iter().all(|c| dist(c, &p) >= sep) {
            out.push(p);
        } else {
            misses += 1;
            if misses == 200 {
                side *= 1.1;
                misses = 0;
            }
        }
    }
    out
}

/// A Dirichlet(α, …, α) draw of length `k`.
fn dirichlet(rng: &mut StdRng, k: usize, alpha: f64) -> Vec<f64> {
    let gamma = Gamma::new(alpha, 1.0).expect("α > 0");
    loop {
        let g: Vec<f64> = (0..k).map(|_| gamma.sample(rng)).collect();
        let total: f64 = g.iter().sum();
        // α ≪ 1 can underflow every draw to 0; draw again.
        if total > 0.0 {
            return g.into_iter().map(|x| x / total).collect();
        }
    }
}

/// The state names of a variable with `k` states.
fn state_names(k: usize) -> Vec<String> {
    (0..k).map(|s| format!("x{s}")).collect()
}

/// The true network: a random DAG (parents of v among 0..v) with Dirichlet CPTs.
pub fn true_network(c: &SyntheticConfig, rng: &mut StdRng) -> Network {
    let width = (c.streams.max(2) - 1).to_string().len();
    let vars: Vec<Variable> = (0..c.streams)
        .map(|v| Variable {
            name: format!("s{v:0width$}"),
            states: state_names(rng.random_range(c.states.0..=c.states.1)),
        })
        .collect();
    let mut parents = Vec::with_capacity(c.streams);
    for v in 0..c.streams {
        let k = rng.random_range(0..=c.max_parents.min(v));
        let mut ps: Vec<usize> = (0..v)
            .collect::<Vec<_>>()
            .choose_multiple(rng, k)
            .copied()
            .collect();
        ps.sort_unstable();
        parents.push(ps);
    }
    let cpts = (0..c.streams)
        .map(|v| {
            let q: usize = parents[v].iter().map(|&p: &usize| vars[p].card()).product();
            (0..q)
                .flat_map(|_| dirichlet(rng, vars[v].card(), c.concentration))
                .collect()
        })
        .collect();
    Network {
        name: "synthetic".into(),
        vars,
        parents,
        cpts,
    }
}

/// Forward samples: `rows` joint states of `net`, whose variables are in topological order.
fn forward_sample(net: &Network, rows: usize, rng: &mut StdRng) -> Vec<Vec<u32>> {
    let n = net.vars.len();
    let mut states = vec![Vec::with_capacity(rows); n];
    let mut row = vec![0usize; n];
    for _ in 0..rows {
        for v in 0..n {
            let k = net.vars[v].card();
            let j = net.parents[v]
                .iter()
                .fold(0, |j, &p| j * net.vars[p].card() + row[p]);
            let u: f64 = rng.random();
            let mut acc = 0.0;
            row[v] = k - 1;
            for (i, &p) in net.cpts[v][j * k..(j + 1) * k].iter().enumerate() {
                acc += p;
                if u < acc {
                    row[v] = i;
                    break;
                }
            }
        }
        for (column, &x) in states.iter_mut().zip(&row) {
            column.push(x as u32);
        }
    }
    states
}

/// Generates the world: a dataset (with its truth) ready to save.
pub fn generate(c: &SyntheticConfig) -> Result<Dataset, String> {
    c.validate()?;
    let mut rng = StdRng::seed_from_u64(c.seed);
    let net = true_network(c, &mut rng);
    let truth_states = forward_sample(&net, c.rows, &mut rng);
    let mut streams = Vec::with_capacity(c.streams);
    let mut values = Vec::with_capacity(c.streams);
    for (v, var) in net.vars.iter().enumerate() {
        let discrete = rng.random::<f64>() < c.discrete_fraction;
        if discrete {
            streams.push(StreamSpec {
                name: var.name.clone(),
                group: "D".into(),
                kind: StreamKind::Discrete,
                columns: vec![var.name.clone()],
                states: var.states.clone(),
                description: format!("discrete, {} states", var.card()),
            });
            values.push(StreamValues::Discrete(truth_states[v].clone()));
            continue;
        }
        let dims = rng.random_range(c.dims.0..=c.dims.1);
        let latent = rng
            .random_range(c.latent.0..=c.latent.1.min(dims))
            .min(dims);
        let emission = Emission::draw(&mut rng, var.card(), latent, dims, c);
        let mut y = Vec::with_capacity(c.rows * dims);
        let mut z = vec![0.0; latent];
        for &s in &truth_states[v] {
            for (zq, cq) in z.iter_mut().zip(&emission.centres[s as usize]) {
                *zq = cq + rng.sample::<f64, _>(StandardNormal);
            }
            emission.map(&z, &mut y);
        }
        add_noise(&mut y, dims, c.noise, &mut rng);
        streams.push(StreamSpec {
            name: var.name.clone(),
            group: "C".into(),
            kind: StreamKind::Continuous,
            columns: (0..dims).map(|d| format!("{}_{d}", var.name)).collect(),
            states: Vec::new(),
            description: format!(
                "{} clusters in {latent}-D, observed in {dims}-D",
                var.card()
            ),
        });
        values.push(StreamValues::Continuous(y));
    }
    let mut order: Vec<usize> = (0..c.rows).collect();
    order.shuffle(&mut rng);
    let mut test = order[..(c.test_fraction * c.rows as f64).round() as usize].to_vec();
    test.sort_unstable();
    let structure = net
        .edges()
        .into_iter()
        .map(|(p, ch)| (net.vars[p].name.clone(), net.vars[ch].name.clone()))
        .collect();
    let manifest = Manifest {
        format: FORMAT.into(),
        version: VERSION,
        csv: "streams.csv".into(),
        streams,
        objects: Vec::new(),
        object_column: None,
        split: Split {
            seed: c.seed,
            test_fraction: c.test_fraction,
            test,
            draw: false,
        },
        structure,
        question: None,
        ceiling: None,
        truth: Some(TruthFiles::default()),
        notes: format!(
            "latentbn streams generate: {} streams, {} rows, seed {}; states {}-{}, dims {}-{}, \
             latent {}-{}, separation {}, warp {}, noise {}, concentration {}",
            c.streams,
            c.rows,
            c.seed,
            c.states.0,
            c.states.1,
            c.dims.0,
            c.dims.1,
            c.latent.0,
            c.latent.1,
            c.separation,
            c.warp,
            c.noise,
            c.concentration
        ),
    };
    Ok(Dataset {
        manifest,
        index_column: false,
        values,
        row_objects: None,
        rows: c.rows,
        truth: Some(Truth {
            states: truth_states,
            network: net,
        }),
    })
}

/// Gaussian noise of `fraction` times each column's standard deviation.
fn add_noise(y: &mut [f64], dims: usize, fraction: f64, rng: &mut StdRng) {
    let n = y.len() / dims;
    for d in 0..dims {
        let mean = (0..n).map(|r| y[r * dims + d]).sum::<f64>() / n as f64;
        let var = (0..n)
            .map(|r| (y[r * dims + d] - mean).powi(2))
            .sum::<f64>()
            / n as f64;
        let sd = fraction * var.sqrt();
        for r in 0..n {
            y[r * dims + d] += sd * rng.sample::<f64, _>(StandardNormal);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> SyntheticConfig {
        SyntheticConfig {
            streams: 12,
            rows: 3000,
            ..SyntheticConfig::default()
        }
    }

    #[test]
    fn the_world_is_deterministic_and_its_truth_consistent() {
        let a = generate(&small()).unwrap();
        assert_eq!(a, generate(&small()).unwrap());
        let truth = a.truth.as_ref().unwrap();
        truth.network.validate().unwrap();
        assert!(truth.network.parents.iter().all(|p| p.len() <= 3));
        for (v, s) in a.manifest.streams.iter().enumerate() {
            let k = truth.network.vars[v].card();
            assert!((2..=8).contains(&k));
            assert!(truth.states[v].iter().all(|&x| (x as usize) < k));
            match &a.values[v] {
                StreamValues::Discrete(x) => assert_eq!(x, &truth.states[v]),
                StreamValues::Continuous(y) => {
                    assert_eq!(y.len(), 3000 * s.columns.len());
                    assert!(y.iter().all(|x| x.is_finite()));
                }
            }
        }
        let other = generate(&SyntheticConfig { seed: 2, ..small() }).unwrap();
        assert_ne!(a.truth, other.truth);
        // Saved and loaded back, truth included, to the last bit.
        let dir = std::env::temp_dir().join(format!("latentbn-synthetic-{}", std::process::id()));
        a.save(&dir).unwrap();
        assert!(dir.join("truth.bif").is_file() && dir.join("truth.csv").is_file());
        assert_eq!(Dataset::load(&dir).unwrap(), a);
        // A truth file that does not fit the data is named.
        std::fs::write(dir.join("truth.csv"), "s00\nx0\n").unwrap();
        let err = Dataset::load(&dir).unwrap_err().to_string();
        assert!(
            err.ends_with("truth.csv: 1 rows, but the data has 3000"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn forward_samples_follow_the_cpts() {
        let mut rng = StdRng::seed_from_u64(3);
        let net = true_network(&small(), &mut rng);
        let x = forward_sample(&net, 20000, &mut rng);
        // The root variable's frequencies match its CPT within sampling error.
        let k = net.vars[0].card();
        for s in 0..k {
            let f = x[0].iter().filter(|&&v| v as usize == s).count() as f64 / 20000.0;
            let p = net.cpts[0][s];
            assert!(
                (f - p).abs() < 4.0 * (p * (1.0 - p) / 20000.0).sqrt() + 1e-3,
                "{f} vs {p}"
            );
        }
    }

    #[test]
    fn cluster_centres_keep_their_separation() {
        let mut rng = StdRng::seed_from_u64(5);
        for q in 1..=3 {
            let c = centres(&mut rng, 12, q, 6.0);
            for i in 0..12 {
                for j in 0..i {
                    assert!(dist(&c[i], &c[j]) >= 6.0);
                }
            }
        }
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = SyntheticConfig {
            states: (5, 3),
            ..SyntheticConfig::default()
        };
        assert_eq!(
            bad.validate().unwrap_err(),
            "--states 5-3 is not a range within 2-64"
        );
        let bad = SyntheticConfig {
            noise: f64::NAN,
            ..SyntheticConfig::default()
        };
        assert!(bad.validate().unwrap_err().starts_with("--noise NaN"));
    }
}
