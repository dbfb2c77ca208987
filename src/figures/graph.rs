//! The learned network: a layered (Sugiyama) layout from `rust-sugiyama`, nodes labelled with
//! the stream's name, group (colour-coded O/A/C/T) and number of states, directed arrows, edge
//! width from bootstrap strength when known, and posterior bars on the nodes when given.

use super::plot::{CATEGORY, INK, PAPER, font, legend, mix};
use crate::bn::Network;
use egui::{Align2, Color32, Painter, Pos2, Rect, Stroke, StrokeKind, pos2, vec2};

/// Node size in layout units (the layout is scaled to the figure).
const NODE: (f64, f64) = (120.0, 44.0);

/// The network laid out.
#[derive(Clone, Debug)]
pub struct GraphView {
    pub title: String,
    pub names: Vec<String>,
    pub groups: Vec<String>,
    pub states: Vec<usize>,
    pub edges: Vec<(usize, usize)>,
    /// Strength in [0, 1] per edge (bootstrap), when known.
    pub strength: Option<Vec<f64>>,
    /// Node centres in layout units, and the layout's extent.
    pub positions: Vec<(f64, f64)>,
    pub extent: (f64, f64),
    /// Posterior per node (drawn as bars), when given.
    pub posteriors: Option<Vec<Vec<f64>>>,
    /// Node size in layout units.
    pub node: (f64, f64),
}

/// Colour of a stream group: O, A, C, T, anything else grey.
pub fn group_colour(group: &str) -> Color32 {
    match group {
        "O" => CATEGORY[0],
        "A" => CATEGORY[1],
        "C" => CATEGORY[3],
        "T" => CATEGORY[2],
        _ => CATEGORY[7],
    }
}

impl GraphView {
    /// Lays out `net`; `groups` per variable.
    pub fn new(net: &Network, groups: &[String], title: &str) -> GraphView {
        Self::with_node(net, groups, title, NODE)
    }

    /// As [`Self::new`] with nodes of `node` layout units (the explorer's are taller, for
    /// legible posterior bars).
    pub fn with_node(net: &Network, groups: &[String], title: &str, node: (f64, f64)) -> GraphView {
        let n = net.vars.len();
        let edges = net.edges();
        let vertices: Vec<(u32, (f64, f64))> = (0..n as u32).map(|v| (v, node)).collect();
        let e32: Vec<(u32, u32)> = edges.iter().map(|&(a, b)| (a as u32, b as u32)).collect();
        let config = rust_sugiyama::configure::Config {
            vertex_spacing: 40.0,
            ..Default::default()
        };
        let layouts = rust_sugiyama::from_vertices_and_edges(&vertices, &e32, &config);
        // Components side by side, each starting at y = 0.
        let mut positions = vec![(0.0, 0.0); n];
        let (mut x0, mut height) = (0.0f64, 0.0f64);
        for (layout, _, _) in &layouts {
            let min_x = layout
                .iter()
                .map(|(_, (x, _))| *x)
                .fold(f64::INFINITY, f64::min);
            let max_x = layout
                .iter()
                .map(|(_, (x, _))| *x)
                .fold(f64::NEG_INFINITY, f64::max);
            let min_y = layout
                .iter()
                .map(|(_, (_, y))| *y)
                .fold(f64::INFINITY, f64::min);
            for &(v, (x, y)) in layout {
                positions[v] = (x0 + x - min_x, y - min_y);
                height = height.max(y - min_y);
            }
            x0 += max_x - min_x + node.0 + 40.0;
        }
        GraphView {
            title: title.into(),
            names: net.vars.iter().map(|v| v.name.clone()).collect(),
            groups: groups.to_vec(),
            states: net.vars.iter().map(|v| v.card()).collect(),
            edges,
            strength: None,
            positions,
            extent: ((x0 - 40.0).max(node.0), height + node.1),
            posteriors: None,
            node,
        }
    }

