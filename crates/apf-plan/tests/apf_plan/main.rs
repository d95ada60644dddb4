//! Integration tests of `apf-plan`: distance fields, the paper's tables, the conformance
//! suite shared by every planner.

mod certify;
mod conformance;
mod determinism;
mod fields;
mod forces;
mod hardening;
mod joint;
mod reproduction;
mod set;
