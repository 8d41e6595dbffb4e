//! Integration tests of the muplace CLI.
