//! Closed triangle meshes of the object parts: generated (box, surface of revolution, tube
//! along an arc), transformed, concatenated, checked and exported as Wavefront OBJ.
//!
//! Every generator welds its vertices and orients its triangles counter-clockwise seen from
//! outside, so each part is a closed, consistently oriented shell with positive signed volume.
//! An object's mesh is the concatenation of its parts' shells (parts may overlap, as in
//! GraspIt's object files); [`Mesh::check_closed`] checks every shell.

use parry3d_f64::math::{Pose, Vector};
use std::f64::consts::TAU;
use std::fmt::Write as _;

/// A triangle mesh: vertices, counter-clockwise triangles, and for each triangle the index of
/// the part (shell) it belongs to.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<Vector>,
    pub triangles: Vec<[u32; 3]>,
    pub part_of: Vec<u32>,
}

/// Why a mesh is not a set of closed, consistently oriented shells.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshDefect {
    #[error("edge {0}-{1} is used {2} times in the same direction")]
    Duplicated(u32, u32, usize),
    #[error("edge {0}-{1} has no opposite edge (the shell is open or inconsistently oriented)")]
    Unmatched(u32, u32),
    #[error("part {0} has non-positive signed volume {1} (inward-facing triangles)")]
    Inverted(u32, f64),
    #[error("triangle {0} refers to vertex {1} of {2}")]
    BadIndex(usize, u32, usize),
}

