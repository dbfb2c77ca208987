//! The explorer driven headless by egui_kittest: it starts training at once and keeps drawing
//! frames (the latent space moving) while the worker trains; cancel stops it within a second;
//! the M and K sliders and "Retrain" change the inducing points and the network's states; clicking a node and a
//! state changes the posteriors; a failure is a message while the app goes on; snapshots of
//! the main views.

use crate::common::{bin, refused};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use latentbn::app::{Explorer, Settings, Source, Status, View};
use latentbn::grasp::WorldConfig;
use latentbn::pipeline::PipelineConfig;
use std::path::Path;
use std::time::{Duration, Instant};

fn small(dir: &Path) -> Settings {
    let config: PipelineConfig = toml::from_str(crate::common::SMALL).unwrap();
    Settings {
        source: Source::World(WorldConfig {
            models_per_class: 2,
            grasps_per_object: 30,
            ..WorldConfig::default()
        }),
        config,
        workdir: dir.join("world"),
        ..Settings::default()
    }
}

/// A scratch directory without the process id: the status bar shows the data directory, and
/// the snapshots must not change from run to run.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join("latentbn-app-tests").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn harness(settings: Settings) -> Harness<'static, Explorer> {
    harness_of(Explorer::new(settings))
}

fn harness_of(explorer: Explorer) -> Harness<'static, Explorer> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, e: &mut Explorer| e.ui(ui), explorer)
}

/// Steps until the job ends, its run complete (at most `limit`).
fn wait(h: &mut Harness<'_, Explorer>, limit: Duration) {
    step_while(h, limit, Explorer::working);
}

/// Steps while `busy` holds, at most `limit`.
fn step_while(h: &mut Harness<'_, Explorer>, limit: Duration, busy: fn(&Explorer) -> bool) {
    watch_while(h, limit, busy, |_| {});
}

