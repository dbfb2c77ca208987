//! Training curves: each stream's bound per data point over the optimiser's iterations, and
//! the curve each stream's number of states was chosen from — the criterion J against K,
//! shown as J − max J so every stream's curve peaks at 0, with a ring at the K the network
//! uses (an evidence stream's may be the question's, `states.refine`) — or, for runs with
//! automatic M, the states used against M (the diagonal: every inducing point used).

use super::plot::{Axes, CATEGORY, INK, PAPER, legend};
use egui::{Color32, Painter, Rect, Stroke, pos2};

/// One stream's curves.
#[derive(Clone, Debug)]
pub struct StreamCurves {
    pub name: String,
    /// Bound per point after each iteration.
    pub trace: Vec<f64>,
    /// The choice's curve: (candidate, value), and the candidate chosen.
    pub choice: Vec<(usize, f64)>,
    pub chosen: Option<usize>,
    /// The candidate the model uses, when it may differ from the curve's choice (an evidence
    /// stream's K after `states.refine`): a ring.
    pub used: Option<usize>,
}

/// What the right panel shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// J − max J against K.
    States,
    /// States used against M, with the diagonal.
    AutoM,
    /// The held-out bound per row less the best's, against M.
    HeldOutM,
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad, hi + pad)
}

/// Paints both panels into `rect`.
pub fn paint(p: &Painter, rect: Rect, streams: &[StreamCurves], choice: Choice) {
    p.rect_filled(rect, 0.0, PAPER);
    let (left, right) = rect.split_left_right_at_fraction(0.5);
    let colour = |i: usize| CATEGORY[i % CATEGORY.len()];
    // The bound climbs fast and then slowly: show iterations from the 5th on, so the scale is
    // the end of the climb, not the random start.
    let skip = |t: &Vec<f64>| t.len().min(5);
    let longest = streams.iter().map(|s| s.trace.len()).max().unwrap_or(1) as f64;
    let y = range(
        streams
            .iter()
            .flat_map(|s| s.trace[skip(&s.trace)..].iter().copied()),
    );
    let axes = Axes::inside(left, 0.0, (0.0, longest), y);
    for (i, s) in streams.iter().enumerate() {
        let pts: Vec<_> = s
            .trace
            .iter()
            .enumerate()
            .skip(skip(&s.trace))
            .map(|(k, v)| axes.to_screen(k as f64, *v))
            .collect();
        p.add(egui::Shape::line(pts, Stroke::new(1.5, colour(i))));
    }
    axes.draw(
        p,
        "bound per point while training",
        "iteration",
        "bound / N",
    );

    let x_max = streams
        .iter()
        .flat_map(|s| s.choice.iter().map(|q| q.0))
        .max()
        .unwrap_or(2) as f64;
    let axes = match choice {
        Choice::AutoM => {
            let axes = Axes::inside(right, 110.0, (0.0, x_max + 1.0), (0.0, x_max + 1.0));
            p.line_segment(
                [
                    axes.to_screen(0.0, 0.0),
                    axes.to_screen(x_max + 1.0, x_max + 1.0),
                ],
                Stroke::new(1.0, Color32::from_gray(190)),
            );
            axes
        }
        Choice::States | Choice::HeldOutM => {
            let y = range(streams.iter().flat_map(|s| s.choice.iter().map(|q| q.1)));
            Axes::inside(right, 110.0, (0.0, x_max + 1.0), (y.0, y.1.max(0.0)))
        }
    };
    for (i, s) in streams.iter().enumerate() {
        let pts: Vec<_> = s
            .choice
            .iter()
            .map(|&(x, v)| axes.to_screen(x as f64, v))
            .collect();
        for (q, &(x, _)) in pts.iter().zip(&s.choice) {
            let r = if s.chosen == Some(x) { 5.0 } else { 2.5 };
            p.circle_filled(*q, r, colour(i));
            if s.used == Some(x) {
                p.circle_stroke(*q, 8.0, Stroke::new(1.5, colour(i)));
            }
        }
        p.add(egui::Shape::line(pts, Stroke::new(1.2, colour(i))));
    }
    match choice {
        Choice::AutoM => axes.draw(
            p,
            "automatic M: states used",
            "M (inducing points)",
            "states used",
        ),
        Choice::HeldOutM => axes.draw(
            p,
            "automatic M: held-out bound (the chosen M: large dot)",
            "M (inducing points)",
            "bound − best (nats per row)",
        ),
        Choice::States => axes.draw(
            p,
            "number of states: criterion J (J's choice: large dot; the network's K: ring)",
            "K (states)",
            "J − max J (nats)",
        ),
    }
    let entries: Vec<(String, Color32)> = streams
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.clone(), colour(i)))
        .collect();
    legend(p, pos2(axes.rect.right() + 14.0, axes.rect.top()), &entries);
    let _ = INK;
}
