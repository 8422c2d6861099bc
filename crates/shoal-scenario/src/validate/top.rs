//! The top-level keys: name, duration-s, plant (seed and description need no check).

use super::Checker;
use crate::PlantKind;
use crate::raw::RawPlantKind;

/// `name`: not blank.
pub(super) fn name(c: &mut Checker<'_>, name: &str) {
    if name.trim().is_empty() {
        c.fail("name", "must not be empty");
    }
}

/// `duration-s`: within its range (at most a year of simulated time: catches unit mistakes).
pub(super) fn duration(c: &mut Checker<'_>, duration_s: f64) -> f64 {
    c.num("duration-s", duration_s)
}

/// `plant` (default rigid).
pub(super) fn plant(raw: Option<RawPlantKind>) -> PlantKind {
    match raw.unwrap_or(RawPlantKind::Rigid) {
        RawPlantKind::Ideal => PlantKind::Ideal,
        RawPlantKind::Rigid => PlantKind::Rigid,
    }
}
