//! The observation streams of the grasp world: what is measured of each object (O), each
//! planned grasp (A) and each hand–object configuration (C).
//!
//! | stream | group | dims | what |
//! |--------|-------|------|------|
//! | `obcl`  | O | discrete (6) | object class |
//! | `size`  | O | 3  | bounding-box extents x, y, z (m) |
//! | `cvex`  | O | 1  | convexity: volume / convex-hull volume |
//! | `shape` | O | 3  | elongation 1 − √(λ₂/λ₁), flatness 1 − √(λ₃/λ₂) of the solid's second moments λ₁ ≥ λ₂ ≥ λ₃, and the centroid's height as a fraction of the object's height |
//! | `upos`  | A | 3  | grasp position: the palm centre in the object frame, in units of the object's height (its extent along the main axis) |
//! | `dir`   | A | 9  | hand orientation: the hand's rotation matrix, row by row (its third column is the approach direction) |
//! | `fcfg`  | A | 20 | final joint angles, thumb, index, middle, ring, little, 4 each (rad) |
//! | `coc`   | C | 3  | centre of the contact points (m, object frame) |
//! | `fvol`  | C | 1  | free volume between palm and object (cm³), see [`free_volume`](super::planner::free_volume) |
//! | `cont`  | C | 2  | number of links in contact, and the RMS distance of the contacts from their centre (m) |
//! | `task`  | T | discrete (4) | the tutor's label |

use super::hand::{DIGITS, DOF};
use super::objects::Object;
use super::planner::Grasp;
use crate::dataset::{StreamKind, StreamSpec};
use parry3d_f64::math::{Mat3, SymmetricEigen3, Vector};

/// Voxel grid (per side) for volumes and moments.
const VOLUME_CELLS: usize = 48;

/// The O streams of one object.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectFeatures {
    pub size: [f64; 3],
    pub cvex: f64,
    pub shape: [f64; 3],
}

/// The A and C streams of one grasp.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspFeatures {
    pub upos: [f64; 3],
    pub dir: [f64; 9],
    pub fcfg: [f64; DOF],
    pub coc: [f64; 3],
    pub fvol: f64,
    pub cont: [f64; 2],
}

