//! A grasp planner in the spirit of BADGr (Huebner 2010): approach the faces of the object's
//! box decomposition, move the open hand in until it touches, close the digits until they touch
//! (GraspIt's auto-grasp), keep the grasp if the contacts oppose.
//!
//! The box decomposition is the parts' oriented boxes (an object here is built of parts, so
//! BADGr's mesh-to-box split is given). One attempt:
//! 1. pick a box by surface area, then one of its faces by area; skip faces buried inside the
//!    object (their centre, pushed out 5 mm, is inside another part);
//! 2. approach direction: the inward face normal with Gaussian jitter (σ ≈ 0.25 rad); target
//!    point: a uniform point on the middle 80 % of the face; hand roll: the fingers along one of
//!    the face's four edge directions, jittered by σ = 0.15 rad;
//! 3. pre-shape: finger spread, thumb opposition and a small MCP pre-flexion drawn at random;
//! 4. start outside the bounding sphere and cast the whole open hand (palm box and 15 phalanx
//!    capsules) along the approach until first touch; stop 1 mm short;
//! 5. close every digit: its flexion joints advance at their relative speeds in steps of
//!    0.04 rad; when a phalanx would hit the object the step is bisected (6 halvings) to the
//!    touching configuration, the joints that move that phalanx freeze and the distal ones go
//!    on, until all are frozen or at their limits;
//! 6. contacts: the palm and every phalanx closer than 1.5 mm to the object, one closest point
//!    each. Keep the grasp if there are at least 2 contacts and they oppose: the thumb or the
//!    palm together with a finger, or the thumb against the palm.
//!
//! Digit–digit collisions are not modelled (GraspIt checks them; it rarely matters for these
//! power and precision grasps).

use super::hand::{DOF, Hand, Link};
use super::objects::Object;
use parry3d_f64::math::{Matrix, Pose, Rotation, Vector};
use parry3d_f64::query::Ray;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Gap left between hand and object after the approach (m).
const CLEARANCE: f64 = 0.001;
/// A link closer than this to the object is in contact (m).
pub const CONTACT_DISTANCE: f64 = 0.0015;
/// Flexion step while closing (rad) and bisections of a colliding step.
const STEP: f64 = 0.04;
const BISECTIONS: usize = 6;
/// Reach of the free-volume rays from the palm (m) and their grid (per side).
const FREE_REACH: f64 = 0.10;
const FREE_GRID: usize = 5;

/// A contact between one link and the object (object frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub link: Link,
    pub point: Vector,
    pub part: usize,
    pub distance: f64,
}

/// A planned grasp of one object (everything in the object frame).
#[derive(Clone, Debug, PartialEq)]
pub struct Grasp {
    /// Pose of the hand frame.
    pub pose: Pose,
    /// Final joint angles.
    pub joints: [f64; DOF],
    pub contacts: Vec<Contact>,
    /// Free volume between palm and object (m³), see [`free_volume`].
    pub free_volume: f64,
    /// The part whose face was approached.
    pub approached_part: usize,
}

impl Grasp {
    /// Unit approach direction (the hand's +z) in the object frame.
    pub fn approach(&self) -> Vector {
        self.pose.rotation * Vector::Z
    }
}

