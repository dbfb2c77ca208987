//! Fig. 1: a stream's latent space — the two most relevant latent dimensions, the GP's
//! predictive variance as a grey background (darker: more certain), the training points, and
//! the inducing points as red crosses.

use super::plot::{Axes, CATEGORY, CROSS, INK, PAPER, cross, font, legend, mix};
use crate::gplvm::{GplvmModel, Posterior};
use egui::{Align2, Color32, ColorImage, Painter, Rect, TextureOptions, pos2, vec2};
use faer::Mat;

/// Everything the latent figure draws, computed from a model.
#[derive(Clone, Debug)]
pub struct LatentView {
    pub title: String,
    /// The two latent dimensions shown (most relevant first).
    pub dims: [usize; 2],
    pub x: (f64, f64),
    pub y: (f64, f64),
    /// Latent means of the training rows in the two dimensions.
    pub points: Vec<[f64; 2]>,
    /// Category of each point and the category names, when coloured by a discrete stream.
    pub colour_by: Option<(Vec<u32>, Vec<String>)>,
    /// Inducing points in the two dimensions.
    pub inducing: Vec<[f64; 2]>,
    /// log Σ_d predictive variance on a grid × grid lattice, row 0 at the top.
    pub grid: usize,
    pub log_variance: Vec<f64>,
}

impl LatentView {
    /// The view of `model` (GPy's `plot_latent`: the dimensions of largest σ_f²/ℓ², a grid over
    /// the means' range padded 7.5 %, the other dimensions at 0).
    pub fn new(model: &GplvmModel, title: &str, grid: usize) -> Result<LatentView, String> {
        let post = model.posterior().map_err(|e| e.to_string())?;
        Ok(Self::with_posterior(model, &post, title, grid))
    }

    /// As [`Self::new`] with the posterior already built.
    pub fn with_posterior(
        model: &GplvmModel,
        post: &Posterior,
        title: &str,
        grid: usize,
    ) -> LatentView {
        let p = &model.params;
        let q = p.q();
        let mut order: Vec<usize> = (0..q).collect();
        order.sort_by(|&a, &b| p.lengthscales[a].total_cmp(&p.lengthscales[b]));
        let dims = [order[0], *order.get(1).unwrap_or(&order[0])];
        let n = p.n();
        let points: Vec<[f64; 2]> = (0..n)
            .map(|i| [p.x_mean[(i, dims[0])], p.x_mean[(i, dims[1])]])
            .collect();
        let inducing: Vec<[f64; 2]> = (0..p.m())
            .map(|k| [p.z[(k, dims[0])], p.z[(k, dims[1])]])
            .collect();
        let range = |d: usize| {
            let all = points.iter().chain(&inducing).map(|v| v[d]);
            let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
            let pad = 0.075 * (hi - lo).max(1e-9);
            (lo - pad, hi + pad)
        };
        let (x, y) = (range(0), range(1));
        let mut at = Mat::<f64>::zeros(grid * grid, q);
        for r in 0..grid {
            for c in 0..grid {
                let i = r * grid + c;
                at[(i, dims[0])] = x.0 + (c as f64 + 0.5) / grid as f64 * (x.1 - x.0);
                at[(i, dims[1])] = y.1 - (r as f64 + 0.5) / grid as f64 * (y.1 - y.0);
            }
        }
        let pred = post.predict(at.as_ref(), false);
        let d = model.y.ncols() as f64;
        let log_variance = pred
            .variance
            .iter()
            .map(|v| (d * v.max(1e-300)).ln())
            .collect();
        LatentView {
            title: title.into(),
            dims,
            x,
            y,
            points,
            colour_by: None,
            inducing,
            grid,
            log_variance,
        }
    }

    /// Colours the points by a discrete stream (one category per training row).
    pub fn coloured(mut self, categories: Vec<u32>, names: Vec<String>) -> Self {
        self.colour_by = Some((categories, names));
        self
    }

