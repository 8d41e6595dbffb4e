//! Integration tests of muplace-calibrate: synthetic recordings made by an independent forward kinematics
//! (written here from the family's equations with nalgebra's own rotations, sharing no code with the crate),
//! with known parameters and seeded Gaussian noise.
#![expect(
    clippy::panic,
    clippy::type_complexity,
    clippy::format_push_string,
    reason = "test helpers fail the test with a message (panic!) where a fixture cannot be built, and stay terse"
)]

mod common;
mod delta;
mod input;
mod phantom;
mod synthetic;
