//! Integration tests of muplace-core against independent oracles: finite differences, closed forms written
//! here from SPEC §1, and brute-force integrals with their own inverse kinematics.

mod properties;
mod workspace;
