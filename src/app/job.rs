//! The explorer's background jobs: train everything, retrain one stream, load a run — each
//! ending in a [`Trained`] run with what the views need precomputed (evaluation, training
//! states, meshes, the affordance cells), so nothing slow happens on the UI thread.
//!
//! A training job is ready in two steps: the run at a glance (the GP-LVMs, the states, the
//! network, Table I) is sent as soon as it exists ([`Progress::Ready`]), and the parts no
//! view needs at once — the other discretisers' searches, a retrained stream's fit without
//! the prior, Fig. 2 — are computed after it by the same job, which a new job cancels.

use super::settings::Source;
use crate::bn::DiscreteData;
use crate::dataset::Dataset;
use crate::figures::affordance::{self, AffordanceView};
use crate::figures::headless::Headless;
use crate::figures::latent::LatentView;
use crate::figures::render3d::Renderer3d;
use crate::gplvm::assign::inducing_in_use;
use crate::grasp::generate_cancellable;
use crate::grasp::mesh::Mesh;
use crate::pipeline::config::EvidenceMode;
use crate::pipeline::discrete::discretise;
use crate::pipeline::worker::Context;
use crate::pipeline::{
    Evaluation, Event, Extent, PipelineConfig, PipelineModel, Refit, RunDir, complete_stream,
    evaluate_to, retrain_stream, train,
};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How a load's stages begin (the status bar says "loading", not "training").
pub const LOADING: &str = "loading";

/// The job's side of the worker.
pub type Ctx = Context<Progress, Trained>;

/// How often (in optimiser steps) a training stream's latent space is sent to the UI.
pub const LIVE_EVERY: usize = 10;

/// What a job reports while it runs.
#[derive(Clone, Debug)]
pub enum Progress {
    Stage(String),
    Iteration {
        stream: String,
        iter: usize,
        max: usize,
        elbo: f64,
    },
    /// The automatic choice of M fits candidate `m` (the `index`-th of `of`) for `stream`.
    Candidate {
        stream: String,
        m: usize,
        index: usize,
        of: usize,
    },
    /// A training stream's latent space after `iter` steps (no background yet), and how many
    /// of its inducing points own a row's ψ1 state (`in_use`): the most states K can be once
    /// the network chooses it, shown while the fit runs.
    Latent {
        stream: String,
        view: Box<LatentView>,
        in_use: usize,
    },
    /// A run directory loads: the part being read and the fraction of it done.
    Loading {
        part: String,
        done: f64,
    },
    /// A stream's GP-LVM is fitted (its last latent space was sent before).
    StreamDone(String),
    /// The run is ready at a glance: the job goes on to complete it.
    Ready(Glance),
}

/// A trained (or loaded) run and what the views draw from it.
pub struct Trained {
    pub model: Arc<PipelineModel>,
    pub evaluation: Evaluation,
    pub data: Arc<Dataset>,
    pub data_dir: PathBuf,
    /// The training rows (indices into the dataset) and their states in every stream.
    pub rows: Vec<usize>,
    pub states: DiscreteData,
    /// The first object of each class with its mesh (Fig. 2's rows).
    pub meshes: Vec<(String, Mesh)>,
    /// Fig. 2's cells, or why there are none.
    pub affordance: Result<AffordanceView, String>,
    /// False for the run at a glance ([`Progress::Ready`]): its evaluation is
    /// [`Extent::Glance`]'s and a retrained stream has no fit without the prior yet; the same
    /// job then sends the complete run.
    pub complete: bool,
}

/// What the views say of a part that the job is still computing after "ready".
pub const IN_BACKGROUND: &str = "being computed in the background (it follows in a few seconds)";

impl Trained {
    /// The views of an evaluated run: training states, meshes, the affordance cells (for a
    /// complete run; a glance's say they follow).
    fn with_evaluation(
        model: Arc<PipelineModel>,
        evaluation: Evaluation,
        data: Arc<Dataset>,
        data_dir: PathBuf,
        complete: bool,
    ) -> Trained {
        let rows = data.train_rows();
        let states = discretise(&data, &rows, &model.models, EvidenceMode::Hard);
        let run = crate::figures::Run {
            model: &model,
            evaluation: &evaluation,
            data: Some((&data, &data_dir)),
        };
        let meshes = run.meshes().unwrap_or_default();
        let affordance = if complete {
            render_affordance(&evaluation, &meshes)
        } else {
            Err(format!("Fig. 2 is {IN_BACKGROUND}"))
        };
        Trained {
            model,
            evaluation,
            data,
            data_dir,
            rows,
            states,
            meshes,
            affordance,
            complete,
        }
    }

