//! The top-level keys: name, duration-s, plant (seed and description need no check).

use super::Checker;
use crate::PlantKind;
use crate::raw::RawPlantKind;

/// Longest duration accepted, s (a year of simulated time): catches unit mistakes.
const MAX_DURATION_S: f64 = 3.2e7;

/// `name`: not blank.
pub(super) fn name(c: &mut Checker<'_>, name: &str) {
    if name.trim().is_empty() {
        c.fail("name", "must not be empty");
    }
}

/// `duration-s`: finite, > 0, at most a year.
pub(super) fn duration(c: &mut Checker<'_>, duration_s: f64) -> f64 {
    c.positive("duration-s", duration_s, Some(MAX_DURATION_S))
}

/// `plant` (default rigid).
pub(super) fn plant(raw: Option<RawPlantKind>) -> PlantKind {
    match raw.unwrap_or(RawPlantKind::Rigid) {
        RawPlantKind::Ideal => PlantKind::Ideal,
        RawPlantKind::Rigid => PlantKind::Rigid,
    }
}
