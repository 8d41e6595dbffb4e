//! The `muplace` command-line tool.
fn main() {}