    /// The complete run of this glance: `model` (this one with what completing added) with
    /// its full evaluation; the training states and meshes are the glance's, which completing
    /// does not change, and Fig. 2's cells are rendered now.
    fn completed(&self, model: Arc<PipelineModel>, evaluation: Evaluation) -> Trained {
        let affordance = render_affordance(&evaluation, &self.meshes);
        Trained {
            model,
            evaluation,
            data: self.data.clone(),
            data_dir: self.data_dir.clone(),
            rows: self.rows.clone(),
            states: self.states.clone(),
            meshes: self.meshes.clone(),
            affordance,
            complete: true,
        }
    }

    /// The figures' view of this run.
    pub fn run(&self) -> crate::figures::Run<'_> {
        crate::figures::Run {
            model: &self.model,
            evaluation: &self.evaluation,
            data: Some((&self.data, &self.data_dir)),
        }
    }
}

/// The run at a glance, sent as an event while the job goes on to complete it.
#[derive(Clone)]
pub struct Glance(pub Arc<Trained>);

impl std::fmt::Debug for Glance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Glance({} streams)", self.0.model.streams.len())
    }
}

/// A freshly trained model made ready in two steps: evaluated at a glance and sent
/// ([`Progress::Ready`]: the views are usable from then on), then `complete` (the retrained
/// stream's fit without the prior, say) and the full evaluation, returned.
fn ready_then_complete(
    ctx: &Ctx,
    model: PipelineModel,
    data: Arc<Dataset>,
    data_dir: PathBuf,
    complete: impl FnOnce(&mut PipelineModel) -> Result<(), String>,
) -> Result<Trained, String> {
    stage(ctx, "evaluation")?;
    let go_on = || !ctx.cancelled();
    let glance = evaluate_to(&model, &data, Extent::Glance, &go_on)
        .map_err(|e| format!("evaluation: {e}"))?;
    let ready = Arc::new(Trained::with_evaluation(
        Arc::new(model),
        glance,
        data,
        data_dir,
        false,
    ));
    if ctx.send(Progress::Ready(Glance(ready.clone()))).is_break() {
        return Err("cancelled".into());
    }
    stage(ctx, "comparisons")?;
    let mut model = (*ready.model).clone();
    complete(&mut model)?;
    let evaluation = evaluate_to(&model, &ready.data, Extent::Full, &go_on)
        .map_err(|e| format!("evaluation: {e}"))?;
    stage(ctx, "preparing views")?;
    Ok(ready.completed(Arc::new(model), evaluation))
}

/// Side length of an affordance cell in the app, pixels.
const CELL: u32 = 192;

/// Fig. 2's cells on an offscreen device.
fn render_affordance(
    evaluation: &Evaluation,
    meshes: &[(String, Mesh)],
) -> Result<AffordanceView, String> {
    let a = evaluation
        .affordance
        .as_ref()
        .ok_or("this run has no affordance maps (it needs objects and a 3-D position stream)")?;
    if meshes.is_empty() {
        return Err("the dataset lists no object meshes".into());
    }
    let h = Headless::new().map_err(|e| e.to_string())?;
    let r3 = Renderer3d::new(h.device());
    affordance::render(&r3, h.device(), h.queue(), a, meshes, CELL).map_err(|e| e.to_string())
}

/// Reports a stage; a job cancelled meanwhile stops here (the stages between fits — data,
/// evaluation, views — check nothing inside).
fn stage(ctx: &Ctx, name: &str) -> Result<(), String> {
    match ctx.send(Progress::Stage(name.into())) {
        ControlFlow::Continue(()) => Ok(()),
        ControlFlow::Break(()) => Err("cancelled".into()),
    }
}

/// Loads or generates the data of `source`; the built-in world is written to `workdir`.
fn load_source(ctx: &Ctx, source: &Source, workdir: &Path) -> Result<(Dataset, PathBuf), String> {
    match source {
        Source::World(world) => {
            stage(ctx, "grasp world")?;
            let w = generate_cancellable(world, &|_, _| {}, &|| ctx.cancelled())
                .map_err(|e| e.to_string())?;
            w.save(workdir)
                .map_err(|e| format!("{}: cannot write the grasp world: {e}", workdir.display()))?;
            Ok((w.dataset, workdir.to_path_buf()))
        }
        Source::Directory(dir) => {
            stage(ctx, "reading data")?;
            Ok((Dataset::load(dir).map_err(|e| e.to_string())?, dir.clone()))
        }
    }
}