    /// Node rectangles on screen for a figure painted into `rect`.
    pub fn node_rects(&self, rect: Rect) -> Vec<Rect> {
        let area = Rect::from_min_max(rect.min + vec2(16.0, 40.0), rect.max - vec2(110.0, 16.0));
        let sx = area.width() as f64 / self.extent.0.max(1.0);
        let sy = area.height() as f64 / self.extent.1.max(1.0);
        let s = sx.min(sy).min(1.6);
        let offset = vec2(
            (area.width() - (self.extent.0 * s) as f32) / 2.0,
            (area.height() - (self.extent.1 * s) as f32) / 2.0,
        );
        let size = vec2(
            (self.node.0 * s * 0.92) as f32,
            (self.node.1 * s * 0.92) as f32,
        );
        self.positions
            .iter()
            .map(|&(x, y)| {
                let c = area.min
                    + offset
                    + vec2(
                        ((x + self.node.0 / 2.0) * s) as f32,
                        ((y + self.node.1 / 2.0) * s) as f32,
                    );
                Rect::from_center_size(c, size)
            })
            .collect()
    }
}

/// Where a ray from a rectangle's centre toward `to` leaves it.
fn border_point(r: Rect, to: Pos2) -> Pos2 {
    let d = to - r.center();
    let tx = if d.x.abs() > 1e-6 {
        (r.width() / 2.0) / d.x.abs()
    } else {
        f32::INFINITY
    };
    let ty = if d.y.abs() > 1e-6 {
        (r.height() / 2.0) / d.y.abs()
    } else {
        f32::INFINITY
    };
    r.center() + d * tx.min(ty).min(1.0)
}

/// Paints the network into `rect`.
pub fn paint(p: &Painter, rect: Rect, view: &GraphView) {
    p.rect_filled(rect, 0.0, PAPER);
    let nodes = view.node_rects(rect);
    for (k, &(a, b)) in view.edges.iter().enumerate() {
        let width = view
            .strength
            .as_ref()
            .map_or(1.6, |s| 0.8 + 3.2 * s[k] as f32);
        let from = border_point(nodes[a], nodes[b].center());
        let to = border_point(nodes[b], nodes[a].center());
        let v = to - from;
        let len = v.length().max(1e-3);
        let tip = 10.0f32.min(len * 0.5);
        let dir = v / len;
        let stroke = Stroke::new(width, mix(INK, PAPER, 0.2));
        p.line_segment([from, to - dir * tip * 0.6], stroke);
        let normal = vec2(-dir.y, dir.x);
        p.add(egui::Shape::convex_polygon(
            vec![
                to,
                to - dir * tip + normal * tip * 0.45,
                to - dir * tip - normal * tip * 0.45,
            ],
            stroke.color,
            Stroke::NONE,
        ));
    }
    for (v, r) in nodes.iter().enumerate() {
        let c = group_colour(&view.groups[v]);
        p.rect_filled(*r, 6.0, mix(c, Color32::WHITE, 0.78));
        p.rect_stroke(*r, 6.0, Stroke::new(1.5, c), StrokeKind::Inside);
        let label = format!("{} ({}, {})", view.names[v], view.groups[v], view.states[v]);
        p.text(
            r.center_top() + vec2(0.0, 4.0),
            Align2::CENTER_TOP,
            label,
            font(12.0),
            INK,
        );
        if let Some(post) = view.posteriors.as_ref().map(|ps| &ps[v]) {
            let bars = Rect::from_min_max(
                pos2(r.left() + 6.0, r.center().y + 2.0),
                r.max - vec2(6.0, 5.0),
            );
            let w = bars.width() / post.len().max(1) as f32;
            for (k, &q) in post.iter().enumerate() {
                let h = bars.height() * q as f32;
                let bar = Rect::from_min_max(
                    pos2(bars.left() + k as f32 * w + 0.5, bars.bottom() - h),
                    pos2(bars.left() + (k + 1) as f32 * w - 0.5, bars.bottom()),
                );
                p.rect_filled(bar, 0.0, c);
            }
        }
    }
    let mut groups: Vec<&String> = view.groups.iter().collect();
    groups.sort();
    groups.dedup();
    let entries: Vec<(String, Color32)> = groups
        .iter()
        .map(|g| (format!("group {g}"), group_colour(g)))
        .collect();
    legend(p, pos2(rect.right() - 96.0, rect.top() + 44.0), &entries);
    p.text(
        pos2(rect.center().x, rect.top() + 8.0),
        Align2::CENTER_TOP,
        &view.title,
        font(15.0),
        INK,
    );
}
