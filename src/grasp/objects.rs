//! The object library: 6 classes × N models, each a composition of solid parts with
//! class-typical proportions varied per model, a closed triangle mesh for drawing, and parry3d
//! collision shapes for the planner.
//!
//! Object frame (all classes): metres, the main axis along +z, the base at z = 0. Tools stand
//! on their handle with the working part (blade, head, shaft) on top; containers stand on
//! their bottom with the opening at the top face (containers are modelled as closed solids).
//! Models are seeded by (class, model index) only, so `mug_3` is the same mug whatever seed
//! the grasps are drawn with.

use super::mesh::Mesh;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::{self, Ray};
use parry3d_f64::shape::{Cuboid, Cylinder, Shape, SharedShape};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// Sides of every surface of revolution (mesh and convex collision hull alike).
const SEGMENTS: usize = 32;

/// The six object classes of the paper, in its order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectClass {
    Knife,
    Hammer,
    Screwdriver,
    Bottle,
    Glass,
    Mug,
}

impl ObjectClass {
    pub const ALL: [ObjectClass; 6] = [
        ObjectClass::Knife,
        ObjectClass::Hammer,
        ObjectClass::Screwdriver,
        ObjectClass::Bottle,
        ObjectClass::Glass,
        ObjectClass::Mug,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ObjectClass::Knife => "knife",
            ObjectClass::Hammer => "hammer",
            ObjectClass::Screwdriver => "screwdriver",
            ObjectClass::Bottle => "bottle",
            ObjectClass::Glass => "glass",
            ObjectClass::Mug => "mug",
        }
    }

    /// Tools are used by a handle; containers hold liquid.
    pub fn is_tool(self) -> bool {
        matches!(
            self,
            ObjectClass::Knife | ObjectClass::Hammer | ObjectClass::Screwdriver
        )
    }
}

/// What a part is for; the tutor's rules are written in these terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// Where a tool (or a mug) is held in use.
    Handle,
    /// A tool's working part: blade, head, shaft.
    Working,
    /// A container's body (including a glass's foot and stem).
    Body,
    /// A bottle's neck (its opening).
    Neck,
}

/// A solid primitive in its own frame (revolved solids stand on z = 0 around the z axis).
#[derive(Clone, Debug, PartialEq)]
pub enum Solid {
    Cuboid {
        half: Vector,
    },
    Cylinder {
        radius: f64,
        height: f64,
    },
    /// A truncated cone; `top` may be zero (a cone).
    Frustum {
        bottom: f64,
        top: f64,
        height: f64,
    },
    /// A tube along a circular arc in the x–z plane (see [`Mesh::arc_tube`]).
    Arc {
        major: f64,
        tube: f64,
        from: f64,
        to: f64,
    },
}

impl Solid {
    pub fn cuboid(hx: f64, hy: f64, hz: f64) -> Solid {
        Solid::Cuboid {
            half: Vector::new(hx, hy, hz),
        }
    }

    pub fn cylinder(radius: f64, height: f64) -> Solid {
        Solid::Cylinder { radius, height }
    }

    pub fn frustum(bottom: f64, top: f64, height: f64) -> Solid {
        Solid::Frustum {
            bottom,
            top,
            height,
        }
    }
}

/// One part: a solid placed in the object frame, with a role.
#[derive(Clone, Debug)]
pub struct Part {
    pub solid: Solid,
    pub pose: Pose,
    pub role: Role,
}

/// A collision shape of one part, placed in the object frame, with its bounding box.
#[derive(Clone)]
struct Collider {
    pose: Pose,
    shape: SharedShape,
    aabb: Aabb,
    part: usize,
}

/// An object model: parts, mesh, collision shapes.
#[derive(Clone)]
pub struct Object {
    pub name: String,
    pub class: ObjectClass,
    pub model: usize,
    pub parts: Vec<Part>,
    pub mesh: Mesh,
    colliders: Vec<Collider>,
    /// Bounding box of the mesh (object frame).
    pub aabb: (Vector, Vector),
}

/// The closest object point to a shape: signed distance (negative when they overlap), the
/// point on the object and the part it belongs to.
#[derive(Clone, Copy, Debug)]
pub struct Proximity {
    pub distance: f64,
    pub point: Vector,
    pub part: usize,
}