/// Measures an object.
pub fn object_features(object: &Object) -> ObjectFeatures {
    let (lo, hi) = object.aabb;
    let moments = object.volume_and_moments(VOLUME_CELLS);
    let (hull_points, hull_triangles) =
        parry3d_f64::transformation::convex_hull(&object.mesh.vertices);
    let hull_volume: f64 = hull_triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| hull_points[i as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    let c = moments.covariance;
    let cov = Mat3::from_cols(
        Vector::new(c[0][0], c[1][0], c[2][0]),
        Vector::new(c[0][1], c[1][1], c[2][1]),
        Vector::new(c[0][2], c[1][2], c[2][2]),
    );
    let mut lambda = SymmetricEigen3::new(cov).eigenvalues.to_array();
    lambda.sort_by(|a, b| b.total_cmp(a));
    let [l1, l2, l3] = lambda.map(|l| l.max(0.0));
    ObjectFeatures {
        size: (hi - lo).to_array(),
        cvex: (moments.volume / hull_volume).min(1.0),
        shape: [
            1.0 - (l2 / l1).sqrt(),
            1.0 - (l3 / l2).sqrt(),
            (moments.centroid.z - lo.z) / (hi.z - lo.z),
        ],
    }
}

/// Measures a grasp of an object measured as `object`.
///
/// `upos` is the palm centre relative to the object's size — the object frame scaled by the
/// object's height, so that z = 1 is the top of every object — because a grasp *position* is
/// the same action on models of different sizes only in those units: the rim of a short glass
/// and the body of a tall one are a few centimetres apart in metres, and a planner that
/// approaches the faces of an object's boxes (BADGr, the paper's) states where it grasps
/// relative to the box. The absolute geometry of the grasp stays in the C streams (`coc` in
/// metres). The scale is uniform, so directions from the object's centre are those in metres.
///
/// `dir` is the rotation matrix rather than a quaternion: q and −q are one orientation, and any
/// sign convention cuts the rotation group at the half-turns, putting nearby orientations at
/// opposite ends of the stream's space; the matrix is continuous, and Euclidean distance
/// between two of them is the chordal distance of the rotations, ‖R₁ − R₂‖² = 4 (1 − cos θ).
pub fn grasp_features(grasp: &Grasp, object: &ObjectFeatures) -> GraspFeatures {
    let r = Mat3::from_quat(grasp.pose.rotation.normalize());
    let dir = std::array::from_fn(|k| r.col(k % 3)[k / 3]);
    let n = grasp.contacts.len() as f64;
    let centre = grasp.contacts.iter().map(|c| c.point).sum::<Vector>() / n;
    let spread = (grasp
        .contacts
        .iter()
        .map(|c| (c.point - centre).length_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    GraspFeatures {
        upos: (grasp.pose.translation / object.size[2]).to_array(),
        dir,
        fcfg: grasp.joints,
        coc: centre.to_array(),
        fvol: grasp.free_volume * 1e6,
        cont: [n, spread],
    }
}

/// The grasp world's streams, in CSV order, with their columns and states.
pub fn stream_specs(classes: &[&str], tasks: &[&str]) -> Vec<StreamSpec> {
    let continuous =
        |name: &str, group: &str, columns: Vec<String>, description: &str| StreamSpec {
            name: name.into(),
            group: group.into(),
            kind: StreamKind::Continuous,
            columns,
            states: vec![],
            description: description.into(),
        };
    let discrete = |name: &str, group: &str, states: &[&str], description: &str| StreamSpec {
        name: name.into(),
        group: group.into(),
        kind: StreamKind::Discrete,
        columns: vec![name.into()],
        states: states.iter().map(|s| s.to_string()).collect(),
        description: description.into(),
    };
    let cols =
        |prefix: &str, parts: &[&str]| parts.iter().map(|p| format!("{prefix}_{p}")).collect();
    let fcfg = DIGITS
        .iter()
        .flat_map(|d| (0..4).map(move |j| format!("fcfg_{d}_{j}")))
        .collect();
    vec![
        discrete("obcl", "O", classes, "object class"),
        continuous(
            "size",
            "O",
            cols("size", &["x", "y", "z"]),
            "bounding-box extents (m)",
        ),
        continuous(
            "cvex",
            "O",
            vec!["cvex".into()],
            "volume / convex-hull volume",
        ),
        continuous(
            "shape",
            "O",
            cols("shape", &["elong", "flat", "zc"]),
            "elongation, flatness, centroid height fraction",
        ),
        continuous(
            "upos",
            "A",
            cols("upos", &["x", "y", "z"]),
            "palm centre in the object frame, in object heights",
        ),
        continuous(
            "dir",
            "A",
            cols(
                "dir",
                &["xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"],
            ),
            "hand rotation matrix, row by row (column z: approach)",
        ),
        continuous(
            "fcfg",
            "A",
            fcfg,
            "final joint angles (rad), thumb..little x 4",
        ),
        continuous(
            "coc",
            "C",
            cols("coc", &["x", "y", "z"]),
            "centre of contacts (m, object frame)",
        ),
        continuous(
            "fvol",
            "C",
            vec!["fvol".into()],
            "free volume between palm and object (cm^3)",
        ),
        continuous(
            "cont",
            "C",
            cols("cont", &["n", "spread"]),
            "contact count, RMS spread (m)",
        ),
        discrete("task", "T", tasks, "the tutor's task label"),
    ]
}

/// The generator's true structure over the streams: each stream's parents are the streams its
/// generating step reads (the object's hidden geometry is represented by `obcl` and `size`).
pub const TRUE_STRUCTURE: [(&str, &str); 19] = [
    ("obcl", "size"),
    ("obcl", "cvex"),
    ("obcl", "shape"),
    ("obcl", "dir"),
    ("size", "dir"),
    ("obcl", "upos"),
    ("size", "upos"),
    ("dir", "upos"),
    ("upos", "fcfg"),
    ("dir", "fcfg"),
    ("size", "fcfg"),
    ("fcfg", "coc"),
    ("upos", "coc"),
    ("upos", "fvol"),
    ("dir", "fvol"),
    ("fcfg", "cont"),
    ("obcl", "task"),
    ("coc", "task"),
    ("dir", "task"),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::objects::{ObjectClass, model};

    #[test]
    fn object_features_tell_the_classes_apart() {
        let mug = object_features(&model(ObjectClass::Mug, 0));
        let glass = object_features(&model(ObjectClass::Glass, 0));
        let hammer = object_features(&model(ObjectClass::Hammer, 0));
        // A tumbler is convex; a mug's handle and a hammer's head are not.
        assert!(glass.cvex > 0.95, "{glass:?}");
        assert!(
            mug.cvex < glass.cvex && hammer.cvex < 0.6,
            "{mug:?} {hammer:?}"
        );
        // A hammer is long and top-heavy relative to a glass.
        assert!(hammer.shape[0] > glass.shape[0]);
        assert!(hammer.shape[2] > 0.5, "{hammer:?}");
        assert!((glass.size[0] - glass.size[1]).abs() < 1e-3);
    }
}