/// Training's events as the UI's progress reports (and the UI's cancel as `Break`).
fn forward<'a>(ctx: &'a Ctx) -> impl Fn(Event<'_>) -> ControlFlow<()> + Sync + 'a {
    move |e| match e {
        Event::Stage(s) => ctx.send(Progress::Stage(s.into())),
        Event::Iteration {
            stream,
            iter,
            max,
            elbo,
            params,
        } => {
            if iter % LIVE_EVERY == 0 {
                let in_use = inducing_in_use(params);
                let m = params.m();
                let title = format!(
                    "{stream}: training, step {iter} · {in_use} of {m} inducing points own rows"
                );
                ctx.send(Progress::Latent {
                    stream: stream.into(),
                    view: Box::new(LatentView::live(params, &title)),
                    in_use,
                })?;
            }
            ctx.send(Progress::Iteration {
                stream: stream.into(),
                iter,
                max,
                elbo,
            })
        }
        Event::Candidate {
            stream,
            m,
            index,
            of,
        } => ctx.send(Progress::Candidate {
            stream: stream.into(),
            m,
            index,
            of,
        }),
        Event::StreamDone { stream, .. } => ctx.send(Progress::StreamDone(stream.into())),
    }
}

/// Writes a complete run into `dir` (model.json, evaluation.json and run.json naming its data),
/// the run the explorer reopens at its next launch; a failure is a warning (the run in the
/// window is not affected).
fn keep(dir: &Path, t: &Trained) {
    let kept = RunDir::save(dir, &t.model, &t.evaluation)
        .and_then(|()| RunDir::record_data(dir, &t.data_dir, &t.data.manifest.split));
    if let Err(e) = kept {
        eprintln!(
            "warning: {}: the run is not kept for the next launch: {e}",
            dir.display()
        );
    }
}

/// Trains everything on `source`; the complete run is kept in `kept`.
pub fn train_all(
    ctx: &Ctx,
    source: &Source,
    workdir: &Path,
    config: &PipelineConfig,
    kept: &Path,
) -> Result<Trained, String> {
    let (data, dir) = load_source(ctx, source, workdir)?;
    // A question set for other data (stored settings, another dataset opened) gives way to
    // this data's own.
    let mut config = config.clone();
    if config.evaluate.question(&data.manifest.streams).is_none() {
        config.evaluate.target = None;
        config.evaluate.evidence_groups = None;
    }
    let model = train(&data, &config, &forward(ctx)).map_err(|e| e.to_string())?;
    let t = ready_then_complete(ctx, model, Arc::new(data), dir, |_| Ok(()))?;
    if !ctx.cancelled() {
        keep(kept, &t);
    }
    Ok(t)
}

/// Retrains `stream` of `previous` with its options in `config`, warm from its current fit,
/// then the network; ready at a glance, then completed (the stream's fit without the prior,
/// the full evaluation) and kept in `kept`.
pub fn train_one(
    ctx: &Ctx,
    previous: &Trained,
    config: &PipelineConfig,
    stream: &str,
    kept: &Path,
) -> Result<Trained, String> {
    let model = retrain_stream(
        &previous.data,
        config,
        &previous.model,
        stream,
        Refit::Warm,
        &forward(ctx),
    )
    .map_err(|e| e.to_string())?;
    take(ctx, previous, model, config, stream, kept)
}

/// Takes `model`, a run made from `previous` with `stream` retrained warm (by a retrain, or
/// by the M sweep; `config` holds its M): ready at once, then completed (the stream's fit
/// without the prior, the full evaluation) and kept in `kept`.
pub fn take(
    ctx: &Ctx,
    previous: &Trained,
    model: PipelineModel,
    config: &PipelineConfig,
    stream: &str,
    kept: &Path,
) -> Result<Trained, String> {
    let data = previous.data.clone();
    let t = ready_then_complete(ctx, model, data.clone(), previous.data_dir.clone(), |m| {
        complete_stream(&data, config, m, stream, &forward(ctx)).map_err(|e| e.to_string())
    })?;
    if !ctx.cancelled() {
        keep(kept, &t);
    }
    Ok(t)
}

/// Loads a run directory; its data is `dir/data` or the directory its run.json names when
/// there is one, else `data` (the data open now), and must hold the model's streams.
pub fn load_run(ctx: &Ctx, dir: &Path, data: Option<&Path>) -> Result<Trained, String> {
    stage(ctx, &format!("{LOADING} {}", dir.display()))?;
    let own = RunDir::own_data(dir);
    let r = RunDir::load_with(dir, own.as_deref().or(data), &mut |part, done| {
        ctx.send(Progress::Loading {
            part: part.into(),
            done,
        })
    })
    .map_err(|e| e.to_string())?;
    let (data, data_dir) = r.data.ok_or_else(|| match RunDir::recorded_data(dir) {
        Some(d) => format!(
            "{}: its data is no longer at {} (named in run.json); open the dataset, then the run",
            dir.display(),
            d.display()
        ),
        None => format!(
            "{}: the run has no data beside it; open its dataset, then the run",
            dir.display()
        ),
    })?;
    stage(ctx, &format!("{LOADING}: preparing views"))?;
    Ok(Trained::with_evaluation(
        Arc::new(r.model),
        r.evaluation,
        Arc::new(data),
        data_dir,
        true,
    ))
}