impl Object {
    /// Builds an object from its parts.
    pub fn new(name: String, class: ObjectClass, model: usize, parts: Vec<Part>) -> Object {
        let mut mesh = Mesh::default();
        let mut colliders = Vec::new();
        for (index, part) in parts.iter().enumerate() {
            let local = solid_mesh(&part.solid);
            for (pose, shape) in collision_shapes(&part.solid, &local) {
                let pose = part.pose * pose;
                let aabb = shape.compute_aabb(&pose);
                colliders.push(Collider {
                    pose,
                    shape,
                    aabb,
                    part: index,
                });
            }
            mesh.append(&local.transformed(&part.pose));
        }
        let aabb = mesh.aabb();
        Object {
            name,
            class,
            model,
            parts,
            mesh,
            colliders,
            aabb,
        }
    }

    /// Height of the object (z extent; the base is at z = 0).
    pub fn height(&self) -> f64 {
        self.aabb.1.z - self.aabb.0.z
    }

    /// Radius of a sphere about the bounding-box centre that holds the whole object.
    pub fn bounding_radius(&self) -> f64 {
        (self.aabb.1 - self.aabb.0).length() / 2.0
    }

    /// Centre of the bounding box.
    pub fn centre(&self) -> Vector {
        (self.aabb.0 + self.aabb.1) / 2.0
    }

    /// Whether a point (object frame) lies inside any part.
    pub fn contains(&self, p: Vector) -> bool {
        self.colliders
            .iter()
            .any(|c| c.aabb.contains_local_point(p) && c.shape.contains_point(&c.pose, p))
    }

    /// Whether `shape` at `pose` (object frame) overlaps the object.
    pub fn intersects(&self, pose: &Pose, shape: &dyn Shape) -> bool {
        let aabb = shape.compute_aabb(pose);
        self.colliders.iter().any(|c| {
            c.aabb.intersects(&aabb)
                && query::intersection_test(pose, shape, &c.pose, c.shape.as_ref())
                    .map(|r| r.intersecting)
                    .unwrap_or(false)
        })
    }

    /// The object's closest point to `shape` at `pose`, looking no further than `within`.
    pub fn proximity(&self, pose: &Pose, shape: &dyn Shape, within: f64) -> Option<Proximity> {
        let aabb = shape.compute_aabb(pose).loosened(within);
        let mut best: Option<Proximity> = None;
        for c in &self.colliders {
            if !c.aabb.intersects(&aabb) {
                continue;
            }
            if let Ok(Some(hit)) = query::contact(pose, shape, &c.pose, c.shape.as_ref(), within)
                && best.is_none_or(|b| hit.dist < b.distance)
            {
                best = Some(Proximity {
                    distance: hit.dist,
                    point: hit.point2,
                    part: c.part,
                });
            }
        }
        best
    }