/// Steps while `busy` holds, at most `limit`, handing `each` the harness after every frame.
fn watch_while<'a>(
    h: &mut Harness<'a, Explorer>,
    limit: Duration,
    busy: fn(&Explorer) -> bool,
    mut each: impl FnMut(&Harness<'a, Explorer>),
) {
    let start = Instant::now();
    while busy(h.state()) {
        assert!(start.elapsed() < limit, "the job did not end in {limit:?}");
        h.step();
        each(h);
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Steps until training ends, which it must do without failing.
fn train_to_end(h: &mut Harness<'_, Explorer>) {
    wait(h, Duration::from_secs(180));
    if let Status::Failed(m) = &h.state().status {
        panic!("training failed: {m}");
    }
    h.run();
}

/// The small world trained to the end in a fresh scratch folder `name` (removed by the test
/// when it is done).
fn trained(name: &str) -> (std::path::PathBuf, Harness<'static, Explorer>) {
    let dir = scratch(name);
    let mut h = harness(small(&dir));
    train_to_end(&mut h);
    (dir, h)
}

#[test]
fn trains_in_the_background_while_frames_keep_coming_and_cancel_stops_it() {
    let dir = scratch("app-train");
    let mut h = harness(small(&dir));
    let mut frames = 0;
    let mut saw_live = false;
    watch_while(&mut h, Duration::from_secs(180), Explorer::training, |h| {
        frames += 1;
        saw_live |= h.state().live_view("fcfg").is_some();
    });
    assert!(matches!(h.state().status, Status::Ready), "training failed");
    assert!(frames > 10, "only {frames} frames while training");
    assert!(saw_live, "no intermediate latent state reached the UI");
    h.run();
    h.get_by_label("Retrain").click();
    h.step();
    assert!(h.state().training());
    h.step();
    h.get_by_label("Cancel").click();
    wait(&mut h, Duration::from_secs(1));
    assert!(matches!(h.state().status, Status::Cancelled));
    // The worker itself stops at its next optimiser step.
    let t = Instant::now();
    assert!(
        h.state_mut().shutdown(Duration::from_secs(1)),
        "the worker did not stop"
    );
    assert!(t.elapsed() < Duration::from_secs(1));
    // Closing during training: the jobs end within a second.
    h.run();
    h.get_by_label("Retrain").click();
    h.step();
    assert!(h.state().training());
    let t = Instant::now();
    assert!(h.state_mut().shutdown(Duration::from_secs(1)));
    assert!(t.elapsed() < Duration::from_secs(1));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_m_slider_and_retrain_change_the_red_crosses_and_a_node_state_changes_the_posteriors() {
    let (dir, mut h) = trained("app-tune");
    let stream = h
        .state()
        .settings
        .stream
        .clone()
        .expect("a stream is shown");
    let s = h
        .state()
        .trained
        .as_ref()
        .unwrap()
        .model
        .stream(&stream)
        .unwrap();
    let before = h
        .state()
        .latent
        .view(s, true)
        .expect("drawn")
        .inducing
        .len();
    h.snapshot("app_latent");

    // M: switch off the automatic choice, move the slider, retrain the stream.
    h.get_by_label("choose M automatically").click();
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "M")
        .set_value_accesskit(8.0);
    h.run();
    // K: switch off its choice with the network, fix it at 6.
    h.get_by_label("choose K with the network").click();
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "K")
        .set_value_accesskit(6.0);
    h.run();
    // Q: chosen by ARD (the stream has 3 columns: explored at Q = 3).
    h.get_by_label("by ARD").click();
    h.run();
    // Below the fold of the panel: scrolled to, as a user would.
    h.get_by_label(&format!("Retrain {stream}")).scroll_to_me();
    h.run();
    h.get_by_label(&format!("Retrain {stream}")).click();
    h.step();
    assert!(h.state().training());
    train_to_end(&mut h);
    let after = h
        .state()
        .latent
        .view(s, true)
        .expect("drawn")
        .inducing
        .len();
    assert_ne!(before, 8);
    assert_eq!(after, 8, "the latent view shows {after} red crosses");
    let t = h.state().trained.clone().unwrap();
    assert_eq!(
        t.model.network.vars[s].card(),
        6,
        "the network has the K set"
    );
    let choice = t.model.models[s].as_ref().unwrap().latent_choice.clone();
    let choice = choice.expect("Q chosen by ARD");
    assert_eq!(choice.explored, 3);
    assert!(
        h.query_by_label_contains("ARD of a 3-D fit").is_some(),
        "the relevances are not shown"
    );

    // Evidence: open the network, click the object-class node, pick a class.
    h.get_by_label("Network").scroll_to_me();
    h.run();
    h.get_by_label("Network").click();
    h.run();
    let task = t.model.stream("task").unwrap();
    let p0 = marginal(&mut h, task);
    h.get_by_label("obcl").click();
    h.run();
    h.get_by_label("obcl = glass").click();
    h.run();
    let p1 = marginal(&mut h, task);
    assert!(
        p0.iter().zip(&p1).any(|(a, b)| (a - b).abs() > 1e-3),
        "p(task) did not change: {p0:?} -> {p1:?}"
    );
    // No glass is used as a tool (the tutor's affordances).
    let tool = t.model.state(task, "tool-use").unwrap();
    assert!(p1[tool] < 0.01, "p(tool-use | glass) = {}", p1[tool]);
    h.snapshot("app_network");
    // Soft evidence with every likelihood 0 has probability 0: a message, no crash.
    let states = t.model.network.vars[task].card();
    h.state_mut().network.evidence.insert(
        task,
        latentbn::bn::evidence::Evidence::Virtual(vec![0.0; states]),
    );
    h.state_mut().network.selected = Some(task);
    let e = h.state_mut().posteriors().unwrap();
    let message = e.expect_err("impossible evidence has no posterior");
    h.run();
    assert!(
        h.query_by_label_contains(&message).is_some(),
        "'{message}' is not shown"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A one-column stream keeps every mixture component as a state (`states.one_column`): its
/// K follows the M slider, there is no K choice to switch on, and an edit of M does not fix K.
#[test]
fn a_one_column_streams_k_follows_its_m() {
    let (dir, mut h) = trained("app-one-column");
    h.get_by_label_contains("cvex  (").click();
    h.run();
    assert_eq!(h.state().settings.stream.as_deref(), Some("cvex"));
    assert!(h.query_by_label("choose K with the network").is_none());
    h.get_by_label("choose M automatically").click();
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "M")
        .set_value_accesskit(5.0);
    h.run();
    let o = &h.state().settings.config.streams["cvex"];
    assert_eq!((o.inducing, o.states), (Some(5), None));
    h.get_by_label("Retrain cvex").scroll_to_me();
    h.run();
    h.get_by_label("Retrain cvex").click();
    h.step();
    train_to_end(&mut h);
    let t = h.state().trained.as_ref().unwrap();
    let m = t.model.models[t.model.stream("cvex").unwrap()]
        .as_ref()
        .unwrap();
    assert_eq!((m.gplvm.params.m(), m.k()), (5, 5));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A retrain of one stream after M moved is ready at a glance — its crosses, states, network
/// and Table I — while the comparison without the prior and the discretisers' searches follow
/// in the background (saving waits for them); the complete run is kept, and the next launch
/// reopens it instead of training, unless the configuration changed.
#[test]
fn a_retrain_is_ready_at_a_glance_and_the_next_launch_reopens_the_run() {
    let (dir, mut h) = trained("app-glance");
    let first = h.state().trained.clone().unwrap();
    assert!(first.complete && !first.evaluation.discretisers.is_empty());
    let kept = h.state().settings.kept_run();
    let last = h
        .state()
        .settings
        .last_run
        .clone()
        .expect("the run is remembered");
    assert_eq!(last.dir, kept);
    assert!(kept.join("model.json").is_file() && kept.join("run.json").is_file());

    let stream = "fcfg";
    let s = first.model.stream(stream).unwrap();
    let m = first.model.models[s].as_ref().unwrap().gplvm.params.m() + 2;
    h.state_mut()
        .settings
        .config
        .stream_overrides_mut(stream)
        .inducing = Some(m);
    h.state_mut().retrain_stream(stream);
    // While it fits, the stream's line shows the new M and the inducing points owning rows.
    let mut saw_k = false;
    watch_while(&mut h, Duration::from_secs(120), Explorer::training, |h| {
        if let Some(k) = h.state().live_in_use(stream) {
            assert!((1..=m).contains(&k), "{k} of {m} inducing points in use");
            saw_k |= h
                .query_by_label_contains(&format!("M = {m}, K ≤ {k}, fitting"))
                .is_some();
        }
    });
    assert!(saw_k, "the stream's line never showed K while fitting");
    assert!(
        matches!(h.state().status, Status::Ready),
        "the retrain failed"
    );
    let glance = h.state().trained.clone().unwrap();
    let g = glance.model.models[s].as_ref().unwrap();
    if h.state().completing() {
        // Ready before the comparison: the crosses and the network are there, the rest says
        // it follows, and saving waits.
        assert!(!glance.complete);
        assert!(g.without_prior_model.is_none());
        assert!(glance.evaluation.discretisers.is_empty());
        assert!(glance.evaluation.classification.is_some());
        h.state_mut().settings.view = View::Confusion;
        h.run();
        assert!(
            h.query_by_label_contains("being computed in the background")
                .is_some(),
            "the discretisers' table does not say it follows"
        );
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
        h.run();
        assert!(
            h.query_by_label("Save the run into a directory").is_none(),
            "saving did not wait for the complete run"
        );
    }
    assert_eq!(g.gplvm.params.m(), m);
    wait(&mut h, Duration::from_secs(120));
    let done = h.state().trained.clone().unwrap();
    let d = done.model.models[s].as_ref().unwrap();
    assert!(done.complete && d.without_prior_model.is_some());
    assert_eq!(d.gplvm.params, g.gplvm.params, "completing moved the fit");
    assert_eq!(done.states.columns, glance.states.columns);
    assert!(!done.evaluation.discretisers.is_empty());
    let settings = h.state().settings.clone();
    assert!(h.state_mut().shutdown(Duration::from_secs(5)));
    drop(h);

    // The next launch opens the kept run: the retrained stream as it was, no training.
    let mut h = harness_of(Explorer::resume(settings.clone()));
    match &h.state().status {
        Status::Training { stage, .. } => assert!(
            stage == "reopening the last run" || stage.starts_with("loading"),
            "{stage}"
        ),
        _ => panic!("nothing is being opened"),
    }
    wait(&mut h, Duration::from_secs(60));
    assert!(matches!(h.state().status, Status::Ready));
    assert!(h.state().live_view(stream).is_none());
    let again = h.state().trained.clone().unwrap();
    assert_eq!(again.states.columns, done.states.columns);
    let a = again.model.models[s].as_ref().unwrap();
    assert_eq!(a.gplvm.params.m(), m);
    assert_eq!(h.state().settings.last_run, settings.last_run);
    drop(h);

    // A configuration changed since: trained again.
    let mut changed = settings;
    changed.config.states.count += 1;
    let mut h = harness_of(Explorer::resume(changed));
    match &h.state().status {
        Status::Training { stage, .. } => assert!(
            ["starting", "grasp world", "streams"].contains(&stage.as_str()),
            "{stage}"
        ),
        _ => panic!("not training"),
    }
    assert!(h.state_mut().shutdown(Duration::from_secs(5)));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The M sweep: *Sweep M* fits the stream at each M of the sweep on a worker of its own, the
/// grid fills as they come, and taking one makes its run the explorer's, the stream's M set.
#[test]
fn an_m_sweep_fills_its_grid_and_one_is_taken() {
    use latentbn::pipeline::sweep::{DEFAULT_MS, feasible};
    let (dir, mut h) = trained("app-sweep");
    h.get_by_label_contains("fcfg  (").click();
    h.run();
    // The button sits below the fold of an 800-pixel window: scrolled to, as a user would.
    h.get_by_label("Sweep M").scroll_to_me();
    h.run();
    h.get_by_label("Sweep M").click();
    h.run();
    assert_eq!(h.state().settings.view, View::Sweep);
    let start = Instant::now();
    while h.state().sweep.as_ref().is_some_and(|s| s.running()) {
        assert!(
            start.elapsed() < Duration::from_secs(180),
            "the sweep did not end"
        );
        h.step();
        std::thread::sleep(Duration::from_millis(10));
    }
    h.run();
    let t = h.state().trained.clone().unwrap();
    let s = t.model.stream("fcfg").unwrap();
    let rows = t.model.models[s].as_ref().unwrap().gplvm.fitted_rows();
    let sweep = h.state().sweep.as_ref().unwrap();
    assert!(sweep.failed.is_none(), "{:?}", sweep.failed);
    let ms: Vec<usize> = sweep.done.iter().map(|d| d.m).collect();
    assert_eq!(ms, feasible(&DEFAULT_MS, rows));
    for d in &sweep.done {
        let m = d.model.models[s].as_ref().unwrap();
        assert_eq!(m.gplvm.params.m(), d.m);
        assert!(d.cell.caption.contains("/row"), "{}", d.cell.caption);
    }
    let taken = sweep.done[1].model.clone();
    let m = sweep.done[1].m;
    h.state_mut().take_swept(m);
    wait(&mut h, Duration::from_secs(120));
    let now = h.state().trained.clone().unwrap();
    assert!(now.complete);
    assert_eq!(h.state().settings.config.streams["fcfg"].inducing, Some(m));
    assert_eq!(
        now.model.models[s].as_ref().unwrap().gplvm.params,
        taken.models[s].as_ref().unwrap().gplvm.params
    );
    assert_eq!(now.model.network.parents, taken.network.parents);
    assert_eq!(h.state().settings.view, View::Latent);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The posterior bars of stream `v` as the network view has them.
fn marginal(h: &mut Harness<'_, Explorer>, v: usize) -> Vec<f64> {
    h.state_mut().posteriors().unwrap().unwrap()[v].clone()
}

/// A stored "colour by none" (say from data without a discrete stream) does not leave another
/// data set's points black: the explorer colours by the data's question's target.
#[test]
fn other_data_is_coloured_by_its_own_target() {
    let settings = Settings {
        source: Source::Directory(crate::common::fixture("real/mfeat")),
        config: toml::from_str(crate::common::SMALL).unwrap(),
        workdir: scratch("app-colour"),
        colour_by: None,
        ..Settings::default()
    };
    let mut h = harness(settings);
    train_to_end(&mut h);
    assert_eq!(h.state().settings.colour_by.as_deref(), Some("digit"));
}

#[test]
fn results_views_and_the_3d_cell() {
    let (dir, mut h) = trained("app-results");
    h.get_by_label("Table I").click();
    h.run();
    // Below the matrices, the discretisers under the same search, one row each.
    h.get_by_label("Discretisers under the same search");
    let t = h.state().trained.clone().unwrap();
    assert_eq!(t.evaluation.discretisers.len(), 5);
    for d in &t.evaluation.discretisers {
        h.get_by_label(&d.name);
    }
    h.snapshot("app_table1");
    h.get_by_label("Affordances").click();
    h.run();
    h.snapshot("app_affordance");
    let t = h.state().trained.clone().unwrap();
    let first = t.affordance.as_ref().unwrap().rows[0].0.clone();
    h.get_by_label(&format!("{first} / pouring")).click();
    h.run();
    assert!(h.state().affordance.open_cell().is_some());
    assert_eq!(h.state().settings.view, View::Affordance);
    h.get_by_label("Back to the grid").click();
    h.run();
    assert!(h.state().affordance.open_cell().is_none());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_failing_job_is_a_message_and_the_app_goes_on() {
    let dir = scratch("app-fail");
    let mut settings = small(&dir);
    settings.source = Source::Directory(dir.join("no-such-data"));
    let mut h = harness(settings);
    wait(&mut h, Duration::from_secs(10));
    let Status::Failed(m) = &h.state().status else {
        panic!("the missing directory did not fail");
    };
    assert!(m.contains("no-such-data"), "{m}");
    h.run();
    let shown = h.query_by_label_contains("failed: ").is_some();
    assert!(shown, "the failure is not on screen");
    // A panic inside a job is a message too.
    h.state_mut()
        .run_job("injected", |_| panic!("injected failure in training"));
    wait(&mut h, Duration::from_secs(10));
    let Status::Failed(m) = &h.state().status else {
        panic!("the panic was not reported");
    };
    assert!(m.contains("panicked: injected failure"), "{m}");
    h.run();
    assert!(h.query_by_label_contains("injected failure").is_some());
    // The app goes on: train the built-in world instead.
    h.state_mut().settings.source = small(&dir).source;
    h.get_by_label("Retrain").click();
    h.step();
    assert!(h.state().training());
    train_to_end(&mut h);
    assert!(h.state().trained.is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Steps until the file job ends; its message.
fn file_job(h: &mut Harness<'_, Explorer>) -> (String, bool) {
    step_while(h, Duration::from_secs(60), Explorer::busy_with_files);
    h.state().message.clone().expect("a message")
}

#[test]
fn save_load_and_export_from_the_file_menu() {
    use latentbn::app::files::Purpose;
    let (dir, mut h) = trained("app-files");
    let before = h.state().trained.clone().unwrap();
    // Ctrl+S opens the dialog on the folder last used; Save confirms.
    h.state_mut().settings.run_dir = dir.join("saved");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run();
    assert!(h.query_by_label("Save the run into a directory").is_some());
    h.get_by_label("Save").click();
    h.run();
    assert!(h.query_by_label("Save the run into a directory").is_none());
    let (m, failed) = file_job(&mut h);
    assert!(!failed, "{m}");
    assert!(
        dir.join("saved/model.json").is_file() && dir.join("saved/data/streams.json").is_file()
    );
    // With the network for other tools, as `latentbn run` writes it.
    let saved = latentbn::bn::bif::read_bif(&dir.join("saved/network.bif")).unwrap();
    let t = h.state().trained.clone().unwrap();
    assert_eq!(
        (&saved.parents, &saved.cpts),
        (&t.model.network.parents, &t.model.network.cpts)
    );
    assert!(dir.join("saved/network.graphml").is_file());
    // The saved run is what `latentbn infer` reads.
    let out = bin()
        .args(["infer", "--model"])
        .arg(dir.join("saved"))
        .args(["--evidence", "obcl=glass", "--target", "task", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Loading it back gives the same model.
    h.state_mut().chosen(Purpose::LoadRun, dir.join("saved"));
    h.step();
    train_to_end(&mut h);
    let after = h.state().trained.clone().unwrap();
    assert!(!std::sync::Arc::ptr_eq(&before, &after));
    let task = after.model.stream("task").unwrap();
    let obcl = after.model.stream("obcl").unwrap();
    let glass = after.model.state(obcl, "glass").unwrap();
    let ev = [(obcl, latentbn::bn::evidence::Evidence::Hard(glass))];
    assert_eq!(
        before.model.posterior(&ev, task).unwrap(),
        after.model.posterior(&ev, task).unwrap()
    );
    // A directory without a run is a message, and the loaded run stays.
    h.state_mut()
        .chosen(Purpose::LoadRun, dir.join("nothing-here"));
    h.step();
    wait(&mut h, Duration::from_secs(10));
    assert!(matches!(&h.state().status, Status::Failed(m) if m.contains("nothing-here")));
    assert!(h.state().trained.is_some());
    // Rerun: log the run into an .rrd file from the menu bar.
    #[cfg(feature = "rerun")]
    {
        let rrd = dir.join("run.rrd");
        h.state_mut().settings.rerun = true;
        h.state_mut().settings.rerun_sink = format!("save {}", rrd.display());
        h.run();
        h.get_by_label("Log now").click();
        h.run();
        let (m, failed) = file_job(&mut h);
        assert!(!failed && m == "logged to rerun", "{m}");
        assert!(std::fs::metadata(&rrd).unwrap().len() > 1000);
        h.state_mut().settings.rerun_sink = "upload x".into();
        h.run();
        h.get_by_label("Log now").click();
        h.run();
        let (m, failed) = file_job(&mut h);
        assert!(failed && m.contains("upload"), "{m}");
        h.state_mut().settings.rerun = false;
    }
    // Export: every figure.
    h.state_mut()
        .chosen(Purpose::ExportAll, dir.join("figures"));
    let (m, failed) = file_job(&mut h);
    assert!(!failed, "{m}");
    let pngs = std::fs::read_dir(dir.join("figures")).unwrap().count();
    assert!(m.contains(&format!("{pngs} figures")), "{m}");
    assert!(pngs >= 10, "{pngs} figures");
    // Export: the figure in view (Table I).
    h.state_mut().settings.view = View::Confusion;
    h.state_mut().chosen(Purpose::ExportFigure, dir.join("one"));
    let (m, failed) = file_job(&mut h);
    assert!(!failed && m.ends_with("confusion.png"), "{m}");
    assert!(dir.join("one/confusion.png").is_file());
    // Open data: the world the app wrote, as a dataset directory; it trains on it.
    h.state_mut().chosen(Purpose::OpenData, dir.join("world"));
    h.step();
    assert!(h.state().training());
    train_to_end(&mut h);
    let t = h.state().trained.clone().unwrap();
    assert_eq!(t.data_dir, dir.join("world"));
    assert_eq!(
        h.state().settings.source,
        Source::Directory(dir.join("world"))
    );
    // A run saved without its data names it (run.json): loaded while other data is open (a
    // stream renamed), it opens with its own; without run.json the open data is refused.
    let bare = dir.join("bare");
    latentbn::app::files::save_run(&t, &bare, false).unwrap();
    assert!(!bare.join("data").exists());
    let renamed = dir.join("renamed");
    latentbn::fsutil::copy_dir(&dir.join("world"), &renamed).unwrap();
    let manifest = renamed.join("streams.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    std::fs::write(&manifest, text.replace("\"size\"", "\"extent\"")).unwrap();
    h.state_mut().open_data(renamed.clone());
    h.step();
    train_to_end(&mut h);
    h.state_mut().chosen(Purpose::LoadRun, bare.clone());
    h.step();
    wait(&mut h, Duration::from_secs(10));
    if let Status::Failed(m) = &h.state().status {
        panic!("the run did not load with its own data: {m}");
    }
    assert!(matches!(h.state().status, Status::Ready));
    let world = std::fs::canonicalize(dir.join("world")).unwrap();
    assert_eq!(h.state().trained.as_ref().unwrap().data_dir, world);
    h.state_mut().open_data(renamed.clone());
    h.step();
    train_to_end(&mut h);
    std::fs::remove_file(bare.join("run.json")).unwrap();
    h.state_mut().chosen(Purpose::LoadRun, bare.clone());
    h.step();
    wait(&mut h, Duration::from_secs(10));
    assert!(
        matches!(&h.state().status, Status::Failed(m) if m.contains("not the data of the model in")),
        "a mismatched run was loaded"
    );
    assert_eq!(h.state().trained.as_ref().unwrap().data_dir, renamed);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Without a display (Linux, BSD) the explorer says so and how to work headless, in one line
/// and exit 2, instead of a winit error (`latentbn` alone opens the explorer).
#[cfg(all(unix, not(target_os = "macos")))]
#[test]
fn without_a_display_the_explorer_points_to_the_headless_commands() {
    // Its own settings folder, so that no stored settings of the machine's user add a line.
    let config = crate::common::scratch("app-no-display");
    for args in [&[][..], &["app", "--fresh"][..]] {
        let out = bin()
            .args(args)
            .env("XDG_CONFIG_HOME", &config)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .env_remove("WAYLAND_SOCKET")
            .output()
            .unwrap();
        let err = refused(&out, "no display: the explorer needs a window");
        assert!(err.contains("latentbn run --out run"), "{err}");
    }
}

/// `latentbn app DIR` checks DIR before opening a window: a directory that is neither a
/// dataset nor a run, or a dataset with a problem, is one line and exit 2.
#[test]
fn the_explorer_refuses_a_directory_it_cannot_open() {
    let dir = crate::common::scratch("app-dir");
    std::fs::create_dir_all(&dir).unwrap();
    let out = bin().args(["app", "--fresh"]).arg(&dir).output().unwrap();
    refused(
        &out,
        "neither a dataset directory (streams.json) nor a run directory (model.json)",
    );
    std::fs::write(dir.join("streams.json"), "{\"format\": 1}").unwrap();
    let out = bin().args(["app", "--fresh"]).arg(&dir).output().unwrap();
    refused(&out, "streams.json:1:");
    let _ = std::fs::remove_dir_all(&dir);
}
