//! `latentbn render`: one figure of a trained run as PNG, headless.

use clap::Args;
use latentbn::figures::headless::{Headless, save_png};
use latentbn::figures::{Figure, Run, render};
use latentbn::pipeline::RunDir;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A run directory written by `latentbn run`.
    #[arg(long, value_name = "RUNDIR")]
    model: PathBuf,
    /// latent | latent-compare | bn | confusion | affordance | curves
    #[arg(long, value_name = "NAME", value_parser = parse_figure, required_unless_present = "sweep", conflicts_with = "sweep")]
    figure: Option<Figure>,
    /// Instead of a figure: STREAM retrained warm at each M of `--ms`, their latent spaces side
    /// by side with each M's bound, states, inducing points in use and away from the rows, and
    /// the question's held-out ln p(target | evidence) — the explorer's M sweep as one PNG.
    #[arg(long, value_name = "STREAM")]
    sweep: Option<String>,
    /// The Ms of `--sweep`, comma-separated.
    #[arg(long, value_name = "M,M,…", value_delimiter = ',', default_values_t = latentbn::pipeline::sweep::DEFAULT_MS, requires = "sweep")]
    ms: Vec<usize>,
    /// The stream of a latent figure (default: the first continuous stream).
    #[arg(long, value_name = "NAME")]
    stream: Option<String>,
    /// Size in pixels, e.g. 800x600 (default: the figure's own).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// The run's dataset (colours, meshes); default RUNDIR/data, else the one RUNDIR/run.json names.
    #[arg(long, value_name = "DIR")]
    data: Option<PathBuf>,
    /// Where to write the PNG.
    #[arg(long, value_name = "FILE.png")]
    out: PathBuf,
}

fn parse_figure(s: &str) -> Result<Figure, String> {
    Figure::parse(s).ok_or_else(|| {
        let names: Vec<&str> = Figure::ALL.iter().map(|f| f.name()).collect();
        format!("'{s}' is not a figure ({})", names.join(", "))
    })
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("'{s}' is not WIDTHxHEIGHT with both in 64..=8192");
    let (w, h) = s.split_once('x').ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    if !(64..=8192).contains(&w) || !(64..=8192).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

pub fn run(a: RenderArgs) -> anyhow::Result<()> {
    let dir = RunDir::load(&a.model, a.data.as_deref())?;
    let mut h = Headless::new()?;
    let (image, name) = match (a.figure, &a.sweep) {
        (Some(figure), _) => {
            let run = Run::from(&dir);
            let size = a.size.unwrap_or_else(|| figure.size_for(&run));
            let image = render(&mut h, &run, figure, a.stream.as_deref(), size)?;
            (image, figure.name().to_string())
        }
        (None, Some(stream)) => {
            let image = sweep(&mut h, &dir, stream, &a.ms, a.size.unwrap_or((1500, 960)))?;
            (image, format!("the M sweep of {stream}"))
        }
        (None, None) => unreachable!("clap requires --figure or --sweep"),
    };
    save_png(&image, &a.out)?;
    println!(
        "{name} ({}x{}, {}) -> {}",
        image.width(),
        image.height(),
        h.adapter(),
        a.out.display()
    );
    Ok(())
}

/// The M sweep of `stream`: each M retrained warm from the run's fit, one grid.
fn sweep(
    h: &mut Headless,
    dir: &RunDir,
    stream: &str,
    ms: &[usize],
    (w, hgt): (u32, u32),
) -> anyhow::Result<image::RgbaImage> {
    use latentbn::pipeline::sweep::{feasible, sweep_point};
    let model = &dir.model;
    let (data, _) = dir.data.as_ref().ok_or_else(|| {
        anyhow::anyhow!(
            "{}: the sweep retrains the stream: it needs the run's data (--data)",
            stream
        )
    })?;
    let s = model.stream(stream)?;
    let m = model.models[s].as_ref().ok_or_else(|| {
        anyhow::anyhow!("stream '{stream}' is discrete: it has no inducing points")
    })?;
    let rows = m.gplvm.fitted_rows();
    let ms = feasible(ms, rows);
    anyhow::ensure!(
        !ms.is_empty(),
        "--ms: no M between 2 and the {rows} rows the stream's fit is over"
    );
    let go = |_: latentbn::pipeline::Event<'_>| std::ops::ControlFlow::Continue(());
    let mut points = Vec::with_capacity(ms.len());
    for &m in &ms {
        let t = std::time::Instant::now();
        let p = sweep_point(data, &model.config, model, stream, m, &go, &|| true)?;
        let target = model.target().map(|t| model.streams[t].name.as_str());
        eprintln!(
            "{stream}: {} · {} ({:.1} s)",
            p.title(),
            p.caption(target).replace('\n', " · "),
            t.elapsed().as_secs_f64()
        );
        points.push(p);
    }
    let cells = latentbn::figures::sweep::cells(&points, s, Some(data))?;
    Ok(h.render(w, hgt, |ctx, p, rect| {
        latentbn::figures::sweep::paint(ctx, p, rect, &cells)
    })?)
}
