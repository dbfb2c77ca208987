//! The tutor: a task label for every grasp, from explicit rules over the object class and the
//! grasp's geometry, with the tutor's inconsistency as the rules' probabilities.
//!
//! The paper's grasps were labelled by a person looking at each one in GraspIt!. This tutor
//! first names the grasp's *region* from its contacts and approach, then draws the task from
//! that region's distribution (rows sum to 1; a task an object does not afford has 0):
//!
//! | class                  | region                                  | hand-over | pouring | tool-use | dish-washing |
//! |------------------------|-----------------------------------------|-----------|---------|----------|--------------|
//! | hammer, screwdr., knife| handle (≥ ½ of contacts on the handle)  | 0.25      | 0       | 0.75     | 0            |
//! | hammer, screwdr., knife| working part (head, shaft, blade)       | 0.92      | 0       | 0.08     | 0            |
//! | bottle                 | top (neck, or approached from above)    | 0.90      | 0.10    | 0        | 0            |
//! | bottle, glass, mug     | bottom (approached from below)          | 0.90      | 0.10    | 0        | 0            |
//! | bottle, glass, mug     | body (and a mug's handle)               | 0.25      | 0.75    | 0        | 0            |
//! | glass, mug             | top (rim, or approached from above)     | 0.10      | 0       | 0        | 0.90         |
//!
//! The table is read off the paper's description (Section V, Table I and Fig. 2), not fitted
//! to any result. A tool is used by its handle, and handed over held by its working part so the
//! receiver gets the handle. A container is poured from held on its body (a mug also by its
//! handle) with the opening free; held at the top or from below, its opening or its base is
//! covered and the grasp is one to hand it over with. Dish-washing is putting a glass or a mug
//! into the machine, held at the rim or from above; no other object is (Fig. 2: dish-washing
//! "has a very low likelihood to be associated with the other objects"). Hand-over is
//! plausible for almost any grasp — "grasps that are good for hand-over are in many cases also
//! likely to work well for the other two" — so a quarter of the grasps fit for pouring or
//! tool-use are labelled hand-over, which makes it the confusable class of the paper's Table I
//! (hand-over mistaken for pouring and tool-use). A tutor who knew each grasp's region would
//! reach about 90 % on pouring, tool-use and dish-washing and less on hand-over (the ceiling
//! `grasp generate` prints). "Approached from above/below": the approach direction within 53°
//! of −z / +z (|a_z| > 0.6). "Rim": the centre of contacts in the top 15 % of the object's
//! height.

use super::objects::{Object, ObjectClass, Role};
use super::planner::Grasp;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The four tasks of the paper, in its order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Task {
    #[serde(rename = "hand-over")]
    HandOver,
    #[serde(rename = "pouring")]
    Pouring,
    #[serde(rename = "tool-use")]
    ToolUse,
    #[serde(rename = "dish-washing")]
    DishWashing,
}

impl Task {
    pub const ALL: [Task; 4] = [
        Task::HandOver,
        Task::Pouring,
        Task::ToolUse,
        Task::DishWashing,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Task::HandOver => "hand-over",
            Task::Pouring => "pouring",
            Task::ToolUse => "tool-use",
            Task::DishWashing => "dish-washing",
        }
    }
}

/// Where an object is held, as the tutor sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Region {
    Handle,
    Working,
    Top,
    Bottom,
    Body,
}

/// The grasp's region: see the module documentation.
pub fn region(object: &Object, grasp: &Grasp) -> Region {
    let share = |role: Role| {
        grasp
            .contacts
            .iter()
            .filter(|c| object.parts[c.part].role == role)
            .count() as f64
            / grasp.contacts.len().max(1) as f64
    };
    let a = grasp.approach();
    let coc_z =
        grasp.contacts.iter().map(|c| c.point.z).sum::<f64>() / grasp.contacts.len().max(1) as f64;
    if object.class.is_tool() {
        return if share(Role::Handle) >= 0.5 {
            Region::Handle
        } else {
            Region::Working
        };
    }
    if object.class == ObjectClass::Mug && share(Role::Handle) >= 0.5 {
        return Region::Handle;
    }
    if a.z < -0.6 || share(Role::Neck) >= 0.5 || coc_z > 0.85 * object.height() {
        Region::Top
    } else if a.z > 0.6 {
        Region::Bottom
    } else {
        Region::Body
    }
}

/// The tutor's distribution over [`Task::ALL`] for a class and region (the module's table).
pub fn task_distribution(class: ObjectClass, region: Region) -> [f64; 4] {
    use ObjectClass::*;
    use Region::*;
    match (class, region) {
        (Hammer | Screwdriver | Knife, Handle) => [0.25, 0.0, 0.75, 0.0],
        (Hammer | Screwdriver | Knife, _) => [0.92, 0.0, 0.08, 0.0],
        (Glass | Mug, Top) => [0.10, 0.0, 0.0, 0.90],
        (Bottle, Top) | (_, Bottom) => [0.90, 0.10, 0.0, 0.0],
        (Bottle | Glass | Mug, _) => [0.25, 0.75, 0.0, 0.0],
    }
}

/// Whether an object class can ever be given a task (a positive entry in some region).
pub fn affords(class: ObjectClass, task: Task) -> bool {
    let t = Task::ALL.iter().position(|&x| x == task).expect("a task");
    [
        Region::Handle,
        Region::Working,
        Region::Top,
        Region::Bottom,
        Region::Body,
    ]
    .iter()
    .any(|&r| task_distribution(class, r)[t] > 0.0)
}

/// Labels one grasp.
pub fn label<R: Rng>(object: &Object, grasp: &Grasp, rng: &mut R) -> Task {
    let p = task_distribution(object.class, region(object, grasp));
    let mut x = rng.random_range(0.0..1.0);
    for (task, w) in Task::ALL.iter().zip(p) {
        if x < w {
            return *task;
        }
        x -= w;
    }
    // Round-off at the top of the range: the last task with positive weight.
    *Task::ALL
        .iter()
        .zip(p)
        .rev()
        .find(|(_, w)| *w > 0.0)
        .expect("a task")
        .0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_is_a_distribution_and_affordances_are_as_the_paper_says() {
        for class in ObjectClass::ALL {
            for r in [
                Region::Handle,
                Region::Working,
                Region::Top,
                Region::Bottom,
                Region::Body,
            ] {
                let p = task_distribution(class, r);
                assert!(
                    (p.iter().sum::<f64>() - 1.0).abs() < 1e-12,
                    "{class:?} {r:?}"
                );
            }
        }
        assert!(!affords(ObjectClass::Glass, Task::ToolUse));
        for class in [ObjectClass::Hammer, ObjectClass::Screwdriver] {
            assert!(!affords(class, Task::Pouring) && !affords(class, Task::DishWashing));
            assert!(affords(class, Task::ToolUse));
        }
        for class in [ObjectClass::Bottle, ObjectClass::Glass, ObjectClass::Mug] {
            assert!(!affords(class, Task::ToolUse) && affords(class, Task::Pouring));
        }
        assert!(affords(ObjectClass::Glass, Task::DishWashing));
        assert!(ObjectClass::ALL.iter().all(|&c| affords(c, Task::HandOver)));
    }
}
