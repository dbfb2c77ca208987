//! A 20-DoF human-like hand, as GraspIt's human hand: a palm and five digits (thumb, index,
//! middle, ring, little) of four joints each, every phalanx a capsule.
//!
//! Hand frame: origin at the centre of the palm's surface, +z the palm normal (the approach
//! direction, toward the object), +x from the wrist toward the fingers, +y toward the thumb.
//! Joint order in a configuration: thumb, index, middle, ring, little; per digit joint 0 is the
//! abduction (for the thumb: opposition, a rotation about the hand's x axis), joints 1–3 flex
//! the three phalanges toward the palm side. Angles in radians.

use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::shape::{Capsule, Cuboid};

/// Degrees of freedom.
pub const DOF: usize = 20;
/// Digits, in configuration order.
pub const DIGITS: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];

/// One digit: where it is mounted on the palm, its phalanges and joint limits.
#[derive(Clone, Debug)]
pub struct Digit {
    /// Mount in the hand frame; local +x along the straight digit, local +z the flexion side.
    pub base: Pose,
    /// Axis of joint 0 in the mount frame.
    pub abduction_axis: Vector,
    /// Phalanx lengths (proximal, middle, distal) and radii.
    pub lengths: [f64; 3],
    pub radii: [f64; 3],
    /// (low, high) limit of each joint.
    pub limits: [(f64, f64); 4],
    /// Relative closing speed of joints 1–3.
    pub speeds: [f64; 3],
}

/// The hand: palm half extents and the five digits.
#[derive(Clone, Debug)]
pub struct Hand {
    pub palm: Vector,
    pub digits: [Digit; 5],
}

/// A phalanx or the palm: what a contact is made with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Link {
    Palm,
    Phalanx { digit: usize, index: usize },
}

impl Default for Hand {
    fn default() -> Self {
        let finger = |y: f64, lengths: [f64; 3]| Digit {
            base: Pose::translation(0.045, y, -0.009),
            abduction_axis: Vector::Z,
            lengths,
            radii: [0.009, 0.0085, 0.008],
            limits: [(-0.35, 0.35), (-0.1, 1.6), (0.0, 1.75), (0.0, 1.4)],
            speeds: [1.0, 1.1, 0.8],
        };
        let thumb_x = Vector::new(0.45, 0.85, 0.0).normalize();
        let thumb_z = Vector::Z;
        let thumb_y = thumb_z.cross(thumb_x);
        let thumb_rot = Rotation::from_mat3(&parry3d_f64::math::Matrix::from_cols(
            thumb_x, thumb_y, thumb_z,
        ));
        let thumb = Digit {
            base: Pose::from_parts(Vector::new(-0.025, 0.040, -0.012), thumb_rot),
            // The hand's x axis, seen from the thumb's mount.
            abduction_axis: thumb_rot.inverse() * Vector::X,
            lengths: [0.045, 0.032, 0.028],
            radii: [0.011, 0.0095, 0.0085],
            limits: [(0.0, 1.4), (-0.2, 0.9), (0.0, 1.0), (0.0, 1.3)],
            speeds: [0.5, 0.7, 0.9],
        };
        Hand {
            palm: Vector::new(0.045, 0.042, 0.012),
            digits: [
                thumb,
                finger(0.027, [0.045, 0.025, 0.020]),
                finger(0.009, [0.050, 0.030, 0.022]),
                finger(-0.009, [0.047, 0.028, 0.021]),
                finger(-0.027, [0.037, 0.021, 0.019]),
            ],
        }
    }
}

impl Hand {
    /// The palm as a box and its pose in the hand frame (its front face is z = 0).
    pub fn palm_shape(&self) -> (Pose, Cuboid) {
        (
            Pose::translation(0.0, 0.0, -self.palm.z),
            Cuboid::new(self.palm),
        )
    }

    /// Poses (hand frame) of the three phalanx capsules of `digit` at joint angles `q`; each
    /// capsule is `Capsule::new_x` centred on its pose.
    pub fn phalanges(&self, digit: usize, q: &[f64; 4]) -> [(Pose, Capsule); 3] {
        let d = &self.digits[digit];
        let mut frame = d.base * Rotation::from_axis_angle(d.abduction_axis, q[0]);
        std::array::from_fn(|i| {
            frame *= Rotation::from_axis_angle(-Vector::Y, q[i + 1]);
            let half = d.lengths[i] / 2.0;
            let pose = frame * Pose::translation(half, 0.0, 0.0);
            frame *= Pose::translation(d.lengths[i], 0.0, 0.0);
            (pose, Capsule::new_x(half, d.radii[i]))
        })
    }

    /// Joint angles of one digit within a full configuration.
    pub fn digit_joints(config: &[f64; DOF], digit: usize) -> [f64; 4] {
        std::array::from_fn(|j| config[4 * digit + j])
    }

    /// Whether every angle of `config` is within its joint's limits.
    pub fn within_limits(&self, config: &[f64; DOF]) -> bool {
        self.digits.iter().enumerate().all(|(d, digit)| {
            (0..4).all(|j| {
                let (lo, hi) = digit.limits[j];
                (lo - 1e-12..=hi + 1e-12).contains(&config[4 * d + j])
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_digits_point_along_x_and_flexion_curls_toward_the_palm_side() {
        let hand = Hand::default();
        let straight = hand.phalanges(1, &[0.0; 4]);
        let tip = straight[2].0.translation;
        assert!((tip.y - 0.027).abs() < 1e-12 && (tip.z + 0.009).abs() < 1e-12);
        assert!((tip.x - (0.045 + 0.045 + 0.025 + 0.010)).abs() < 1e-12);
        let curled = hand.phalanges(1, &[0.0, 1.2, 1.2, 1.0]);
        // Flexion moves the fingertip in front of the palm (+z) and back toward the wrist.
        assert!(
            curled[2].0.translation.z > 0.03,
            "{:?}",
            curled[2].0.translation
        );
        assert!(curled[2].0.translation.x < tip.x - 0.04);
        // Abduction spreads the index toward the thumb side.
        let spread = hand.phalanges(1, &[0.3, 0.0, 0.0, 0.0]);
        assert!(spread[2].0.translation.y > tip.y + 0.02);
    }

    #[test]
    fn opposition_swings_the_thumb_in_front_of_the_palm() {
        let hand = Hand::default();
        let lateral = hand.phalanges(0, &[0.0; 4])[2].0.translation;
        let opposed = hand.phalanges(0, &[1.1, 0.0, 0.0, 0.0])[2].0.translation;
        assert!(lateral.z.abs() < 0.02 && lateral.y > 0.08, "{lateral:?}");
        assert!(opposed.z > 0.05, "{opposed:?}");
        // Flexing the opposed thumb moves its tip across the palm (toward -y).
        let flexed = hand.phalanges(0, &[1.1, 0.6, 0.6, 0.6])[2].0.translation;
        assert!(flexed.y < opposed.y - 0.02, "{flexed:?} vs {opposed:?}");
    }

    #[test]
    fn limits_are_checked_per_joint() {
        let hand = Hand::default();
        let mut q = [0.0; DOF];
        assert!(hand.within_limits(&q));
        q[4 * 2 + 2] = 2.0; // middle PIP beyond 1.75
        assert!(!hand.within_limits(&q));
    }
}
