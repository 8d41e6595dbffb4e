//! # muplace
//!
//! Facade over the muplace crates.
pub use muplace_core as core;
