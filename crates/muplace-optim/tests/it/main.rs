//! Integration tests of muplace-optim.
