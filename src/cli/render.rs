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
    #[arg(long, value_name = "NAME", value_parser = parse_figure)]
    figure: Figure,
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
    let run = Run::from(&dir);
    let mut h = Headless::new()?;
    let image = render(
        &mut h,
        &run,
        a.figure,
        a.stream.as_deref(),
        a.size.unwrap_or_else(|| a.figure.size_for(&run)),
    )?;
    save_png(&image, &a.out)?;
    println!(
        "{} ({}x{}, {}) -> {}",
        a.figure.name(),
        image.width(),
        image.height(),
        h.adapter(),
        a.out.display()
    );
    Ok(())
}