/// One planning attempt; `None` when it misses, the face is buried or the contacts do not
/// oppose.
pub fn attempt<R: Rng>(hand: &Hand, object: &Object, rng: &mut R) -> Option<Grasp> {
    let boxes = object.boxes();
    let areas: Vec<f64> = boxes
        .iter()
        .map(|(_, h, _)| 8.0 * (h.x * h.y + h.y * h.z + h.x * h.z))
        .collect();
    let (box_pose, half, part) = boxes[pick(&areas, rng)];
    // Faces as (axis, sign); area ∝ product of the other two half extents.
    let h = half.to_array();
    let face_areas: Vec<f64> = (0..6)
        .map(|f| h[(f / 2 + 1) % 3] * h[(f / 2 + 2) % 3])
        .collect();
    let f = pick(&face_areas, rng);
    let (axis, sign) = (f / 2, if f.is_multiple_of(2) { 1.0 } else { -1.0 });
    let (e1, e2) = ((axis + 1) % 3, (axis + 2) % 3);
    let unit = |i: usize| {
        box_pose.rotation
            * Vector::from_array(std::array::from_fn(|k| if k == i { 1.0 } else { 0.0 }))
    };
    let normal = unit(axis) * sign;
    let centre = box_pose.translation + normal * h[axis];
    if object.contains(centre + normal * 0.005) {
        return None;
    }
    let target = centre
        + unit(e1) * (h[e1] * rng.random_range(-0.8..0.8))
        + unit(e2) * (h[e2] * rng.random_range(-0.8..0.8));
    let approach = (-normal + gaussian3(rng) * 0.25).normalize();
    let edge = match rng.random_range(0..4) {
        0 => unit(e1),
        1 => -unit(e1),
        2 => unit(e2),
        _ => -unit(e2),
    };
    let roll = Rotation::from_axis_angle(approach, gauss(rng) * 0.15);
    let fingers = (roll * edge)
        .reject_from_normalized(approach)
        .try_normalize()?;
    let rotation = Rotation::from_mat3(&Matrix::from_cols(
        fingers,
        approach.cross(fingers),
        approach,
    ));

    let mut joints = [0.0; DOF];
    let spread = rng.random_range(-0.1..0.3);
    for (d, pattern) in [(1, 1.0), (2, 0.3), (3, -0.4), (4, -1.0)] {
        joints[4 * d] = spread * pattern;
        joints[4 * d + 1] = rng.random_range(0.0..0.3);
    }
    joints[0] = rng.random_range(0.6..1.2);

    let reach = (target - object.centre()).length() + object.bounding_radius() + 0.15;
    let start = Pose::from_parts(target - approach * reach, rotation);
    let travel = hand_shapes(hand, &joints)
        .iter()
        .filter_map(|(pose, shape)| {
            object.cast_shape(&(start * *pose), approach, shape.as_ref(), 2.0 * reach)
        })
        .min_by(f64::total_cmp)?;
    let pose = Pose::from_parts(
        start.translation + approach * (travel - CLEARANCE).max(0.0),
        rotation,
    );

    for digit in 0..5 {
        close_digit(hand, object, &pose, &mut joints, digit);
    }
    let contacts = contacts(hand, object, &pose, &joints);
    let touches = |f: &dyn Fn(&Link) -> bool| contacts.iter().any(|c| f(&c.link));
    let thumb = touches(&|l| matches!(l, Link::Phalanx { digit: 0, .. }));
    let palm = touches(&|l| *l == Link::Palm);
    let finger = touches(&|l| matches!(l, Link::Phalanx { digit: 1.., .. }));
    let opposed = (finger && (thumb || palm)) || (thumb && palm);
    if contacts.len() < 2 || !opposed {
        return None;
    }
    Some(Grasp {
        pose,
        joints,
        free_volume: free_volume(hand, object, &pose),
        contacts,
        approached_part: part,
    })
}

/// The palm and all phalanges at `joints`, in the hand frame.
fn hand_shapes(
    hand: &Hand,
    joints: &[f64; DOF],
) -> Vec<(Pose, Box<dyn parry3d_f64::shape::Shape>)> {
    let (palm_pose, palm) = hand.palm_shape();
    let mut shapes: Vec<(Pose, Box<dyn parry3d_f64::shape::Shape>)> =
        vec![(palm_pose, Box::new(palm))];
    for digit in 0..5 {
        for (pose, capsule) in hand.phalanges(digit, &Hand::digit_joints(joints, digit)) {
            shapes.push((pose, Box::new(capsule)));
        }
    }
    shapes
}

