//! The learned network: a layered (Sugiyama) layout from `rust-sugiyama`, nodes labelled with
//! the stream's name, group (colour-coded O/A/C/T) and number of states, directed arrows, edge
//! width from bootstrap strength when known, and posterior bars on the nodes when given.

use super::plot::{CATEGORY, INK, PAPER, font, legend, mix};
use crate::bn::Network;
use egui::{Align2, Color32, Painter, Pos2, Rect, Stroke, StrokeKind, pos2, vec2};

/// Node size in layout units (the layout is scaled to the figure).
const NODE: (f64, f64) = (120.0, 44.0);

/// Width over height the components are packed for (the figure's default 1100×640).
const ASPECT: f64 = 1.7;

/// The smallest scale of layout units to pixels at which a node's label stays legible (9 px
/// type in a 100×36 px node); a figure sized by [`GraphView::figure_size`] keeps at least it.
const MIN_SCALE: f64 = 0.75;

/// Insets of the graph area inside the figure: left and top (the title), right (the legend) and
/// bottom.
const INSET_MIN: (f32, f32) = (16.0, 40.0);
const INSET_MAX: (f32, f32) = (110.0, 16.0);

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
        // Components, largest first, packed into shelves: left to right until a shelf is as wide as the figure's aspect asks of the total area, then
        // a new shelf below — one row of 40 components would shrink every node to a dot.
        let boxes: Vec<(f64, f64, f64, f64)> = layouts
            .iter()
            .map(|(layout, _, _)| {
                let xs = layout.iter().map(|(_, (x, _))| *x);
                let ys = layout.iter().map(|(_, (_, y))| *y);
                let (min_x, max_x) = (
                    xs.clone().fold(f64::INFINITY, f64::min),
                    xs.fold(f64::NEG_INFINITY, f64::max),
                );
                let (min_y, max_y) = (
                    ys.clone().fold(f64::INFINITY, f64::min),
                    ys.fold(f64::NEG_INFINITY, f64::max),
                );
                (min_x, min_y, max_x - min_x + node.0, max_y - min_y + node.1)
            })
            .collect();
        let gap = 40.0;
        let area: f64 = boxes.iter().map(|b| (b.2 + gap) * (b.3 + gap)).sum();
        let widest = boxes.iter().map(|b| b.2).fold(node.0, f64::max);
        let shelf_width = widest.max((area * ASPECT).sqrt());
        let mut positions = vec![(0.0, 0.0); n];
        let (mut x0, mut y0, mut shelf_height, mut width) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut order: Vec<usize> = (0..layouts.len()).collect();
        order.sort_by_key(|&c| std::cmp::Reverse(layouts[c].0.len()));
        for c in order {
            let (layout, (min_x, min_y, w, h)) = (&layouts[c].0, boxes[c]);
            if x0 > 0.0 && x0 + w > shelf_width {
                (x0, y0) = (0.0, y0 + shelf_height + gap);
                shelf_height = 0.0;
            }
            for &(v, (x, y)) in layout.iter() {
                positions[v] = (x0 + x - min_x, y0 + y - min_y);
            }
            width = width.max(x0 + w);
            shelf_height = shelf_height.max(h);
            x0 += w + gap;
        }
        GraphView {
            title: title.into(),
            names: net.vars.iter().map(|v| v.name.clone()).collect(),
            groups: groups.to_vec(),
            states: net.vars.iter().map(|v| v.card()).collect(),
            edges,
            strength: None,
            positions,
            extent: (width.max(node.0), y0 + shelf_height.max(node.1)),
            posteriors: None,
            node,
        }
    }

    /// The figure size (pixels) that shows this graph at least at `MIN_SCALE`: `default`, grown
    /// where the graph needs more room.
    pub fn figure_size(&self, default: (u32, u32)) -> (u32, u32) {
        let need = |extent: f64, margin: f32| (extent * MIN_SCALE).ceil() as u32 + margin as u32;
        (
            default
                .0
                .max(need(self.extent.0, INSET_MIN.0 + INSET_MAX.0)),
            default
                .1
                .max(need(self.extent.1, INSET_MIN.1 + INSET_MAX.1)),
        )
    }

    /// Node rectangles on screen for a figure painted into `rect`.
    pub fn node_rects(&self, rect: Rect) -> Vec<Rect> {
        let area = Rect::from_min_max(
            rect.min + vec2(INSET_MIN.0, INSET_MIN.1),
            rect.max - vec2(INSET_MAX.0, INSET_MAX.1),
        );
        // Layout units to pixels.
        let s = (area.width() as f64 / self.extent.0.max(1.0))
            .min(area.height() as f64 / self.extent.1.max(1.0))
            .min(1.6);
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

/// Clearance between a routed edge and a box it goes round, in pixels.
const CLEARANCE: f32 = 8.0;

/// Most detours one edge takes (each goes round one box).
const MAX_DETOURS: usize = 6;

/// The path of an edge from `from` to `to` round the boxes `others`. Nodes are painted over the
/// edges, so a straight edge under a third node would be hidden there and read as two edges
/// through that node; where a segment would cross a box, it goes round the box's nearer side
/// instead — beside it for an edge that runs mostly down (between layers), over or under it for
/// one that runs across.
fn route(from: Pos2, to: Pos2, others: &[Rect]) -> Vec<Pos2> {
    let mut path = vec![from, to];
    let mut i = 0;
    let mut detours = 0;
    while i + 1 < path.len() && detours < MAX_DETOURS {
        let (a, b) = (path[i], path[i + 1]);
        let hit = others
            .iter()
            .filter_map(|r| entry(*r, a, b).map(|t| (t, *r)))
            .min_by(|x, y| x.0.total_cmp(&y.0));
        let Some((_, r)) = hit else {
            i += 1;
            continue;
        };
        // Beside the box for a segment that runs mostly down, over or under it for one that
        // runs across: the second is the first with x and y swapped.
        let d = b - a;
        let [first, second] = if d.y.abs() >= d.x.abs() {
            beside(a, b, r)
        } else {
            let swap = |p: Pos2| pos2(p.y, p.x);
            let r = Rect::from_min_max(swap(r.min), swap(r.max));
            beside(swap(a), swap(b), r).map(swap)
        };
        path.splice(i + 1..i + 1, [first, second]);
        detours += 1;
    }
    path
}

/// The two corners of a detour beside `r` for the segment from `a` to `b`, which runs mostly
/// down or up: on the side where the segment crosses the box's middle, `CLEARANCE` out, at the
/// box's near and far edge along the segment.
fn beside(a: Pos2, b: Pos2, r: Rect) -> [Pos2; 2] {
    let d = b - a;
    let at = a.x + d.x * ((r.center().y - a.y) / d.y);
    let x = if at < r.center().x {
        r.left() - CLEARANCE
    } else {
        r.right() + CLEARANCE
    };
    let (near, far) = if d.y > 0.0 {
        (r.top(), r.bottom())
    } else {
        (r.bottom(), r.top())
    };
    [pos2(x, near), pos2(x, far)]
}

/// Where the segment from `a` to `b` enters `r` (its parameter in [0, 1]), if it meets `r`
/// (Liang–Barsky clipping).
fn entry(r: Rect, a: Pos2, b: Pos2) -> Option<f32> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (p, q) in [
        (-d.x, a.x - r.left()),
        (d.x, r.right() - a.x),
        (-d.y, a.y - r.top()),
        (d.y, r.bottom() - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 < t1).then_some(t0)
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
        let others: Vec<Rect> = (0..nodes.len())
            .filter(|&v| v != a && v != b)
            .map(|v| nodes[v])
            .collect();
        let path = route(from, to, &others);
        let last = path[path.len() - 2];
        let v = to - last;
        let len = v.length().max(1e-3);
        let tip = 10.0f32.min(len * 0.5);
        let dir = v / len;
        let stroke = Stroke::new(width, mix(INK, PAPER, 0.2));
        let mut line = path;
        *line.last_mut().expect("two points") = to - dir * tip * 0.6;
        p.add(egui::Shape::line(line, stroke));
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
        // 12 px type, smaller where the label would overflow its node (a glyph is about 0.58
        // of the type size wide), never below 8 px.
        let fit = 0.9 * r.width() / (0.58 * label.chars().count().max(1) as f32);
        p.text(
            r.center_top() + vec2(0.0, 4.0),
            Align2::CENTER_TOP,
            label,
            font(fit.clamp(8.0, 12.0)),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bn::Variable;

    /// An edge whose straight line would pass under a third node goes round it, ends where it
    /// started and stopped, and crosses no box; one with nothing in the way stays straight.
    #[test]
    fn edges_go_round_the_nodes_in_their_way() {
        let boxes = [
            Rect::from_center_size(pos2(100.0, 100.0), vec2(80.0, 30.0)),
            Rect::from_center_size(pos2(300.0, 160.0), vec2(80.0, 30.0)),
        ];
        let crosses = |path: &[Pos2]| {
            path.windows(2)
                .any(|w| boxes.iter().any(|r| entry(*r, w[0], w[1]).is_some()))
        };
        // Down through the first box, across through the second.
        for (from, to) in [
            (pos2(110.0, 20.0), pos2(95.0, 200.0)),
            (pos2(200.0, 150.0), pos2(420.0, 170.0)),
        ] {
            assert!(crosses(&[from, to]));
            let path = route(from, to, &boxes);
            assert!(path.len() > 2, "{path:?}");
            assert_eq!((path[0], *path.last().unwrap()), (from, to));
            assert!(!crosses(&path), "{path:?}");
        }
        let clear = route(pos2(0.0, 0.0), pos2(0.0, 300.0), &boxes);
        assert_eq!(clear.len(), 2);
    }

    /// `n` binary variables, variable i + 1 a child of i for i < `chain`.
    fn network(n: usize, chain: usize) -> Network {
        Network {
            name: "t".into(),
            vars: (0..n)
                .map(|i| Variable {
                    name: format!("v{i}"),
                    states: vec!["a".into(), "b".into()],
                })
                .collect(),
            parents: (0..n)
                .map(|i| {
                    if i > 0 && i <= chain {
                        vec![i - 1]
                    } else {
                        vec![]
                    }
                })
                .collect(),
            cpts: (0..n)
                .map(|i| vec![0.5; if i > 0 && i <= chain { 4 } else { 2 }])
                .collect(),
        }
    }

    /// Many components are packed into shelves near the figure's aspect, not one long row; the
    /// figure grows for them so that nodes keep a legible size, and nodes never overlap.
    #[test]
    fn components_pack_into_shelves_and_the_figure_grows_to_keep_nodes_legible() {
        let groups = vec!["C".to_string(); 40];
        let view = GraphView::new(&network(40, 5), &groups, "t");
        let (w, h) = view.extent;
        assert!(w / h < 3.0 && w / h > 0.8, "{w} × {h}");
        let size = view.figure_size((1100, 640));
        assert!(size.0 >= 1100 && size.1 >= 640);
        let rect = Rect::from_min_size(Pos2::ZERO, vec2(size.0 as f32, size.1 as f32));
        let nodes = view.node_rects(rect);
        assert!(nodes[0].width() >= (NODE.0 * MIN_SCALE * 0.92) as f32 - 0.5);
        for (i, a) in nodes.iter().enumerate() {
            assert!(rect.contains_rect(*a));
            assert!(nodes[i + 1..].iter().all(|b| !a.intersects(*b)), "node {i}");
        }
        // A small network keeps the default size.
        let small = GraphView::new(&network(6, 5), &groups[..6], "t");
        assert_eq!(small.figure_size((1100, 640)), (1100, 640));
    }
}
