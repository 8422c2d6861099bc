//! A scenario with some of its settings overridden from outside the file (the command line's
//! `--controller external:IDS`, `--lockstep`/`--free`, `--timeout-ms`): each override checked
//! against the scenario, with a typed error.

use crate::{BridgeMode, PlantKind, Scenario};

/// What `shoal run --controller …` changes in `[bridge]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BridgeOverrides {
    /// The vehicles the external controller flies, by id (None: the scenario's `[bridge]
    /// external`).
    pub external: Option<Vec<String>>,
    /// Lockstep or free (None: the scenario's).
    pub mode: Option<BridgeMode>,
    /// The lockstep wait per tick, s (None: the scenario's).
    pub timeout_s: Option<f64>,
}

/// An override the scenario cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OverrideError {
    /// An id that no vehicle has.
    #[error("no vehicle has the id \"{id}\" in {file}")]
    UnknownVehicle {
        /// The id.
        id: String,
        /// The scenario file.
        file: String,
    },
    /// A timeout that is not a positive number of seconds.
    #[error("{0} s: the timeout must be a positive number of seconds")]
    Timeout(f64),
    /// External controllers fly the rigid plant only.
    #[error("external controllers fly the rigid plant")]
    NotRigid,
}

impl Scenario {
    /// The scenario with `[bridge]` overridden by `o`.
    pub fn with_bridge_overrides(mut self, o: &BridgeOverrides) -> Result<Self, OverrideError> {
        if let Some(ids) = &o.external {
            let mut flags = vec![false; self.vehicles.len()];
            for id in ids {
                let i = self.vehicles.iter().position(|v| v.id.as_str() == id).ok_or_else(|| {
                    OverrideError::UnknownVehicle { id: id.clone(), file: self.source.display().to_string() }
                })?;
                flags[i] = true;
            }
            self.bridge.external = flags;
        }
        if let Some(mode) = o.mode {
            self.bridge.mode = mode;
        }
        if let Some(t) = o.timeout_s {
            if !(t > 0.0 && t.is_finite()) {
                return Err(OverrideError::Timeout(t));
            }
            self.bridge.timeout = t;
        }
        if self.plant != PlantKind::Rigid {
            return Err(OverrideError::NotRigid);
        }
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flagship() -> Scenario {
        Scenario::from_file("../../scenarios/fleet-5-bluerov2-hull-aware.toml".as_ref()).expect("flagship")
    }

    #[test]
    fn overrides_set_the_vehicles_mode_and_timeout_or_say_what_is_wrong() {
        let o = BridgeOverrides {
            external: Some(vec!["auv2".into(), "auv5".into()]),
            mode: Some(BridgeMode::Free),
            timeout_s: Some(0.25),
        };
        let s = flagship().with_bridge_overrides(&o).expect("overrides");
        assert_eq!(s.bridge.external, vec![false, true, false, false, true]);
        assert_eq!((s.bridge.mode, s.bridge.timeout), (BridgeMode::Free, 0.25));
        let unknown = BridgeOverrides { external: Some(vec!["auv9".into()]), ..Default::default() };
        let e = flagship().with_bridge_overrides(&unknown).expect_err("unknown id");
        assert!(matches!(&e, OverrideError::UnknownVehicle { id, .. } if id == "auv9"), "{e}");
        let zero = BridgeOverrides { timeout_s: Some(0.0), ..Default::default() };
        assert_eq!(flagship().with_bridge_overrides(&zero).err(), Some(OverrideError::Timeout(0.0)));
        let ideal = flagship().with_plant(PlantKind::Ideal).expect("ideal");
        assert_eq!(ideal.with_bridge_overrides(&BridgeOverrides::default()).err(), Some(OverrideError::NotRigid));
    }
}
