//! `--controller external[:IDS]`: the scenario's `[bridge]` overridden by the flags, and the
//! bridge's server (feature `bridge`; without it, asking for a controller is bad input).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use shoal::Scenario;
use shoal::scenario::{BridgeMode, BridgeOverrides, OverrideError};

use anyhow::{Context, anyhow, bail};

use super::args::BridgeArgs;

/// The overrides the flags ask for; None without `--controller`.
fn overrides(a: &BridgeArgs) -> anyhow::Result<Option<BridgeOverrides>> {
    let Some(spec) = &a.controller else {
        if a.lockstep || a.free || a.timeout_ms.is_some() || a.run_id.is_some() {
            bail!("--lockstep, --free, --timeout-ms and --run-id need --controller external");
        }
        return Ok(None);
    };
    let external = match spec.split_once(':') {
        None if spec == "external" => None,
        Some(("external", ids)) => {
            Some(ids.split(',').map(str::trim).filter(|i| !i.is_empty()).map(String::from).collect())
        }
        _ => bail!("--controller {spec}: expected \"external\" or \"external:ID,ID,…\""),
    };
    let mode = if a.free {
        Some(BridgeMode::Free)
    } else if a.lockstep {
        Some(BridgeMode::Lockstep)
    } else {
        None
    };
    Ok(Some(BridgeOverrides { external, mode, timeout_s: a.timeout_ms.map(|ms| ms / 1000.0) }))
}

/// An external controller for a run, or none.
pub struct Controller {
    #[cfg(feature = "bridge")]
    server: Option<shoal_bridge::Server>,
}

impl Controller {
    /// The scenario as the flags override it, and the controller's server (None without
    /// `--controller`); every problem is bad input, named by its flag.
    pub fn from_flags(s: Scenario, a: &BridgeArgs, interrupt: Arc<AtomicBool>) -> anyhow::Result<(Scenario, Self)> {
        let Some(o) = overrides(a)? else {
            return Ok((s, Self::none()));
        };
        let s = s.with_bridge_overrides(&o).map_err(|e| match (e, a.timeout_ms) {
            (OverrideError::Timeout(_), Some(ms)) => {
                anyhow!("--timeout-ms {ms}: must be a positive number of milliseconds")
            }
            (e, _) => anyhow::Error::new(e).context("--controller"),
        })?;
        Self::serve(s, a, interrupt)
    }

    fn none() -> Self {
        Self {
            #[cfg(feature = "bridge")]
            server: None,
        }
    }

    #[cfg(feature = "bridge")]
    fn serve(s: Scenario, a: &BridgeArgs, interrupt: Arc<AtomicBool>) -> anyhow::Result<(Scenario, Self)> {
        // What runs killed before left in shared memory goes first (their ids, any of them).
        let cleaned = shoal_bridge::cleanup_dead_runs();
        if cleaned.nodes > 0 {
            eprintln!(
                "removed the shared memory of {} dead node(s) of earlier runs ({})",
                cleaned.nodes,
                cleaned.runs.join(", ")
            );
        }
        let run_id = a.run_id.clone().unwrap_or_else(shoal_bridge::fresh_run_id);
        let server = shoal_bridge::Server::new(&run_id, &s).context("--controller")?.with_interrupt(interrupt);
        eprintln!("run id {run_id}: waiting for a controller (e.g. shoal-rust-controller --run-id {run_id})");
        Ok((s, Self { server: Some(server) }))
    }

    #[cfg(not(feature = "bridge"))]
    fn serve(_: Scenario, _: &BridgeArgs, _: Arc<AtomicBool>) -> anyhow::Result<(Scenario, Self)> {
        bail!("--controller: this shoal was built without the \"bridge\" feature")
    }

    /// The controller as the run's external seam.
    pub fn external(&mut self) -> Option<&mut dyn shoal::sim::external::External> {
        #[cfg(feature = "bridge")]
        return self.server.as_mut().map(|s| s as &mut dyn shoal::sim::external::External);
        #[cfg(not(feature = "bridge"))]
        None
    }

    /// After the run: the server's shared memory goes, and its run counter.
    pub fn close(self) {
        #[cfg(feature = "bridge")]
        if let Some(server) = self.server {
            let id = shoal::sim::external::External::run_id(&server);
            drop(server);
            shoal_bridge::remove_run_counter(&id);
        }
    }
}
