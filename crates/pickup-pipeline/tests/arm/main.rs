//! Whole-arm planning and checking: the arm model (arm.rs) against independent capsule
//! distances, the tool-space fields' Lipschitz bound, the ground and self-collision, and
//! `run::plan` on scenes where the tool-only path's motion hits a link, every verified
//! output re-checked here at every sample with this file's own distance code.

mod independent;
mod joint;
mod model;
mod pipeline;
mod verification;