    /// First hit of a ray (object frame) within `max` (in units of the ray's direction).
    pub fn cast_ray(&self, ray: &Ray, max: f64) -> Option<(f64, usize)> {
        self.colliders
            .iter()
            .filter_map(|c| {
                c.shape
                    .cast_ray(&c.pose, ray, max, true)
                    .map(|t| (t, c.part))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// How far `shape` at `pose` can travel along the unit vector `dir` before touching the
    /// object (None: it never does within `max`).
    pub fn cast_shape(&self, pose: &Pose, dir: Vector, shape: &dyn Shape, max: f64) -> Option<f64> {
        let options = query::ShapeCastOptions::with_max_time_of_impact(max);
        self.colliders
            .iter()
            .filter_map(|c| {
                query::cast_shapes(
                    pose,
                    dir,
                    shape,
                    &c.pose,
                    Vector::ZERO,
                    c.shape.as_ref(),
                    options,
                )
                .ok()
                .flatten()
                .map(|h| h.time_of_impact)
            })
            .min_by(f64::total_cmp)
    }

    /// Volume of the union of the parts, by counting the centres of a `cells`³ grid over the
    /// bounding box that lie inside (deterministic; relative error ≈ 1/cells for thin parts).
    pub fn volume_and_moments(&self, cells: usize) -> VolumeMoments {
        let (lo, hi) = self.aabb;
        let step = (hi - lo) / cells as f64;
        let mut count = 0usize;
        let mut sum = Vector::ZERO;
        let mut outer = [[0.0f64; 3]; 3];
        for i in 0..cells {
            for j in 0..cells {
                for k in 0..cells {
                    let p = lo + step * Vector::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5);
                    if self.contains(p) {
                        count += 1;
                        sum += p;
                        let a = p.to_array();
                        for (r, row) in outer.iter_mut().enumerate() {
                            for (c, cell) in row.iter_mut().enumerate() {
                                *cell += a[r] * a[c];
                            }
                        }
                    }
                }
            }
        }
        let n = count.max(1) as f64;
        let mean = sum / n;
        let m = mean.to_array();
        let mut covariance = [[0.0; 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                covariance[r][c] = outer[r][c] / n - m[r] * m[c];
            }
        }
        VolumeMoments {
            volume: count as f64 * step.x * step.y * step.z,
            centroid: mean,
            covariance,
        }
    }

    /// The parts' oriented boxes (centre pose and half extents in the object frame): the box
    /// decomposition the planner approaches, as BADGr's is of a mesh.
    pub fn boxes(&self) -> Vec<(Pose, Vector, usize)> {
        self.parts
            .iter()
            .enumerate()
            .map(|(i, part)| {
                let (centre, half) = match part.solid {
                    Solid::Cuboid { half } => (Vector::ZERO, half),
                    Solid::Cylinder { radius, height } => (
                        Vector::new(0.0, 0.0, height / 2.0),
                        Vector::new(radius, radius, height / 2.0),
                    ),
                    Solid::Frustum {
                        bottom,
                        top,
                        height,
                    } => {
                        let r = bottom.max(top);
                        (
                            Vector::new(0.0, 0.0, height / 2.0),
                            Vector::new(r, r, height / 2.0),
                        )
                    }
                    Solid::Arc { .. } => {
                        let (lo, hi) = solid_mesh(&part.solid).aabb();
                        ((lo + hi) / 2.0, (hi - lo) / 2.0)
                    }
                };
                (part.pose * Pose::from_translation(centre), half, i)
            })
            .collect()
    }
}

/// Volume, centroid and covariance of the solid (uniform density).
#[derive(Clone, Copy, Debug)]
pub struct VolumeMoments {
    pub volume: f64,
    pub centroid: Vector,
    pub covariance: [[f64; 3]; 3],
}

/// The closed mesh of a solid in its own frame.
fn solid_mesh(solid: &Solid) -> Mesh {
    match *solid {
        Solid::Cuboid { half } => Mesh::cuboid(half),
        Solid::Cylinder { radius, height } => Mesh::cylinder(radius, height, SEGMENTS),
        Solid::Frustum {
            bottom,
            top,
            height,
        } => Mesh::revolve(&[(bottom, 0.0), (top, height)], SEGMENTS),
        Solid::Arc {
            major,
            tube,
            from,
            to,
        } => Mesh::arc_tube(major, tube, from, to, ARC_STEPS, SEGMENTS / 2),
    }
}

/// Sections of an arc handle (each one convex collision piece).
const ARC_STEPS: usize = 12;

/// Convex collision shapes of a solid in its own frame: exact primitives where parry has them,
/// otherwise convex hulls of the mesh (one per arc section), so collision and drawing agree.
fn collision_shapes(solid: &Solid, mesh: &Mesh) -> Vec<(Pose, SharedShape)> {
    match *solid {
        Solid::Cuboid { half } => vec![(Pose::IDENTITY, SharedShape::new(Cuboid::new(half)))],
        Solid::Cylinder { radius, height } => vec![(
            // parry's cylinder is centred on the origin along y.
            Pose::from_parts(
                Vector::new(0.0, 0.0, height / 2.0),
                Rotation::from_axis_angle(Vector::X, FRAC_PI_2),
            ),
            SharedShape::new(Cylinder::new(height / 2.0, radius)),
        )],
        Solid::Frustum { .. } => vec![(
            Pose::IDENTITY,
            SharedShape::convex_hull(&mesh.vertices).expect("a frustum has a hull"),
        )],
        Solid::Arc { .. } => {
            let ring = SEGMENTS / 2;
            (0..ARC_STEPS)
                .map(|k| {
                    let pts = &mesh.vertices[k * ring..(k + 2) * ring];
                    (
                        Pose::IDENTITY,
                        SharedShape::convex_hull(pts).expect("an arc section has a hull"),
                    )
                })
                .collect()
        }
    }
}

/// The object library: `models_per_class` models of each class, named `class_k`.
pub fn catalogue(models_per_class: usize) -> Vec<Object> {
    ObjectClass::ALL
        .iter()
        .flat_map(|&class| (0..models_per_class).map(move |k| model(class, k)))
        .collect()
}

/// Model `k` of a class: class-typical proportions drawn from a generator seeded by the pair.
pub fn model(class: ObjectClass, k: usize) -> Object {
    let mut rng = StdRng::seed_from_u64(0x6f62_6a65_6374 ^ ((class as u64) << 32) ^ k as u64);
    let mut u = |lo: f64, hi: f64| rng.random_range(lo..hi);
    let at = |z: f64| Pose::translation(0.0, 0.0, z);
    let part = |solid, pose, role| Part { solid, pose, role };
    use Role::*;
    let parts = match class {
        ObjectClass::Knife => {
            let (hl, hw, ht) = (u(0.09, 0.12), u(0.009, 0.012), u(0.006, 0.009));
            let (bl, bw, bt) = (u(0.09, 0.20), u(0.008, 0.018), u(0.001, 0.0015));
            let blade = Pose::translation(0.0, bw - hw, hl + bl / 2.0);
            vec![
                part(Solid::cuboid(ht, hw, hl / 2.0), at(hl / 2.0), Handle),
                part(Solid::cuboid(bt, bw, bl / 2.0), blade, Working),
            ]
        }
        ObjectClass::Hammer => {
            let (r, l) = (u(0.011, 0.016), u(0.24, 0.32));
            let (hx, hc) = (u(0.045, 0.065), u(0.013, 0.018));
            let head = Pose::translation(u(-0.3, 0.3) * hx, 0.0, l);
            vec![
                part(Solid::cylinder(r, l), Pose::IDENTITY, Handle),
                part(Solid::cuboid(hx, hc, hc), head, Working),
            ]
        }
        ObjectClass::Screwdriver => {
            let (r, l) = (u(0.012, 0.019), u(0.08, 0.12));
            let (sr, sl) = (u(0.0025, 0.004), u(0.06, 0.16));
            let taper = u(0.75, 0.95);
            vec![
                part(Solid::frustum(r, r * taper, l), Pose::IDENTITY, Handle),
                part(Solid::cylinder(sr, sl), at(l), Working),
                part(Solid::frustum(sr, 0.0, 0.008), at(l + sl), Working),
            ]
        }
        ObjectClass::Bottle => {
            let (r, h) = (u(0.028, 0.045), u(0.12, 0.20));
            let (nr, sh, nh) = (u(0.011, 0.015), u(0.025, 0.05), u(0.03, 0.06));
            vec![
                part(Solid::cylinder(r, h), Pose::IDENTITY, Body),
                part(Solid::frustum(r, nr, sh), at(h), Body),
                part(Solid::cylinder(nr, nh), at(h + sh), Neck),
            ]
        }
        ObjectClass::Glass if k % 4 == 3 => {
            // A stemmed glass: foot, stem, bowl.
            let (fr, sl, sr) = (u(0.028, 0.035), u(0.05, 0.08), u(0.0035, 0.005));
            let (b0, b1, bh) = (u(0.018, 0.024), u(0.033, 0.044), u(0.07, 0.09));
            vec![
                part(Solid::cylinder(fr, 0.006), Pose::IDENTITY, Body),
                part(Solid::cylinder(sr, sl), at(0.006), Body),
                part(Solid::frustum(b0, b1, bh), at(0.006 + sl), Body),
            ]
        }
        ObjectClass::Glass => {
            let (r0, h) = (u(0.024, 0.032), u(0.08, 0.15));
            let flare = u(1.1, 1.35);
            vec![part(
                Solid::frustum(r0, r0 * flare, h),
                Pose::IDENTITY,
                Body,
            )]
        }
        ObjectClass::Mug => {
            let (r, h) = (u(0.033, 0.045), u(0.075, 0.11));
            let (major, tube) = (u(0.022, 0.03).min(0.45 * h), u(0.005, 0.007));
            let sweep = 100f64.to_radians();
            let handle = Solid::Arc {
                major,
                tube,
                from: -sweep,
                to: sweep,
            };
            let mount = Pose::translation(r - 0.15 * major, 0.0, h * u(0.45, 0.55));
            vec![
                part(Solid::cylinder(r, h), Pose::IDENTITY, Body),
                part(handle, mount, Handle),
            ]
        }
    };
    Object::new(format!("{}_{k}", class.name()), class, k, parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_model_is_closed_distinct_and_of_plausible_size() {
        let objects = catalogue(8);
        assert_eq!(objects.len(), 48);
        for o in &objects {
            o.mesh
                .check_closed()
                .unwrap_or_else(|e| panic!("{}: {e}", o.name));
            let h = o.height();
            assert!((0.05..0.45).contains(&h), "{} height {h}", o.name);
            assert!(
                o.aabb.0.z.abs() < 1e-9,
                "{} base at z = {}",
                o.name,
                o.aabb.0.z
            );
        }
        for w in objects.windows(2) {
            assert_ne!(
                w[0].mesh, w[1].mesh,
                "{} and {} are the same",
                w[0].name, w[1].name
            );
        }
        // Same model, same object, whatever else was built before.
        assert_eq!(model(ObjectClass::Mug, 3).mesh, objects[5 * 8 + 3].mesh);
    }

    #[test]
    fn volume_by_grid_matches_the_analytic_volume() {
        let o = Object::new(
            "cyl".into(),
            ObjectClass::Glass,
            0,
            vec![Part {
                solid: Solid::cylinder(0.03, 0.1),
                pose: Pose::IDENTITY,
                role: Role::Body,
            }],
        );
        let v = o.volume_and_moments(64);
        let exact = std::f64::consts::PI * 0.03 * 0.03 * 0.1;
        assert!(
            (v.volume - exact).abs() < 0.01 * exact,
            "{} vs {exact}",
            v.volume
        );
        assert!((v.centroid.z - 0.05).abs() < 1e-3);
        // Var(z) of a uniform rod of length h is h²/12.
        assert!((v.covariance[2][2] - 0.01 / 12.0).abs() < 0.01 * 0.01 / 12.0);
    }

    #[test]
    fn queries_see_the_parts() {
        let mug = model(ObjectClass::Mug, 0);
        let r = match mug.parts[0].solid {
            Solid::Cylinder { radius, .. } => radius,
            _ => unreachable!(),
        };
        assert!(mug.contains(Vector::new(0.0, 0.0, 0.02)));
        assert!(!mug.contains(Vector::new(0.0, r + 0.002, 0.02)));
        // A ray along -y hits the body at its radius.
        let ray = Ray::new(Vector::new(0.0, 0.5, 0.02), Vector::new(0.0, -1.0, 0.0));
        let (t, part) = mug.cast_ray(&ray, 1.0).unwrap();
        assert!((t - (0.5 - r)).abs() < 1e-3 * r && part == 0, "{t} {part}");
        // A ray along -x at the handle's height hits the handle (part 1) first.
        let hz = mug.parts[1].pose.translation.z;
        let ray = Ray::new(
            Vector::new(0.5, 0.0, hz + 0.9 * 0.022),
            Vector::new(-1.0, 0.0, 0.0),
        );
        assert_eq!(mug.cast_ray(&ray, 1.0).map(|h| h.1), Some(1));
        // A ball travelling down onto the top face stops at the top.
        let ball = parry3d_f64::shape::Ball::new(0.01);
        let top = mug.height();
        let t = mug
            .cast_shape(
                &Pose::translation(0.0, 0.0, top + 0.1),
                Vector::new(0.0, 0.0, -1.0),
                &ball,
                1.0,
            )
            .unwrap();
        assert!((t - 0.09).abs() < 1e-6, "{t}");
        let p = mug
            .proximity(&Pose::translation(0.0, 0.0, top + 0.02), &ball, 0.05)
            .unwrap();
        assert!((p.distance - 0.01).abs() < 1e-6 && p.part == 0);
    }
}
