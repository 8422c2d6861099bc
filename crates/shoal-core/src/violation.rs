//! What kind of thing a verdict found: one enum from the judge to the reports.

use std::fmt;

use serde::{Deserialize, Serialize};

/// The kind of a violation, as `summary.json`, the sweep CSV and JUnit name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ViolationKind {
    /// The reference point entered a collision zone (the paper's notion).
    Point,
    /// An intermediate RK4 stage fell inside a collision zone: a point the vehicle never
    /// occupied, but the scheme cannot go on without the law there, so the run ends.
    Stage,
    /// The hull touched a collision sphere while the reference point was outside it.
    Hull,
    /// With `law.inflate = "hull"`, the point came inside the law's inflated radius, where the
    /// law is undefined (the hull may still be clear).
    Margin,
    /// Two hulls touched.
    Contact,
    /// Two hulls came closer than `[safety] min-separation-m`.
    Separation,
    /// The rigid plant's state became non-finite.
    Diverged,
    /// The external controller never came, died or stopped answering (unless `[bridge]
    /// require-controller = false`), or faulted under the `abort` policy.
    Controller,
}

impl ViolationKind {
    /// The name written in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            ViolationKind::Point => "point",
            ViolationKind::Stage => "stage",
            ViolationKind::Hull => "hull",
            ViolationKind::Margin => "margin",
            ViolationKind::Contact => "contact",
            ViolationKind::Separation => "separation",
            ViolationKind::Diverged => "diverged",
            ViolationKind::Controller => "controller",
        }
    }

    /// Whether it has a depth (how far inside, or how much too close): not a plant that
    /// diverged nor a controller that failed.
    pub fn has_depth(self) -> bool {
        !matches!(self, ViolationKind::Diverged | ViolationKind::Controller)
    }

    /// Whether the other party is a vehicle (contact, separation) rather than an obstacle.
    pub fn between_vehicles(self) -> bool {
        matches!(self, ViolationKind::Contact | ViolationKind::Separation)
    }
}

impl fmt::Display for ViolationKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_serialise_as_their_names() {
        for k in [
            ViolationKind::Point,
            ViolationKind::Stage,
            ViolationKind::Hull,
            ViolationKind::Margin,
            ViolationKind::Contact,
            ViolationKind::Separation,
            ViolationKind::Diverged,
            ViolationKind::Controller,
        ] {
            let json = serde_json::to_string(&k).expect("serialise");
            assert_eq!(json, format!("\"{}\"", k.as_str()));
            assert_eq!(serde_json::from_str::<ViolationKind>(&json).expect("read back"), k);
        }
    }
}