    /// The grey-scale background: low variance dark, high light.
    fn background(&self) -> ColorImage {
        let (lo, hi) = self
            .log_variance
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let pixels = self
            .log_variance
            .iter()
            .map(|&v| Color32::from_gray(grey((v - lo) / (hi - lo).max(1e-12))))
            .collect();
        ColorImage::new([self.grid, self.grid], pixels)
    }
}

/// Grey level of a normalised variance: 60 (certain) to 250 (uncertain).
fn grey(t: f64) -> u8 {
    (60.0 + 190.0 * t.clamp(0.0, 1.0)).round() as u8
}

/// The plot area: room on the right for the colour bar (and the legend).
fn axes(rect: Rect, view: &LatentView) -> Axes {
    let legend_width = if view.colour_by.is_some() { 120.0 } else { 0.0 };
    Axes::inside(rect, 56.0 + legend_width, view.x, view.y)
}

/// Paints the figure into `rect`. The background texture is uploaded through `ctx`.
pub fn paint(ctx: &egui::Context, p: &Painter, rect: Rect, view: &LatentView) {
    p.rect_filled(rect, 0.0, PAPER);
    let axes = axes(rect, view);
    let texture = ctx.load_texture(
        format!("latent-variance-{}", view.title),
        view.background(),
        TextureOptions::NEAREST,
    );
    p.image(
        texture.id(),
        axes.rect,
        Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
        Color32::WHITE,
    );
    for (i, v) in view.points.iter().enumerate() {
        let colour = match &view.colour_by {
            Some((cats, _)) => CATEGORY[cats[i] as usize % CATEGORY.len()],
            None => INK,
        };
        p.circle_filled(axes.to_screen(v[0], v[1]), 1.8, colour);
    }
    for u in &view.inducing {
        cross(p, axes.to_screen(u[0], u[1]), 5.0, CROSS);
    }
    axes.draw(
        p,
        &view.title,
        &format!("latent dimension {}", view.dims[0] + 1),
        &format!("latent dimension {}", view.dims[1] + 1),
    );
    // Colour bar: the variance scale.
    let bar = Rect::from_min_size(
        pos2(axes.rect.right() + 14.0, axes.rect.top()),
        vec2(12.0, axes.rect.height()),
    );
    let steps = 40;
    for s in 0..steps {
        let t0 = s as f32 / steps as f32;
        let cell = Rect::from_min_max(
            pos2(
                bar.left(),
                bar.bottom() - (t0 + 1.0 / steps as f32) * bar.height(),
            ),
            pos2(bar.right(), bar.bottom() - t0 * bar.height()),
        );
        p.rect_filled(cell, 0.0, Color32::from_gray(grey(t0 as f64)));
    }
    p.text(
        bar.right_top() + vec2(2.0, 0.0),
        Align2::LEFT_TOP,
        "high",
        font(10.0),
        INK,
    );
    p.text(
        bar.right_bottom() + vec2(2.0, 0.0),
        Align2::LEFT_BOTTOM,
        "low",
        font(10.0),
        INK,
    );
    p.text(
        pos2(bar.center().x, bar.bottom() + 6.0),
        Align2::CENTER_TOP,
        "variance",
        font(10.0),
        INK,
    );
    if let Some((_, names)) = &view.colour_by {
        let entries: Vec<(String, Color32)> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), CATEGORY[i % CATEGORY.len()]))
            .collect();
        legend(p, pos2(bar.right() + 34.0, axes.rect.top()), &entries);
    }
    let note = format!(
        "{} points · {} inducing points (red crosses)",
        view.points.len(),
        view.inducing.len()
    );
    p.text(
        pos2(axes.rect.center().x, axes.rect.bottom() + 42.0),
        Align2::CENTER_TOP,
        note,
        font(10.0),
        mix(INK, PAPER, 0.35),
    );
}

/// Where the inducing points land on screen for a figure painted into `rect` (for checks).
pub fn inducing_on_screen(rect: Rect, view: &LatentView) -> Vec<egui::Pos2> {
    let axes = axes(rect, view);
    view.inducing
        .iter()
        .map(|u| axes.to_screen(u[0], u[1]))
        .collect()
}
