//! Logging a run to the rerun viewer (the SDK only; the viewer is a separate program): latent
//! points, inducing points and the variance image per stream, the bound as a time series on an
//! `iteration` timeline, the network as graph nodes and edges, the confusion matrices as
//! tensors, and the object meshes with per-vertex heat colours per task.
//!
//! Entity paths: `streams/NAME/latent/{points,inducing,variance}`, `streams/NAME/bound`,
//! `network`, `confusion/{network,baseline}`, `affordance/OBJECT/TASK`.

use crate::bn::Network;
use crate::figures::latent::LatentView;
use crate::figures::render3d::heat_colour;
use crate::grasp::mesh::Mesh;
use crate::pipeline::evaluate::{Affordance, Classification};
use rerun::RecordingStream;
use std::path::PathBuf;

/// Where the log goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Sink {
    /// An `.rrd` file.
    Save(PathBuf),
    /// A viewer started for the purpose (`rerun` must be on the PATH).
    Spawn,
    /// A running viewer, at its gRPC address (default `rerun+http://127.0.0.1:9876/proxy`).
    Connect(Option<String>),
}

impl Sink {
    /// `save FILE`, `spawn` or `connect [ADDR]`, as the `--rerun` flag takes them.
    pub fn parse(words: &[String]) -> Result<Sink, String> {
        match words {
            [mode, file] if mode == "save" => Ok(Sink::Save(PathBuf::from(file))),
            [mode] if mode == "spawn" => Ok(Sink::Spawn),
            [mode] if mode == "connect" => Ok(Sink::Connect(None)),
            [mode, addr] if mode == "connect" => {
                let scheme =
                    addr.starts_with("rerun+http://") || addr.starts_with("rerun+https://");
                if scheme && addr.ends_with("/proxy") {
                    Ok(Sink::Connect(Some(addr.clone())))
                } else {
                    Err(format!(
                        "--rerun connect {addr}: the address is a viewer's gRPC URL, rerun+http://HOST:PORT/proxy (the default: rerun+http://127.0.0.1:9876/proxy)"
                    ))
                }
            }
            _ => Err(format!(
                "--rerun {}: expected 'save FILE.rrd', 'spawn' or 'connect [ADDR]'",
                words.join(" ")
            )),
        }
    }
}

/// Why logging failed.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("rerun: {0}")]
    Stream(#[from] rerun::RecordingStreamError),
    #[error("rerun: {0}")]
    Flush(String),
}

/// A recording.
pub struct Logger {
    rec: RecordingStream,
}

impl Logger {
    /// Opens a recording to `sink`.
    pub fn open(sink: &Sink) -> Result<Logger, LogError> {
        let builder = rerun::RecordingStreamBuilder::new("latentbn");
        let rec = match sink {
            Sink::Save(path) => builder.save(path)?,
            Sink::Spawn => builder.spawn()?,
            Sink::Connect(None) => builder.connect_grpc()?,
            Sink::Connect(Some(addr)) => builder.connect_grpc_opts(addr.clone())?,
        };
        Ok(Logger { rec })
    }

    /// A recording kept in memory (for tests).
    pub fn memory() -> Result<(Logger, rerun::sink::MemorySinkStorage), LogError> {
        let (rec, storage) = rerun::RecordingStreamBuilder::new("latentbn").memory()?;
        Ok((Logger { rec }, storage))
    }

    /// The bound after each iteration, on the `iteration` timeline.
    pub fn bound(&self, stream: &str, trace: &[f64]) -> Result<(), LogError> {
        for (i, v) in trace.iter().enumerate() {
            self.rec.set_time_sequence("iteration", i as i64);
            self.rec.log(
                format!("streams/{stream}/bound"),
                &rerun::Scalars::single(*v),
            )?;
        }
        self.rec.reset_time();
        Ok(())
    }

    /// A stream's latent space: points, inducing points (red), variance image.
    pub fn latent(&self, stream: &str, view: &LatentView) -> Result<(), LogError> {
        let base = format!("streams/{stream}/latent");
        let to = |p: &[f64; 2]| (p[0] as f32, p[1] as f32);
        let mut points = rerun::Points2D::new(view.points.iter().map(to)).with_radii([0.02f32]);
        if let Some((cats, _)) = &view.colour_by {
            points = points.with_colors(cats.iter().map(|&c| {
                let k = crate::figures::plot::CATEGORY
                    [c as usize % crate::figures::plot::CATEGORY.len()];
                rerun::Color::from_rgb(k.r(), k.g(), k.b())
            }));
        }
        self.rec.log(format!("{base}/points"), &points)?;
        self.rec.log(
            format!("{base}/inducing"),
            &rerun::Points2D::new(view.inducing.iter().map(to))
                .with_colors([rerun::Color::from_rgb(220, 0, 0)])
                .with_radii([0.06f32]),
        )?;
        let (lo, hi) = view
            .log_variance
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let bytes: Vec<u8> = view
            .log_variance
            .iter()
            .map(|&v| (255.0 * (v - lo) / (hi - lo).max(1e-12)).round() as u8)
            .collect();
        let g = view.grid as u32;
        self.rec.log(
            format!("{base}/variance"),
            &rerun::Image::from_l8(bytes, [g, g]),
        )?;
        Ok(())
    }

