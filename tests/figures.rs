//! Every figure rendered headless from a small run (software adapter), with checks that would
//! catch a blank or wrong figure: red crosses where the inducing points project, confusion
//! cells coloured by their row share, nodes in their group colour, spheres with heat colours;
//! `latentbn render` as a user calls it; `run` exporting every figure.

use crate::common::{bin, refused, scratch, small_config, small_run, small_world};
use egui::{Rect, pos2, vec2};
use image::RgbaImage;
use latentbn::figures::confusion::{ConfusionView, cell_colour};
use latentbn::figures::graph::{GraphView, group_colour};
use latentbn::figures::headless::Headless;
use latentbn::figures::latent::inducing_on_screen;
use latentbn::figures::{Figure, Run, export_all, render};

fn near(image: &RgbaImage, at: egui::Pos2, radius: i32, f: impl Fn([u8; 4]) -> bool) -> bool {
    (-radius..=radius).any(|dx| {
        (-radius..=radius).any(|dy| {
            let (x, y) = (at.x.round() as i32 + dx, at.y.round() as i32 + dy);
            x >= 0
                && y >= 0
                && (x as u32) < image.width()
                && (y as u32) < image.height()
                && f(image.get_pixel(x as u32, y as u32).0)
        })
    })
}

fn not_blank(image: &RgbaImage) -> usize {
    image
        .pixels()
        .filter(|p| p.0[..3] != [255, 255, 255])
        .count()
}

fn close(a: [u8; 4], b: egui::Color32, tol: i32) -> bool {
    (a[0] as i32 - b.r() as i32).abs() <= tol
        && (a[1] as i32 - b.g() as i32).abs() <= tol
        && (a[2] as i32 - b.b() as i32).abs() <= tol
}

#[test]
fn every_figure_renders_and_shows_what_it_should() {
    let dir = scratch("figures");
    let (data, model, evaluation) = small_run(&dir);
    let data_dir = dir.join("data");
    let run = Run {
        model: &model,
        evaluation: &evaluation,
        data: Some((&data, data_dir.as_path())),
    };
    let mut h = Headless::new().expect("a graphics adapter (mesa-vulkan-drivers)");

    // Latent: a red cross at every inducing point's projected position.
    let s = model.stream("fcfg").unwrap();
    let view = run.latent_view(s, true).unwrap();
    let (w, hh) = Figure::Latent.default_size();
    let image = render(&mut h, &run, Figure::Latent, Some("fcfg"), (w, hh)).unwrap();
    assert_eq!((image.width(), image.height()), (w, hh));
    let rect = Rect::from_min_size(pos2(0.0, 0.0), vec2(w as f32, hh as f32));
    for at in inducing_on_screen(rect, &view) {
        assert!(
            near(&image, at, 2, |p| p[0] > 180 && p[1] < 90 && p[2] < 90),
            "no red cross at {at:?}"
        );
    }
    // The background is grey (the variance), not white, inside the axes.
    let grey = image
        .pixels()
        .filter(|p| p.0[0] == p.0[1] && p.0[1] == p.0[2] && p.0[0] < 250 && p.0[0] > 50)
        .count();
    assert!(grey > (w * hh / 4) as usize, "{grey} grey pixels");
    egui_kittest::image_snapshot(&image, "figure_latent_fcfg");

    // Confusion: each cell's corner has the colour of its row share.
    let c = evaluation.classification.as_ref().unwrap();
    let cv = ConfusionView {
        title: String::new(),
        classes: c.classes.clone(),
        counts: c.network.counts.clone(),
    };
    let (w, hh) = Figure::Confusion.default_size();
    let image = render(&mut h, &run, Figure::Confusion, None, (w, hh)).unwrap();
    let left = Rect::from_min_size(pos2(0.0, 0.0), vec2(w as f32 / 2.0, hh as f32));
    let k = cv.classes.len();
    for (t, cell) in cv.cells(left).iter().enumerate() {
        let (i, j) = (t / k, t % k);
        let n = cv.counts[i].iter().sum::<usize>().max(1);
        let share = cv.counts[i][j] as f32 / n as f32;
        let corner = cell.min + vec2(4.0, 4.0);
        assert!(
            near(&image, corner, 0, |p| close(p, cell_colour(share), 3)),
            "cell ({i},{j}) at {corner:?}: {:?} vs {:?}",
            image.get_pixel(corner.x as u32, corner.y as u32),
            cell_colour(share)
        );
        assert!(cv.cell_text(i, j).starts_with(&cv.counts[i][j].to_string()));
    }
    egui_kittest::image_snapshot(&image, "figure_confusion");

    // Network: every node's border in its group's colour.
    let groups: Vec<String> = model.streams.iter().map(|s| s.group.clone()).collect();
    let gv = GraphView::new(&model.network, &groups, "");
    let (w, hh) = Figure::Bn.default_size();
    let image = render(&mut h, &run, Figure::Bn, None, (w, hh)).unwrap();
    let rect = Rect::from_min_size(pos2(0.0, 0.0), vec2(w as f32, hh as f32));
    for (v, r) in gv.node_rects(rect).iter().enumerate() {
        let at = pos2(r.left() + 0.8, r.center().y);
        assert!(
            near(&image, at, 1, |p| close(p, group_colour(&groups[v]), 40)),
            "node {v} at {at:?}"
        );
    }
    egui_kittest::image_snapshot(&image, "figure_bn");

    // Affordance: spheres with heat colours (not grey, not white) in every cell.
    let image = render(
        &mut h,
        &run,
        Figure::Affordance,
        None,
        Figure::Affordance.default_size(),
    )
    .unwrap();
    let warm = image
        .pixels()
        .filter(|p| p.0[0] as i32 - p.0[2] as i32 > 60)
        .count();
    assert!(warm > 5_000, "{warm} heat-coloured pixels");
    egui_kittest::image_snapshot(&image, "figure_affordance");
    let image = render(
        &mut h,
        &run,
        Figure::Curves,
        None,
        Figure::Curves.default_size(),
    )
    .unwrap();
    assert!(not_blank(&image) > 5_000);
    egui_kittest::image_snapshot(&image, "figure_curves");

    // All of them into a directory.
    let written = export_all(&mut h, &run, &dir.join("figures")).unwrap();
    assert_eq!(written.len(), 2 * 9 + 4);
    for p in &written {
        let image = image::open(p).unwrap().to_rgba8();
        assert!(not_blank(&image) > 2_000, "{} is nearly blank", p.display());
    }
}

