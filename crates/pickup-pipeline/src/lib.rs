#![doc = include_str!("../README.md")]

pub mod arm;
pub mod clearance_oracle;
pub mod display;
pub mod html;
pub mod html_report;
pub mod joint_plan;
pub mod markdown;
pub mod output;
pub mod plot;
pub mod report;
pub mod robot;
pub mod run;
pub mod scenario;
pub mod summary;
pub mod timing;
pub mod tour;
pub mod verify;

pub use scenario::Diagnostic;