    /// The network: nodes labelled "name (group, states)", directed edges.
    pub fn network(&self, net: &Network, groups: &[String]) -> Result<(), LogError> {
        let ids: Vec<String> = net.vars.iter().map(|v| v.name.clone()).collect();
        let labels: Vec<String> = net
            .vars
            .iter()
            .zip(groups)
            .map(|(v, g)| format!("{} ({g}, {})", v.name, v.card()))
            .collect();
        let colours = groups.iter().map(|g| {
            let c = crate::figures::graph::group_colour(g);
            rerun::Color::from_rgb(c.r(), c.g(), c.b())
        });
        self.rec.log(
            "network",
            &rerun::GraphNodes::new(ids.clone())
                .with_labels(labels)
                .with_colors(colours),
        )?;
        let edges: Vec<(String, String)> = net
            .edges()
            .into_iter()
            .map(|(p, c)| (ids[p].clone(), ids[c].clone()))
            .collect();
        self.rec.log(
            "network",
            &rerun::GraphEdges::new(edges).with_directed_edges(),
        )?;
        Ok(())
    }

    /// Both confusion matrices as tensors (rows true, columns predicted).
    pub fn confusion(&self, c: &Classification) -> Result<(), LogError> {
        for (name, m) in [("network", &c.network), ("baseline", &c.baseline)] {
            let k = m.counts.len() as u64;
            let data: Vec<u32> = m.counts.iter().flatten().map(|&v| v as u32).collect();
            let tensor = rerun::TensorData::new(vec![k, k], rerun::TensorBuffer::U32(data.into()));
            self.rec.log(
                format!("confusion/{name}"),
                &rerun::Tensor::new(tensor).with_dim_names(["true", "predicted"]),
            )?;
        }
        Ok(())
    }

    /// Each object's mesh coloured per vertex by the likelihood of its direction from the
    /// object's centre, per task (normalised across the object's tasks).
    pub fn affordance(&self, a: &Affordance, meshes: &[(String, Mesh)]) -> Result<(), LogError> {
        for (name, mesh) in meshes {
            let Some(o) = a.objects.iter().find(|o| &o.object == name) else {
                continue;
            };
            let top = o.heat_peak();
            let c = mesh.box_centre();
            let positions: Vec<[f32; 3]> = mesh
                .vertices
                .iter()
                .map(|v| [v.x as f32, v.y as f32, v.z as f32])
                .collect();
            let triangles: Vec<[u32; 3]> = mesh.triangles.clone();
            for (task, heat) in a.tasks.iter().zip(&o.heat) {
                let colours = mesh.vertices.iter().map(|v| {
                    let d = [v.x - c.x, v.y - c.y, v.z - c.z];
                    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-12);
                    let nearest = a
                        .directions
                        .iter()
                        .enumerate()
                        .max_by(|x, y| {
                            let dot = |u: &[f64; 3]| (u[0] * d[0] + u[1] * d[1] + u[2] * d[2]) / n;
                            dot(x.1).total_cmp(&dot(y.1))
                        })
                        .map_or(0, |(i, _)| i);
                    let c = heat_colour((heat[nearest] / top) as f32)
                        .map(|x| (x * 255.0).round() as u8);
                    rerun::Color::from_rgb(c[0], c[1], c[2])
                });
                self.rec.log(
                    format!("affordance/{name}/{task}"),
                    &rerun::Mesh3D::new(positions.clone())
                        .with_triangle_indices(triangles.clone())
                        .with_vertex_colors(colours),
                )?;
            }
        }
        Ok(())
    }

    /// Everything of a run.
    pub fn run(&self, figures: &crate::figures::Run<'_>) -> Result<(), LogError> {
        let run = figures;
        for name in figures.continuous_streams() {
            let s = run.model.stream(name).expect("a stream");
            let m = run.model.models[s].as_ref().expect("continuous");
            self.bound(name, &m.gplvm.trace_per_row())?;
            if let Ok(view) = figures.latent_view(s, true) {
                self.latent(name, &view)?;
            }
        }
        let groups: Vec<String> = run.model.streams.iter().map(|s| s.group.clone()).collect();
        self.network(&run.model.network, &groups)?;
        if let Some(c) = &run.evaluation.classification {
            self.confusion(c)?;
        }
        if let (Some(a), Ok(meshes)) = (&run.evaluation.affordance, figures.meshes()) {
            self.affordance(a, &meshes)?;
        }
        Ok(())
    }

    /// Waits until everything is written or sent.
    pub fn flush(&self) -> Result<(), LogError> {
        self.rec
            .flush_blocking()
            .map_err(|e| LogError::Flush(e.to_string()))
    }
}