/// Closes one digit until its phalanges touch the object or its joints reach their limits.
fn close_digit(hand: &Hand, object: &Object, pose: &Pose, joints: &mut [f64; DOF], digit: usize) {
    let spec = &hand.digits[digit];
    let mut q = Hand::digit_joints(joints, digit);
    let hits = |q: &[f64; 4], from_link: usize| -> Option<usize> {
        let links = hand.phalanges(digit, q);
        (from_link..3).find(|&l| object.intersects(&(*pose * links[l].0), &links[l].1))
    };
    // Joints 1..=3 flex; `first` is the lowest still moving.
    let mut first = 1;
    while first <= 3 {
        let mut next = q;
        for j in first..=3 {
            next[j] = (q[j] + STEP * spec.speeds[j - 1]).min(spec.limits[j].1);
        }
        if next == q {
            break;
        }
        match hits(&next, first - 1) {
            None => q = next,
            Some(link) => {
                let (mut lo, mut hi) = (0.0, 1.0);
                for _ in 0..BISECTIONS {
                    let mid = 0.5 * (lo + hi);
                    let trial: [f64; 4] = std::array::from_fn(|j| q[j] + mid * (next[j] - q[j]));
                    if hits(&trial, first - 1).is_some() {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                q = std::array::from_fn(|j| q[j] + lo * (next[j] - q[j]));
                first = link + 2;
            }
        }
    }
    joints[4 * digit..4 * digit + 4].copy_from_slice(&q);
}

/// Every link within [`CONTACT_DISTANCE`] of the object, with its closest object point.
pub fn contacts(hand: &Hand, object: &Object, pose: &Pose, joints: &[f64; DOF]) -> Vec<Contact> {
    let mut links = vec![Link::Palm];
    for digit in 0..5 {
        for index in 0..3 {
            links.push(Link::Phalanx { digit, index });
        }
    }
    links
        .into_iter()
        .zip(hand_shapes(hand, joints))
        .filter_map(|(link, (local, shape))| {
            let p = object.proximity(&(*pose * local), shape.as_ref(), CONTACT_DISTANCE)?;
            (p.distance < CONTACT_DISTANCE).then_some(Contact {
                link,
                point: p.point,
                part: p.part,
                distance: p.distance,
            })
        })
        .collect()
}

/// The smallest signed distance between any link and the object (negative: interpenetration).
pub fn clearance(hand: &Hand, object: &Object, pose: &Pose, joints: &[f64; DOF]) -> f64 {
    hand_shapes(hand, joints)
        .iter()
        .filter_map(|(local, shape)| object.proximity(&(*pose * *local), shape.as_ref(), 0.01))
        .map(|p| p.distance)
        .fold(f64::INFINITY, f64::min)
}

/// Free volume between the palm and the object: rays from a 5 × 5 grid over the palm's face
/// along the palm normal, each cell's prism up to the object or the fingers' reach (10 cm),
/// summed (m³). Small for power grasps, large for fingertip grasps.
pub fn free_volume(hand: &Hand, object: &Object, pose: &Pose) -> f64 {
    let normal = pose.rotation * Vector::Z;
    let cell = (2.0 * hand.palm.x / FREE_GRID as f64) * (2.0 * hand.palm.y / FREE_GRID as f64);
    let mut total = 0.0;
    for i in 0..FREE_GRID {
        for j in 0..FREE_GRID {
            let u = -1.0 + (2 * i + 1) as f64 / FREE_GRID as f64;
            let v = -1.0 + (2 * j + 1) as f64 / FREE_GRID as f64;
            let origin = pose.transform_point(Vector::new(u * hand.palm.x, v * hand.palm.y, 0.0));
            let depth = object
                .cast_ray(&Ray::new(origin, normal), FREE_REACH)
                .map_or(FREE_REACH, |(t, _)| t);
            total += cell * depth;
        }
    }
    total
}

/// An index drawn with probability proportional to `weights`.
fn pick<R: Rng>(weights: &[f64], rng: &mut R) -> usize {
    let total: f64 = weights.iter().sum();
    let mut x = rng.random_range(0.0..total);
    for (i, w) in weights.iter().enumerate() {
        if x < *w {
            return i;
        }
        x -= w;
    }
    weights.len() - 1
}

fn gauss<R: Rng>(rng: &mut R) -> f64 {
    StandardNormal.sample(rng)
}

fn gaussian3<R: Rng>(rng: &mut R) -> Vector {
    Vector::new(gauss(rng), gauss(rng), gauss(rng))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::objects::{ObjectClass, catalogue, model};
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn grasps_touch_without_interpenetrating_and_the_fingers_close_on_the_object() {
        let hand = Hand::default();
        let mut rng = StdRng::seed_from_u64(1);
        for object in catalogue(1) {
            let mut kept = 0;
            for _ in 0..60 {
                let Some(g) = attempt(&hand, &object, &mut rng) else {
                    continue;
                };
                kept += 1;
                assert!(g.contacts.len() >= 2);
                assert!(hand.within_limits(&g.joints));
                let gap = clearance(&hand, &object, &g.pose, &g.joints);
                assert!(gap > -1e-4, "{}: interpenetration {gap}", object.name);
                for c in &g.contacts {
                    assert!(c.distance < CONTACT_DISTANCE && c.distance > -1e-4);
                }
            }
            assert!(
                kept >= 10,
                "{}: only {kept} of 60 attempts kept",
                object.name
            );
        }
    }

    #[test]
    fn side_grasps_of_a_bottle_wrap_the_fingers_around_it() {
        let hand = Hand::default();
        let bottle = model(ObjectClass::Bottle, 0);
        let mut rng = StdRng::seed_from_u64(3);
        let side: Vec<Grasp> = (0..200)
            .filter_map(|_| attempt(&hand, &bottle, &mut rng))
            .filter(|g| g.approach().z.abs() < 0.3 && g.pose.translation.z < 0.1)
            .collect();
        assert!(side.len() > 5);
        let flexed = side.iter().filter(|g| g.joints[4 + 1] > 0.3).count();
        assert!(
            flexed * 2 > side.len(),
            "{flexed} of {} side grasps flex the index",
            side.len()
        );
    }

    #[test]
    fn free_volume_is_the_space_in_front_of_the_palm() {
        let hand = Hand::default();
        let block = Object::new(
            "block".into(),
            ObjectClass::Bottle,
            0,
            vec![crate::grasp::objects::Part {
                solid: crate::grasp::objects::Solid::Cuboid {
                    half: Vector::splat(0.2),
                },
                pose: Pose::IDENTITY,
                role: crate::grasp::objects::Role::Body,
            }],
        );
        let full = 4.0 * hand.palm.x * hand.palm.y * FREE_REACH;
        // Palm 3 cm above the top face, facing down: a 3 cm slab.
        let down = Rotation::from_axis_angle(Vector::X, std::f64::consts::PI);
        let near = Pose::from_parts(Vector::new(0.0, 0.0, 0.23), down);
        let v = free_volume(&hand, &block, &near);
        assert!(
            (v - full * 0.3).abs() < 1e-9 * full,
            "{v} vs {}",
            full * 0.3
        );
        // Facing away: nothing within reach.
        let away = Pose::translation(0.0, 0.0, 0.23);
        assert!((free_volume(&hand, &block, &away) - full).abs() < 1e-12);
    }

    #[test]
    fn attempts_keep_a_useful_fraction_and_spread_their_contacts() {
        let hand = Hand::default();
        let mut rng = StdRng::seed_from_u64(5);
        for object in catalogue(1) {
            let grasps: Vec<Grasp> = (0..100)
                .filter_map(|_| attempt(&hand, &object, &mut rng))
                .collect();
            let mean_contacts =
                grasps.iter().map(|g| g.contacts.len()).sum::<usize>() as f64 / grasps.len() as f64;
            eprintln!(
                "{}: kept {} of 100, mean contacts {mean_contacts:.2}",
                object.name,
                grasps.len()
            );
            assert!(mean_contacts >= 2.5, "{}: {mean_contacts}", object.name);
        }
    }
}
