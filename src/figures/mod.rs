//! The figures: one drawing per figure, painted with egui's `Painter` (3D cells with wgpu),
//! used by the app, the headless PNG export and the rerun logger alike.
//!
//! | figure | what |
//! |---|---|
//! | `latent` | a stream's latent space: variance background, points, inducing points (Fig. 1) |
//! | `latent-compare` | the same stream with and without the separation prior |
//! | `bn` | the learned network, layered, nodes coloured by group |
//! | `confusion` | Table I: the network's and the baseline's confusion matrices |
//! | `affordance` | Fig. 2: objects × tasks, meshes inside likelihood spheres |
//! | `curves` | the bound while training; states used against M |

pub mod affordance;
pub mod confusion;
pub mod curves;
pub mod density;
pub mod graph;
pub mod headless;
pub mod latent;
pub mod plot;
pub mod render3d;
pub mod sweep;

use crate::dataset::{Dataset, StreamValues};
use crate::grasp::mesh::Mesh;
use crate::pipeline::{Evaluation, PipelineModel};
use headless::{Headless, RenderError, save_png};
use image::RgbaImage;
use std::path::{Path, PathBuf};

/// The figures by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Figure {
    Latent,
    LatentCompare,
    Bn,
    Confusion,
    Affordance,
    Curves,
}

impl Figure {
    pub const ALL: [Figure; 6] = [
        Figure::Latent,
        Figure::LatentCompare,
        Figure::Bn,
        Figure::Confusion,
        Figure::Affordance,
        Figure::Curves,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Figure::Latent => "latent",
            Figure::LatentCompare => "latent-compare",
            Figure::Bn => "bn",
            Figure::Confusion => "confusion",
            Figure::Affordance => "affordance",
            Figure::Curves => "curves",
        }
    }

    pub fn parse(s: &str) -> Option<Figure> {
        Figure::ALL.into_iter().find(|f| f.name() == s)
    }

    /// Default size in points.
    pub fn default_size(self) -> (u32, u32) {
        match self {
            Figure::Latent => (720, 560),
            Figure::LatentCompare => (1280, 540),
            Figure::Bn => (1100, 640),
            Figure::Confusion => (1120, 500),
            Figure::Affordance => (820, 1080),
            Figure::Curves => (1200, 480),
        }
    }
}

impl Figure {
    /// The size `run`'s figure is drawn at when none is asked for: the default, grown for a
    /// network too large to stay legible in it.
    pub fn size_for(self, run: &Run<'_>) -> (u32, u32) {
        match self {
            Figure::Bn => run.graph_view().figure_size(self.default_size()),
            _ => self.default_size(),
        }
    }
}

/// Why a figure cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error("{0}")]
    Missing(String),
}

/// What the figures are drawn from: a trained run, its evaluation and (for colours and
/// meshes) its dataset.
pub struct Run<'a> {
    pub model: &'a PipelineModel,
    pub evaluation: &'a Evaluation,
    pub data: Option<(&'a Dataset, &'a Path)>,
}

impl<'a> From<&'a crate::pipeline::RunDir> for Run<'a> {
    fn from(r: &'a crate::pipeline::RunDir) -> Self {
        Run {
            model: &r.model,
            evaluation: &r.evaluation,
            data: r.data.as_ref().map(|(d, p)| (d, p.as_path())),
        }
    }
}

