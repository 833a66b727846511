//! Continuous-time execution of lattice plans: mecanum robots in a rapier world.
//!
//! [`mecanum`] is the wheel kinematics (nalgebra), [`walls`] turns the true map into few static
//! colliders, [`robots`] holds the rapier world, the tracking controller and the contact
//! counters. An episode with physics ([`crate::EpisodeConfig::physics`]) drives every decision's
//! hops here and senses from where the robots actually are.

pub mod mecanum;
pub mod robots;
pub mod walls;

pub use mecanum::{Mecanum, Twist, WheelSpeeds};
pub use robots::{
    ContactCounts, HopOutcome, PhysicsConfig, RobotWorld, cell_centre_m, node_centres_m,
};
pub use walls::{CellRect, wall_rects};
