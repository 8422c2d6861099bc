//! One renderer per primitive. Each builds its pipeline on the shared [`Context`] when the
//! renderer is built, writes its buffers in `update` once per frame, and records its draw in
//! `draw` on the pass it belongs to (the globals' bind group is already set).
//!
//! [`Context`]: crate::context::Context

mod legend;
mod lines;
mod meshes;
mod seabed;
mod shells;

pub(crate) use legend::Legend;
pub(crate) use lines::Lines;
pub(crate) use meshes::Meshes;
pub(crate) use seabed::Seabed;
pub(crate) use shells::Shells;