impl<'a> Run<'a> {
    /// The continuous streams, in order.
    pub fn continuous_streams(&self) -> Vec<&'a str> {
        self.model
            .streams
            .iter()
            .zip(&self.model.models)
            .filter(|(_, m)| m.is_some())
            .map(|(s, _)| s.name.as_str())
            .collect()
    }

    fn stream(&self, name: Option<&str>) -> Result<usize, FigureError> {
        let name =
            match name {
                Some(n) => n,
                None => self.continuous_streams().first().copied().ok_or_else(|| {
                    FigureError::Missing("the model has no continuous stream".into())
                })?,
            };
        let s = self
            .model
            .stream(name)
            .map_err(|e| FigureError::Missing(e.to_string()))?;
        if self.model.models[s].is_none() {
            return Err(FigureError::Missing(format!(
                "stream '{name}' is discrete: it has no latent space"
            )));
        }
        Ok(s)
    }

    /// The GP-LVM of a continuous stream fitted with (or without) the prior, and the title of
    /// its latent figure.
    pub fn latent_model(
        &self,
        stream: usize,
        with_prior: bool,
    ) -> Result<(&'a crate::gplvm::GplvmModel, String), FigureError> {
        let m = self.model.models[stream]
            .as_ref()
            .ok_or_else(|| FigureError::Missing("a discrete stream has no latent space".into()))?;
        let name = &self.model.streams[stream].name;
        if with_prior {
            return Ok((&m.gplvm, format!("{name}: with the separation prior")));
        }
        let g = m.without_prior_model.as_ref().ok_or_else(|| {
            FigureError::Missing(format!(
                "stream '{name}' was trained without the comparison fit"
            ))
        })?;
        Ok((g, format!("{name}: without the prior")))
    }

    /// The latent view of a stream (with or without the prior), coloured by the evaluation
    /// target when the data is at hand.
    pub fn latent_view(
        &self,
        stream: usize,
        with_prior: bool,
    ) -> Result<latent::LatentView, FigureError> {
        let (gplvm, title) = self.latent_model(stream, with_prior)?;
        latent_view_of(self.model, self.data.map(|d| d.0), gplvm, &title)
    }

    /// The learned network laid out, nodes coloured by stream group.
    pub fn graph_view(&self) -> graph::GraphView {
        let groups: Vec<String> = self.model.streams.iter().map(|s| s.group.clone()).collect();
        graph::GraphView::new(&self.model.network, &groups, "learned network")
    }

    /// The meshes of the first object of each class (Fig. 2's rows).
    pub fn meshes(&self) -> Result<Vec<(String, Mesh)>, FigureError> {
        let (data, dir) = self.data.ok_or_else(|| {
            FigureError::Missing("the affordance figure needs the dataset's meshes (--data)".into())
        })?;
        let mut seen = std::collections::HashSet::new();
        let mut out = Vec::new();
        for o in &data.manifest.objects {
            if !seen.insert(o.class.clone()) {
                continue;
            }
            let Some(rel) = &o.mesh else { continue };
            let path = dir.join(rel);
            let text = std::fs::read_to_string(&path).map_err(|e| {
                FigureError::Missing(format!("{}: cannot read: {e}", path.display()))
            })?;
            out.push((
                o.name.clone(),
                Mesh::parse_obj(&text, &path.display().to_string())
                    .map_err(FigureError::Missing)?,
            ));
        }
        if out.is_empty() {
            return Err(FigureError::Missing(
                "the dataset lists no object meshes".into(),
            ));
        }
        Ok(out)
    }
}

/// The latent view of `gplvm` (a stream's fit in `model`) titled `title`, coloured by the
/// model's target when `data` is at hand.
pub fn latent_view_of(
    model: &PipelineModel,
    data: Option<&Dataset>,
    gplvm: &crate::gplvm::GplvmModel,
    title: &str,
) -> Result<latent::LatentView, FigureError> {
    let view = latent::LatentView::new(gplvm, title, 100).map_err(FigureError::Missing)?;
    Ok(match (data, model.target()) {
        (Some(data), Some(t)) => match &data.values[t] {
            StreamValues::Discrete(v) => {
                let cats = data.train_rows().iter().map(|&r| v[r]).collect();
                view.coloured(cats, data.manifest.streams[t].states.clone())
            }
            StreamValues::Continuous(_) => view,
        },
        _ => view,
    })
}