impl Mesh {
    /// An axis-aligned box with the given half extents, centred at the origin.
    pub fn cuboid(half: Vector) -> Mesh {
        let mut vertices = Vec::with_capacity(8);
        for i in 0..8 {
            let s = |bit: usize| if i & bit != 0 { 1.0 } else { -1.0 };
            vertices.push(Vector::new(s(1) * half.x, s(2) * half.y, s(4) * half.z));
        }
        // Quads as (a, b, c, d) counter-clockwise from outside; vertex i has x = bit 1, y = bit 2, z = bit 4.
        let quads = [
            [0, 2, 3, 1], // z = -h
            [4, 5, 7, 6], // z = +h
            [0, 1, 5, 4], // y = -h
            [2, 6, 7, 3], // y = +h
            [0, 4, 6, 2], // x = -h
            [1, 3, 7, 5], // x = +h
        ];
        let mut triangles = Vec::with_capacity(12);
        for [a, b, c, d] in quads {
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
        Mesh::single(vertices, triangles)
    }

    /// A surface of revolution about the z axis. `profile` lists (radius, z) from the bottom
    /// to the top; the first and last radii may be zero (a pole) or positive (a flat cap).
    /// Radii in between must be positive. `segments` is the number of sides.
    pub fn revolve(profile: &[(f64, f64)], segments: usize) -> Mesh {
        assert!(
            profile.len() >= 2 && segments >= 3,
            "a profile needs two points"
        );
        let mut vertices = Vec::new();
        // ring[k] = Some(first vertex index) for a ring, None for a pole (single vertex).
        let mut rings: Vec<(u32, bool)> = Vec::with_capacity(profile.len() + 2);
        let push_ring = |vertices: &mut Vec<Vector>, r: f64, z: f64| -> (u32, bool) {
            let start = vertices.len() as u32;
            if r <= 0.0 {
                vertices.push(Vector::new(0.0, 0.0, z));
                (start, false)
            } else {
                for s in 0..segments {
                    let a = TAU * s as f64 / segments as f64;
                    vertices.push(Vector::new(r * a.cos(), r * a.sin(), z));
                }
                (start, true)
            }
        };
        let (r0, z0) = profile[0];
        if r0 > 0.0 {
            rings.push(push_ring(&mut vertices, 0.0, z0)); // bottom cap centre
        }
        for &(r, z) in profile {
            rings.push(push_ring(&mut vertices, r, z));
        }
        let (rn, zn) = profile[profile.len() - 1];
        if rn > 0.0 {
            rings.push(push_ring(&mut vertices, 0.0, zn)); // top cap centre
        }
        let n = segments as u32;
        let mut triangles = Vec::new();
        for w in rings.windows(2) {
            let ((a, a_ring), (b, b_ring)) = (w[0], w[1]);
            for s in 0..n {
                let t = (s + 1) % n;
                match (a_ring, b_ring) {
                    (true, true) => {
                        triangles.push([a + s, a + t, b + t]);
                        triangles.push([a + s, b + t, b + s]);
                    }
                    (false, true) => triangles.push([a, b + t, b + s]),
                    (true, false) => triangles.push([a + s, a + t, b]),
                    (false, false) => unreachable!("two poles in a row"),
                }
            }
        }
        Mesh::single(vertices, triangles)
    }

    /// A cylinder of `radius` from z = 0 to z = `height`.
    pub fn cylinder(radius: f64, height: f64, segments: usize) -> Mesh {
        Mesh::revolve(&[(radius, 0.0), (radius, height)], segments)
    }

    /// A capsule around the z axis: a cylinder of `radius` from z = 0 to z = `length` with
    /// hemispherical ends beyond.
    pub fn capsule(radius: f64, length: f64, segments: usize) -> Mesh {
        let rings = segments / 4;
        let mut profile = Vec::with_capacity(2 * rings + 2);
        for i in 0..=rings {
            let a = -std::f64::consts::FRAC_PI_2 * (1.0 - i as f64 / rings as f64);
            profile.push((radius * a.cos(), radius * a.sin()));
        }
        for i in 0..=rings {
            let a = std::f64::consts::FRAC_PI_2 * i as f64 / rings as f64;
            profile.push((radius * a.cos(), length + radius * a.sin()));
        }
        profile[0].0 = 0.0;
        let last = profile.len() - 1;
        profile[last].0 = 0.0;
        Mesh::revolve(&profile, segments)
    }

    /// A tube of radius `tube` along a circular arc of radius `major` in the x–z plane centred
    /// at the origin, from angle `from` to `to` (radians, measured from +x toward +z), closed
    /// with flat caps: the torus-like handle of a mug.
    pub fn arc_tube(major: f64, tube: f64, from: f64, to: f64, steps: usize, sides: usize) -> Mesh {
        let mut vertices = Vec::with_capacity((steps + 1) * sides + 2);
        for k in 0..=steps {
            let a = from + (to - from) * k as f64 / steps as f64;
            let radial = Vector::new(a.cos(), 0.0, a.sin());
            let centre = radial * major;
            for s in 0..sides {
                let b = TAU * s as f64 / sides as f64;
                let offset = radial * (tube * b.cos()) + Vector::new(0.0, tube * b.sin(), 0.0);
                vertices.push(centre + offset);
            }
        }
        let first_cap = vertices.len() as u32;
        vertices.push(Vector::new(from.cos(), 0.0, from.sin()) * major);
        vertices.push(Vector::new(to.cos(), 0.0, to.sin()) * major);
        let n = sides as u32;
        let mut triangles = Vec::new();
        for k in 0..steps as u32 {
            let (a, b) = (k * n, (k + 1) * n);
            for s in 0..n {
                let t = (s + 1) % n;
                triangles.push([a + s, b + s, b + t]);
                triangles.push([a + s, b + t, a + t]);
            }
        }
        let last = steps as u32 * n;
        for s in 0..n {
            let t = (s + 1) % n;
            triangles.push([first_cap, s, t]);
            triangles.push([first_cap + 1, last + t, last + s]);
        }
        let mut mesh = Mesh::single(vertices, triangles);
        if mesh.signed_volume() < 0.0 {
            mesh.flip();
        }
        mesh
    }

    fn single(vertices: Vec<Vector>, triangles: Vec<[u32; 3]>) -> Mesh {
        let part_of = vec![0; triangles.len()];
        Mesh {
            vertices,
            triangles,
            part_of,
        }
    }

    /// Reverses every triangle's orientation.
    fn flip(&mut self) {
        for t in &mut self.triangles {
            t.swap(1, 2);
        }
    }

    /// The mesh moved by `pose`.
    pub fn transformed(mut self, pose: &Pose) -> Mesh {
        for v in &mut self.vertices {
            *v = pose.transform_point(*v);
        }
        self
    }

    /// Appends `other` as a new part (shell).
    pub fn append(&mut self, other: &Mesh) {
        let base = self.vertices.len() as u32;
        let part = self.part_of.iter().max().map_or(0, |p| p + 1);
        self.vertices.extend_from_slice(&other.vertices);
        for (t, &p) in other.triangles.iter().zip(&other.part_of) {
            self.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
            self.part_of.push(part + p);
        }
    }

    /// Signed volume by the divergence theorem (positive for outward-facing triangles).
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// Corner coordinates of the axis-aligned bounding box.
    pub fn aabb(&self) -> (Vector, Vector) {
        let mut lo = Vector::splat(f64::INFINITY);
        let mut hi = Vector::splat(f64::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        (lo, hi)
    }

    /// The centre of the bounding box: the centre of the sphere the affordance maps are drawn
    /// on, in the figures and in rerun alike.
    pub fn box_centre(&self) -> Vector {
        let (lo, hi) = self.aabb();
        (lo + hi) * 0.5
    }

    /// Checks that every part is a closed shell whose triangles are consistently oriented
    /// outward: each directed edge appears once and its reverse once, and the part's signed
    /// volume is positive.
    pub fn check_closed(&self) -> Result<(), MeshDefect> {
        use std::collections::HashMap;
        let nv = self.vertices.len();
        let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
        let mut volume: HashMap<u32, f64> = HashMap::new();
        for (i, (t, &part)) in self.triangles.iter().zip(&self.part_of).enumerate() {
            for &v in t {
                if v as usize >= nv {
                    return Err(MeshDefect::BadIndex(i, v, nv));
                }
            }
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            *volume.entry(part).or_default() += a.dot(b.cross(c)) / 6.0;
        }
        let mut sorted: Vec<_> = edges.iter().collect();
        sorted.sort();
        for (&(a, b), &count) in sorted {
            if count != 1 {
                return Err(MeshDefect::Duplicated(a, b, count));
            }
            if !edges.contains_key(&(b, a)) {
                return Err(MeshDefect::Unmatched(a, b));
            }
        }
        let mut parts: Vec<_> = volume.into_iter().collect();
        parts.sort_by_key(|p| p.0);
        for (part, v) in parts {
            if v <= 0.0 {
                return Err(MeshDefect::Inverted(part, v));
            }
        }
        Ok(())
    }

    /// Reads Wavefront OBJ text: `v` and `f` lines (polygons as fans, `i/t/n` indices, negative
    /// indices from the end), each `o` starting a part; other lines are ignored. Errors name
    /// the file and line.
    pub fn parse_obj(text: &str, file: &str) -> Result<Mesh, String> {
        let mut mesh = Mesh::default();
        let mut part = 0u32;
        let mut seen_faces = false;
        for (no, line) in text.lines().enumerate() {
            let mut words = line.split_whitespace();
            let bad = |what: &str| format!("{file}:{}: {what}", no + 1);
            match words.next() {
                Some("v") => {
                    let xyz: Vec<f64> = words
                        .take(3)
                        .map(|w| w.parse::<f64>())
                        .collect::<Result<_, _>>()
                        .map_err(|_| bad("a vertex needs three numbers"))?;
                    if xyz.len() != 3 || xyz.iter().any(|v| !v.is_finite()) {
                        return Err(bad("a vertex needs three finite numbers"));
                    }
                    mesh.vertices.push(Vector::new(xyz[0], xyz[1], xyz[2]));
                }
                Some("f") => {
                    let n = mesh.vertices.len() as i64;
                    let idx: Vec<u32> =
                        words
                            .map(|w| {
                                let i: i64 =
                                    w.split('/').next().unwrap_or("").parse().map_err(|_| {
                                        bad(&format!("'{w}' is not a vertex index"))
                                    })?;
                                let i = if i < 0 { n + i } else { i - 1 };
                                if (0..n).contains(&i) {
                                    Ok(i as u32)
                                } else {
                                    Err(bad(&format!("vertex {w} does not exist (there are {n})")))
                                }
                            })
                            .collect::<Result<_, _>>()?;
                    if idx.len() < 3 {
                        return Err(bad("a face needs at least three vertices"));
                    }
                    for k in 1..idx.len() - 1 {
                        mesh.triangles.push([idx[0], idx[k], idx[k + 1]]);
                        mesh.part_of.push(part);
                    }
                    seen_faces = true;
                }
                Some("o") | Some("g") if seen_faces => {
                    part += 1;
                    seen_faces = false;
                }
                _ => {}
            }
        }
        if mesh.triangles.is_empty() {
            return Err(format!("{file}: no faces"));
        }
        Ok(mesh)
    }

    /// The mesh as Wavefront OBJ text, one `o` group per part.
    pub fn to_obj(&self, name: &str) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "# latentbn object mesh: {name} (metres, object frame)");
        for v in &self.vertices {
            let _ = writeln!(out, "v {} {} {}", v.x, v.y, v.z);
        }
        let mut current = None;
        for (t, &part) in self.triangles.iter().zip(&self.part_of) {
            if current != Some(part) {
                let _ = writeln!(out, "o {name}_part{part}");
                current = Some(part);
            }
            let _ = writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    #[test]
    fn generators_give_closed_outward_shells_with_the_right_volume() {
        let b = Mesh::cuboid(Vector::new(1.0, 2.0, 3.0));
        b.check_closed().unwrap();
        assert!(close(b.signed_volume(), 48.0, 1e-12));

        let c = Mesh::cylinder(0.5, 2.0, 256);
        c.check_closed().unwrap();
        assert!(close(c.signed_volume(), PI * 0.25 * 2.0, 1e-3));

        let cone = Mesh::revolve(&[(1.0, 0.0), (0.0, 3.0)], 256);
        cone.check_closed().unwrap();
        assert!(close(cone.signed_volume(), PI, 1e-3));

        let cap = Mesh::capsule(1.0, 2.0, 256);
        cap.check_closed().unwrap();
        assert!(close(cap.signed_volume(), PI * 2.0 + 4.0 / 3.0 * PI, 1e-3));

        // Half a torus: ½ · 2π²Rr².
        let tube = Mesh::arc_tube(2.0, 0.5, -PI / 2.0, PI / 2.0, 256, 64);
        tube.check_closed().unwrap();
        assert!(close(tube.signed_volume(), PI * PI * 2.0 * 0.25, 2e-3));
    }

    #[test]
    fn concatenation_keeps_every_shell_closed_and_flags_defects() {
        let mut m = Mesh::cuboid(Vector::splat(1.0));
        m.append(&Mesh::cylinder(0.3, 3.0, 16).transformed(&Pose::translation(0.0, 0.0, 1.0)));
        m.check_closed().unwrap();
        assert_eq!(m.part_of.iter().max(), Some(&1));

        let mut open = m.clone();
        open.triangles.pop();
        open.part_of.pop();
        assert!(matches!(
            open.check_closed(),
            Err(MeshDefect::Unmatched(..))
        ));

        let mut inverted = Mesh::cuboid(Vector::splat(1.0));
        inverted.flip();
        assert!(matches!(
            inverted.check_closed(),
            Err(MeshDefect::Inverted(0, _))
        ));
    }

    #[test]
    fn obj_export_lists_every_vertex_and_face() {
        let m = Mesh::cuboid(Vector::splat(0.5));
        let obj = m.to_obj("box");
        assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), 8);
        assert_eq!(obj.lines().filter(|l| l.starts_with("f ")).count(), 12);
        assert!(obj.contains("o box_part0"));
        let mut two = m.clone();
        two.append(&Mesh::cylinder(0.2, 1.0, 8));
        let back = Mesh::parse_obj(&two.to_obj("two"), "two.obj").unwrap();
        assert_eq!(back, two);
        assert!(
            Mesh::parse_obj("v 0 0 0\nf 1 2 3\n", "x.obj")
                .unwrap_err()
                .contains("x.obj:2: vertex 2 does not exist")
        );
        assert!(
            Mesh::parse_obj("v 0 0\n", "x.obj")
                .unwrap_err()
                .contains("x.obj:1:")
        );
    }
}
