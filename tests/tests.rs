//! Integration tests, built as one binary so CI links once.

mod bad_scenarios;
#[cfg(feature = "bridge")]
mod bridge;
mod cli;
mod cluster;
mod comms;
mod determinism;
mod figures;
mod files;
mod input;
mod paper;
#[cfg(feature = "render")]
mod render;
mod rigid;
mod safety;
mod stepping;
mod torpedo;
mod util;
mod verdicts;