/// Renders one figure headless.
pub fn render(
    h: &mut Headless,
    run: &Run<'_>,
    figure: Figure,
    stream: Option<&str>,
    size: (u32, u32),
) -> Result<RgbaImage, FigureError> {
    let (w, hgt) = size;
    match figure {
        Figure::Latent => {
            let view = run.latent_view(run.stream(stream)?, true)?;
            Ok(h.render(w, hgt, |ctx, p, rect| latent::paint(ctx, p, rect, &view))?)
        }
        Figure::LatentCompare => {
            let s = run.stream(stream)?;
            let (a, b) = (run.latent_view(s, true)?, run.latent_view(s, false)?);
            Ok(h.render(w, hgt, |ctx, p, rect| {
                let (l, r) = rect.split_left_right_at_fraction(0.5);
                latent::paint(ctx, p, l, &a);
                latent::paint(ctx, p, r, &b);
            })?)
        }
        Figure::Bn => {
            let view = run.graph_view();
            Ok(h.render(w, hgt, |_, p, rect| graph::paint(p, rect, &view))?)
        }
        Figure::Confusion => {
            let c = run.evaluation.classification.as_ref().ok_or_else(|| {
                FigureError::Missing(
                    "the run has no classification (no test split or target)".into(),
                )
            })?;
            let views =
                confusion::ConfusionView::table_one(c, run.model.config.evaluate.neighbours);
            Ok(h.render(w, hgt, |_, p, rect| confusion::paint_pair(p, rect, &views))?)
        }
        Figure::Affordance => {
            let a = run.evaluation.affordance.as_ref().ok_or_else(|| {
                FigureError::Missing(
                    "the run has no affordance maps (needs objects and a 3-D position stream)"
                        .into(),
                )
            })?;
            let meshes = run.meshes()?;
            let r3 = render3d::Renderer3d::new(h.device());
            let view = affordance::render(&r3, h.device(), h.queue(), a, &meshes, 256)?;
            Ok(h.render(w, hgt, |ctx, p, rect| {
                affordance::paint(ctx, p, rect, &view)
            })?)
        }
        Figure::Curves => {
            let continuous = || run.model.models.iter().flatten();
            let choice = if continuous().any(|m| m.curves().0.is_some()) {
                curves::Choice::States
            } else if continuous().any(|m| m.auto_m.as_ref().is_some_and(|a| a.held_out())) {
                curves::Choice::HeldOutM
            } else {
                curves::Choice::AutoM
            };
            let streams: Vec<curves::StreamCurves> = run
                .model
                .streams
                .iter()
                .zip(&run.model.models)
                .filter_map(|(s, m)| {
                    m.as_ref().map(|m| {
                        let (curve, chosen) = match choice {
                            curves::Choice::States => {
                                m.curves().0.map_or((Vec::new(), None), |c| {
                                    let top = c
                                        .points
                                        .iter()
                                        .map(|p| p.criterion)
                                        .fold(f64::MIN, f64::max);
                                    (
                                        c.points.iter().map(|p| (p.k, p.criterion - top)).collect(),
                                        Some(c.chosen),
                                    )
                                })
                            }
                            curves::Choice::AutoM | curves::Choice::HeldOutM => m
                                .auto_m
                                .as_ref()
                                .map_or((Vec::new(), None), |a| (a.read(), Some(a.chosen))),
                        };
                        curves::StreamCurves {
                            name: s.name.clone(),
                            trace: m.gplvm.trace_per_row(),
                            choice: curve,
                            chosen,
                            used: (choice == curves::Choice::States).then(|| m.k()),
                        }
                    })
                })
                .collect();
            Ok(h.render(w, hgt, |_, p, rect| {
                curves::paint(p, rect, &streams, choice)
            })?)
        }
    }
}

/// Writes every figure of a run into `dir` (latent figures for each continuous stream).
pub fn export_all(
    h: &mut Headless,
    run: &Run<'_>,
    dir: &Path,
) -> Result<Vec<PathBuf>, FigureError> {
    std::fs::create_dir_all(dir).map_err(|source| RenderError::Write {
        file: dir.display().to_string(),
        source,
    })?;
    let mut written = Vec::new();
    let mut save = |image: RgbaImage, name: String| -> Result<(), FigureError> {
        let path = dir.join(name);
        save_png(&image, &path)?;
        written.push(path);
        Ok(())
    };
    for s in run.continuous_streams() {
        for f in [Figure::Latent, Figure::LatentCompare] {
            if f == Figure::LatentCompare
                && run.model.models[run.model.stream(s).expect("a stream")]
                    .as_ref()
                    .is_some_and(|m| m.without_prior_model.is_none())
            {
                continue;
            }
            save(
                render(h, run, f, Some(s), f.size_for(run))?,
                format!("{}-{s}.png", f.name()),
            )?;
        }
    }
    for f in [
        Figure::Bn,
        Figure::Confusion,
        Figure::Affordance,
        Figure::Curves,
    ] {
        match render(h, run, f, None, f.size_for(run)) {
            Ok(image) => save(image, format!("{}.png", f.name()))?,
            Err(FigureError::Missing(_)) => continue,
            Err(e) => return Err(e),
        }
    }
    Ok(written)
}
