//! # muplace-geometry: effective workspaces and μ_v
//!
//! (Being built.)
