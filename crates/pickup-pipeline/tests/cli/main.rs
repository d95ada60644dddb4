//! End-to-end tests of the `pickup` binary: every command, the paper's scenarios, and the
//! error paths. Results are re-checked here independently of the code under test (closed-form
//! FK from docs/PAPER.md §1, closed-form quintic optima, distances to the obstacles computed by
//! hand).

// Index loops over joints and axes mirror the tables they check.
#![allow(clippy::needless_range_loop)]

mod commands;
mod determinism;
mod errors;
mod golden;
mod loader;
mod paper;
mod reports;
mod robust;
mod support;
mod tour;
