//! Integration tests, built as one binary so CI links once.

mod bad_scenarios;
mod cli;
mod comms;
mod paper;
mod rigid;
mod safety;
