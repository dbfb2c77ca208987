//! `latentbn bn …`: score, learn and query discrete Bayesian networks.

use super::print_json;
use anyhow::{Context, anyhow, bail};
use clap::{Args, Subcommand, ValueEnum};
use latentbn::bn::bif::{read_bif, write_bif};
use latentbn::bn::bootstrap::arc_strength;
use latentbn::bn::cpdag::shd;
use latentbn::bn::estimate::{Estimator, Rows, fit_parameters_em, fit_parameters_with};
use latentbn::bn::exact::{ExactOptions, exact_search};
use latentbn::bn::inference::Engine;
use latentbn::bn::query::{Query, parse_hard, parse_values};
use latentbn::bn::score::Score;
use latentbn::bn::search::{SearchOptions, hill_climb};
use latentbn::bn::{DiscreteData, Network};
use serde_json::json;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Subcommand, Debug)]
pub enum BnCommand {
    /// Score the structure of a network on data.
    Score(ScoreArgs),
    /// Learn structure and parameters from data and write the network as BIF.
    Learn(LearnArgs),
    /// Posterior marginals (or a joint) given evidence, by the junction tree.
    Query(QueryArgs),
    /// Structural Hamming distance between the CPDAGs of two networks.
    Shd(ShdArgs),
    /// Bootstrap arc strength: how often each arc appears over resampled rows, in which direction.
    Bootstrap(BootstrapArgs),
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum ScoreName {
    Bic,
    Aic,
    K2,
    Bdeu,
    Ll,
    // BIC, and BDeu at --ess, of CPTs as decision trees over the parents' states (`learn`
    // ties the CPT rows by them); a doc comment here would make clap list every value with its
    // own help line.
    BicTree,
    BdeuTree,
}

fn score_of(name: ScoreName, ess: f64) -> anyhow::Result<Score> {
    if !(ess.is_finite() && ess > 0.0) {
        bail!("--ess {ess}: the equivalent sample size must be a positive number");
    }
    Ok(match name {
        ScoreName::Bic => Score::Bic,
        ScoreName::Aic => Score::Aic,
        ScoreName::K2 => Score::K2,
        ScoreName::Bdeu => Score::Bdeu(ess),
        ScoreName::Ll => Score::LogLikelihood,
        ScoreName::BicTree => Score::BicTree,
        ScoreName::BdeuTree => Score::BdeuTree(ess),
    })
}

#[derive(Args, Debug)]
pub struct ScoreArgs {
    /// Data: CSV, a header of variable names, cells are state names.
    #[arg(long, value_name = "DATA.csv")]
    csv: PathBuf,
    /// The network whose structure is scored (its states are the data's).
    #[arg(long, value_name = "NET.bif")]
    bif: PathBuf,
    /// The score (ll: the log-likelihood).
    #[arg(long, value_enum, default_value = "bic")]
    score: ScoreName,
    /// Equivalent sample size of BDeu.
    #[arg(long, value_name = "X", default_value_t = 10.0)]
    ess: f64,
    /// Print `{"score": …}`.
    #[arg(long)]
    json: bool,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum Method {
    Hc,
    Exact,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum ParamsName {
    Mle,
    Bayes,
}

/// Data and search settings shared by `learn` and `bootstrap`.
#[derive(Args, Debug)]
pub struct SearchArgs {
    /// Data: CSV, a header of names, cells states or soft `~s1=w1|s2=w2…`.
    #[arg(
        long,
        value_name = "DATA.csv",
        required_unless_present = "counts",
        conflicts_with = "counts"
    )]
    csv: Option<PathBuf>,
    /// Data as counts: state columns, a `count` per row (tables add).
    #[arg(long, value_name = "COUNTS.csv")]
    counts: Option<PathBuf>,
    /// The score the search maximises.
    #[arg(long, value_enum, default_value = "bic")]
    score: ScoreName,
    /// Equivalent sample size of BDeu.
    #[arg(long, value_name = "X", default_value_t = 10.0)]
    ess: f64,
    /// Maximum number of parents per variable.
    #[arg(long, value_name = "K")]
    max_parents: Option<usize>,
    /// Length of the tabu list.
    #[arg(long, value_name = "L", default_value_t = 100)]
    tabu: usize,
    /// Restarts from the best DAG, perturbed.
    #[arg(long, value_name = "R", default_value_t = 4)]
    restarts: usize,
    /// Steps past a local optimum (0: stop there, as pgmpy).
    #[arg(long, value_name = "K", default_value_t = 10)]
    escape: usize,
    /// Parallel searches, each with own tie-breaks; best kept.
    #[arg(long, value_name = "C", default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=64))]
    chains: u64,
    /// Seed of tie-breaks, restarts and resampling.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Forbidden edges: CSV of FROM,TO names, one edge a line.
    #[arg(long, value_name = "FILE")]
    blacklist: Option<PathBuf>,
    /// Required edges (bnlearn's whitelist), same format.
    #[arg(long, value_name = "FILE")]
    whitelist: Option<PathBuf>,
}

impl SearchArgs {
    /// The data and the hill-climbing options these flags describe.
    fn load(&self) -> anyhow::Result<(DiscreteData, SearchOptions)> {
        let s = score_of(self.score, self.ess)?;
        let data = match (&self.csv, &self.counts) {
            (Some(csv), _) => DiscreteData::read_csv(csv)?,
            (None, Some(counts)) => DiscreteData::read_counts(counts)?,
            (None, None) => bail!("give the data with --csv or --counts"),
        };
        let mut opts = SearchOptions::new(s);
        opts.max_parents = self.max_parents;
        opts.tabu = self.tabu;
        opts.restarts = self.restarts;
        opts.escape = self.escape;
        opts.chains = self.chains as usize;
        opts.seed = self.seed;
        if let Some(p) = &self.blacklist {
            opts.blacklist = read_edges(p, &data)?;
        }
        if let Some(p) = &self.whitelist {
            opts.whitelist = read_edges(p, &data)?;
        }
        Ok((data, opts))
    }
}

#[derive(Args, Debug)]
pub struct LearnArgs {
    #[command(flatten)]
    search: SearchArgs,
    /// hc: hill climbing; exact: DP.
    #[arg(long, value_enum, default_value = "hc")]
    method: Method,
    /// CPTs: MLE or BDeu mean.
    #[arg(long, value_enum, default_value = "bayes")]
    params: ParamsName,
    /// Most EM iterations for CPTs of soft-evidence data.
    #[arg(long, value_name = "N", default_value_t = 100)]
    em_iters: usize,
    /// Where to write the learned network (BIF).
    #[arg(long, value_name = "NET.bif")]
    out: PathBuf,
    /// Print `{"score", "edges", "seconds"[, "em_iterations"]}`.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub struct BootstrapArgs {
    #[command(flatten)]
    search: SearchArgs,
    /// Number of bootstrap resamples.
    #[arg(long, value_name = "R", default_value_t = 100)]
    resamples: usize,
    /// Print `[{"from", "to", "strength", "direction"}, …]`.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub struct QueryArgs {
    /// The network (BIF, gzip-compressed or plain).
    #[arg(long, value_name = "NET.bif")]
    bif: PathBuf,
    /// Target variables, comma-separated.
    #[arg(long, value_name = "X[,Y…]", required_unless_present_any = ["queries", "evidence_probability"])]
    target: Option<String>,
    /// Hard evidence: "A=a,B=b".
    #[arg(long, value_name = "A=a,…", default_value = "")]
    evidence: String,
    /// Virtual evidence, one likelihood per state: "C=0.2:0.8".
    #[arg(long, value_name = "C=l1:l2…", default_value = "")]
    soft: String,
    /// Jeffrey evidence, the posterior of C fixed: "C=0.3:0.7".
    #[arg(long, value_name = "C=p1:p2…", default_value = "")]
    marginal: String,
    /// The joint distribution of the targets, not their marginals.
    #[arg(long, conflicts_with_all = ["most_probable", "evidence_probability"])]
    joint: bool,
    /// The most probable joint state of the targets, and its probability.
    #[arg(long, conflicts_with = "evidence_probability")]
    most_probable: bool,
    /// The probability of the hard and virtual evidence.
    #[arg(long)]
    evidence_probability: bool,
    /// Batch: JSON lines {"evidence": {"A": "a"}, "targets": ["X"], …}, one answer a line.
    #[arg(long, value_name = "FILE.jsonl", conflicts_with = "target")]
    queries: Option<PathBuf>,
    /// Print JSON (always on for --queries).
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub struct ShdArgs {
    /// The two networks (--bif twice), variables matched by name.
    #[arg(long, value_name = "NET.bif", num_args = 1, required = true)]
    bif: Vec<PathBuf>,
    /// Print `{"shd": n}`.
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: BnCommand) -> anyhow::Result<()> {
    match cmd {
        BnCommand::Score(a) => score(a),
        BnCommand::Learn(a) => learn(a),
        BnCommand::Query(a) => query(a),
        BnCommand::Shd(a) => shd_cmd(a),
        BnCommand::Bootstrap(a) => bootstrap(a),
    }
}

fn score(a: ScoreArgs) -> anyhow::Result<()> {
    let s = score_of(a.score, a.ess)?;
    let net = read_bif(&a.bif)?;
    let data = DiscreteData::read_csv_with_states(&a.csv, &net.vars)?;
    let value = s.dag(&data, &net.parents);
    if a.json {
        print_json(&json!({"score": value}));
    } else {
        println!("{s} = {value}");
    }
    Ok(())
}

/// Edges from a CSV of FROM,TO names (an optional header FROM,TO / from,to is skipped).
fn read_edges(path: &Path, data: &DiscreteData) -> anyhow::Result<Vec<(usize, usize)>> {
    let file = path.display();
    let text = std::fs::read_to_string(path).with_context(|| format!("{file}: cannot read"))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || (i == 0 && line.eq_ignore_ascii_case("from,to")) {
            continue;
        }
        let Some((f, t)) = line.split_once(',') else {
            bail!("{file}:{}: expected FROM,TO", i + 1);
        };
        let idx = |name: &str| {
            data.index_of(name.trim())
                .ok_or_else(|| anyhow!("{file}:{}: unknown variable '{}'", i + 1, name.trim()))
        };
        out.push((idx(f)?, idx(t)?));
    }
    Ok(out)
}

fn learn(a: LearnArgs) -> anyhow::Result<()> {
    let (data, opts) = a.search.load()?;
    let s = opts.score;
    let start = Instant::now();
    let (parents, best) = match a.method {
        Method::Hc => {
            let r = hill_climb(&data, &opts)?;
            (r.parents, r.score)
        }
        Method::Exact => exact_search(
            &data,
            &ExactOptions {
                score: s,
                max_parents: a.search.max_parents.unwrap_or(3),
                blacklist: opts.blacklist.clone(),
                whitelist: opts.whitelist.clone(),
            },
        )?,
    };
    let seconds = start.elapsed().as_secs_f64();
    let est = match a.params {
        ParamsName::Mle => Estimator::MaximumLikelihood,
        ParamsName::Bayes => Estimator::Bdeu(5.0),
    };
    let soft = data.soft.iter().any(Option::is_some);
    let (net, em_iterations) = if soft {
        let f = fit_parameters_em(
            &data,
            &parents,
            est,
            Rows::of(s),
            "learned",
            a.em_iters,
            1e-9,
        )
        .context("EM over the soft evidence")?;
        (f.network, Some(f.iterations))
    } else {
        (
            fit_parameters_with(&data, &parents, est, Rows::of(s), "learned"),
            None,
        )
    };
    write_bif(&net, &a.out).with_context(|| format!("{}: cannot write", a.out.display()))?;
    let edges: Vec<[&str; 2]> = net
        .edges()
        .into_iter()
        .map(|(u, v)| [net.vars[u].name.as_str(), net.vars[v].name.as_str()])
        .collect();
    if a.json {
        let mut v = json!({"score": best, "edges": edges, "seconds": seconds});
        if let Some(k) = em_iterations {
            v["em_iterations"] = json!(k);
        }
        print_json(&v);
    } else {
        println!("{s} = {best} with {} edges in {seconds:.3} s", edges.len());
        println!("wrote {}", a.out.display());
    }
    Ok(())
}

fn query(a: QueryArgs) -> anyhow::Result<()> {
    let net = read_bif(&a.bif)?;
    let engine = Engine::new(&net);
    if let Some(path) = &a.queries {
        let file = std::fs::File::open(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        let mut out = std::io::BufWriter::new(std::io::stdout().lock());
        for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
            let line = line.with_context(|| format!("{}: cannot read", path.display()))?;
            if line.trim().is_empty() {
                continue;
            }
            let place = || format!("{}:{}", path.display(), i + 1);
            let q: Query = serde_json::from_str(&line).with_context(place)?;
            let ans = q.answer(&net, &engine).with_context(place)?;
            writeln!(out, "{ans}")?;
        }
        return Ok(());
    }
    let q = Query {
        targets: a
            .target
            .unwrap_or_default()
            .split(',')
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect(),
        evidence: parse_hard(&a.evidence)?,
        soft: parse_values(&a.soft)?,
        marginal: parse_values(&a.marginal)?,
        joint: a.joint,
        most_probable: a.most_probable,
        p_evidence: a.evidence_probability,
    };
    let ans = q.answer(&net, &engine)?;
    if a.json || q.most_probable || q.p_evidence {
        print_json(&ans);
    } else {
        for (t, table) in ans.as_object().expect("an object") {
            println!("{t}:");
            for (s, p) in table.as_object().expect("an object") {
                println!("  {s}\t{:.6}", p.as_f64().unwrap_or(f64::NAN));
            }
        }
    }
    Ok(())
}

/// Parent lists of `b` re-indexed by the variable names of `a`.
fn aligned(a: &Network, b: &Network, file: &Path) -> anyhow::Result<Vec<Vec<usize>>> {
    if a.vars.len() != b.vars.len() {
        bail!(
            "{}: {} variables, the first network has {}",
            file.display(),
            b.vars.len(),
            a.vars.len()
        );
    }
    let map: Vec<usize> = b
        .vars
        .iter()
        .map(|v| {
            a.index_of(&v.name).ok_or_else(|| {
                anyhow!(
                    "{}: variable '{}' is not in the first network",
                    file.display(),
                    v.name
                )
            })
        })
        .collect::<anyhow::Result<_>>()?;
    let mut parents = vec![Vec::new(); a.vars.len()];
    for (v, ps) in b.parents.iter().enumerate() {
        parents[map[v]] = ps.iter().map(|&p| map[p]).collect();
    }
    Ok(parents)
}

fn shd_cmd(a: ShdArgs) -> anyhow::Result<()> {
    if a.bif.len() != 2 {
        bail!("--bif: give exactly two networks ({} given)", a.bif.len());
    }
    let n1 = read_bif(&a.bif[0])?;
    let n2 = read_bif(&a.bif[1])?;
    let p2 = aligned(&n1, &n2, &a.bif[1])?;
    let d = shd(&n1.parents, &p2);
    if a.json {
        print_json(&json!({"shd": d}));
    } else {
        println!("{d}");
    }
    Ok(())
}

fn bootstrap(a: BootstrapArgs) -> anyhow::Result<()> {
    if a.resamples == 0 {
        bail!("--resamples 0: need at least one resample");
    }
    if let Some(c) = &a.search.counts {
        bail!(
            "--counts {}: the bootstrap resamples rows; give them with --csv",
            c.display()
        );
    }
    let (data, opts) = a.search.load()?;
    let arcs = arc_strength(&data, &opts, a.resamples, a.search.seed)?;
    let name = |v: usize| data.vars[v].name.as_str();
    if a.json {
        let rows: Vec<_> = arcs
            .iter()
            .map(|s| json!({"from": name(s.from), "to": name(s.to), "strength": s.strength, "direction": s.direction}))
            .collect();
        print_json(&json!(rows));
    } else {
        println!("from,to,strength,direction");
        for s in &arcs {
            println!(
                "{},{},{:.4},{:.4}",
                name(s.from),
                name(s.to),
                s.strength,
                s.direction
            );
        }
    }
    Ok(())
}