#[test]
fn render_from_the_command_line_and_its_errors() {
    let dir = scratch("render-cli");
    small_world(&dir.join("data"));
    let config = small_config(&dir);
    let out = dir.join("run");
    let r = bin()
        .args(["run", "--no-figures", "--data"])
        .arg(dir.join("data"))
        .arg("--out")
        .arg(&out)
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // The run names its data (run.json), so it opens with it from anywhere.
    let opened = latentbn::pipeline::RunDir::load(&out, None).unwrap();
    let (_, data_dir) = opened.data.expect("the run's data");
    assert_eq!(data_dir, std::fs::canonicalize(dir.join("data")).unwrap());
    let png = dir.join("bn.png");
    let r = bin()
        .args(["render", "--model"])
        .arg(&out)
        .args(["--figure", "bn", "--size", "640x400", "--data"])
        .arg(dir.join("data"))
        .arg("--out")
        .arg(&png)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let image = image::open(&png).unwrap();
    assert_eq!((image.width(), image.height()), (640, 400));
    let bad = [
        (vec!["--figure", "pie"], "'pie' is not a figure"),
        (
            vec!["--figure", "latent", "--size", "10x10"],
            "'10x10' is not WIDTHxHEIGHT",
        ),
        (
            vec!["--figure", "latent", "--stream", "task"],
            "stream 'task' is discrete",
        ),
        (
            vec!["--figure", "latent", "--stream", "nope"],
            "no stream is called 'nope'",
        ),
    ];
    // Data that is not the model's: refused, naming it.
    let other = dir.join("other");
    let r = bin()
        .args([
            "streams",
            "generate",
            "--streams",
            "3",
            "--rows",
            "60",
            "--out",
        ])
        .arg(&other)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let other_arg = other.display().to_string();
    let bad = bad.into_iter().chain([(
        vec!["--figure", "bn", "--data", other_arg.as_str()],
        "not the data of the model in",
    )]);
    for (args, needle) in bad {
        let target = dir.join("bad.png");
        let r = bin()
            .args(["render", "--model"])
            .arg(&out)
            .args(&args)
            .arg("--out")
            .arg(&target)
            .output()
            .unwrap();
        refused(&r, needle);
        assert!(!target.exists());
    }
}
