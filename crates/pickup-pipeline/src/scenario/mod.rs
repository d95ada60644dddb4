//! Scenario files: the validated model ([`Scenario`], SI inside) and its loader.
//!
//! The schema is a contract (see `scenarios/README.md`): keys are extended, never renamed.
//! Every problem (unknown key, wrong type, NaN or infinite number, a bound a leaf crate
//! would reject later, …) is collected with its key path and line, so one run of
//! `pickup validate` lists them all.

mod load;
mod model;

pub use load::{DEFAULT_TIME_LIMIT_S, bounds, load, parse};
pub use model::*;

#[cfg(test)]
mod tests;
