//! Typed indices into a [`Robot`](crate::Robot)'s links and joints. A link index, a joint
//! index, a body index and a coordinate ([`Dof`](crate::multibody::mimic::Dof)) are all
//! small integers, and on a robot with fixed or mimic joints they differ for the same
//! link; a distinct type for each keeps one from being used for another.
//!
//! Each indexes slices and vectors of per-link (per-joint) values directly:
//!
//! ```
//! use biped_model::Model;
//! use biped_model::kinematics::{forward_kinematics, update_link_poses};
//! let robot = Model::thesis().robot;
//! let mut data = biped_model::Data::new(&robot);
//! forward_kinematics(&robot, &mut data, &[0.0; 8]).unwrap();
//! update_link_poses(&robot, &mut data);
//! let toe = robot.link_index("right_toe").unwrap();
//! assert_eq!(robot.links[toe].name, "right_toe");
//! // At rest the right toe is at the hip (x = P = 1), a thigh and a shank down, a foot ahead.
//! assert!((data.link_pose[toe].translation - nalgebra::Vector3::new(1.0, 0.5, -4.0)).norm() < 1e-12);
//! let knee = robot.joint_index("right_knee").unwrap();
//! assert_eq!((knee.index(), robot.joints[knee].child_link.as_str()), (2, "right_shank"));
//! ```

use std::ops::{Index, IndexMut};

macro_rules! typed_index {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(usize);

        impl $name {
            #[inline(always)]
            pub const fn new(index: usize) -> $name {
                $name(index)
            }

            /// The position in the robot's list.
            #[inline(always)]
            pub const fn index(self) -> usize {
                self.0
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                self.0.fmt(f)
            }
        }

        impl<T> Index<$name> for [T] {
            type Output = T;
            #[inline(always)]
            fn index(&self, i: $name) -> &T {
                &self[i.0]
            }
        }

        impl<T> IndexMut<$name> for [T] {
            #[inline(always)]
            fn index_mut(&mut self, i: $name) -> &mut T {
                &mut self[i.0]
            }
        }

        impl<T> Index<$name> for Vec<T> {
            type Output = T;
            #[inline(always)]
            fn index(&self, i: $name) -> &T {
                &self[i.0]
            }
        }

        impl<T> IndexMut<$name> for Vec<T> {
            #[inline(always)]
            fn index_mut(&mut self, i: $name) -> &mut T {
                &mut self[i.0]
            }
        }
    };
}

typed_index!(
    /// A link of the robot, moving or merged into its body by a fixed joint: a position in
    /// `robot.links` and in `data.link_pose` (the description's link order). It is also a
    /// frame ([`FrameId`](crate::algorithm::frame_jacobian::FrameId)). Not a body index: a
    /// merged link shares its body with the moving link that carries it.
    LinkIndex
);

typed_index!(
    /// A moving joint of the tree, mimic joints included: a position in `robot.joints` and in
    /// a full joint vector (one value per moving joint). Joint j moves body j + 1. Not a
    /// coordinate: with mimic joints the independent coordinates ([`Dof`](crate::multibody::mimic::Dof))
    /// are fewer.
    JointIndex
);
