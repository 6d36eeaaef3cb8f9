//! The vehicle side of the protocol, without transport (see `damper_proc::participant`): the
//! `vehicle-proc` binary and the orchestrator's in-process mode call the same function.

use crate::{ForceInput, ModelError, Vehicle, VehicleConfig};
use schemas::wire::{VehicleCommand, VehicleReply, VehicleSignals, kind};

/// A vehicle model behind the protocol state machine.
pub struct VehicleHandler {
    model: Box<dyn Vehicle>,
    digest: u64,
    implementation: String,
    next_step: Option<u64>,
    /// Test hook: report a non-finite damper stroke from this step on (fault-injection tests).
    pub inject_nan_at_step: Option<u64>,
}

impl std::fmt::Debug for VehicleHandler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "VehicleHandler({})", self.implementation)
    }
}

impl VehicleHandler {
    pub fn new(config: &VehicleConfig) -> Result<Self, ModelError> {
        let model = config.build()?;
        let implementation = model.implementation().to_string();
        Ok(Self { model, digest: config.digest(), implementation, next_step: None, inject_nan_at_step: None })
    }

    pub fn implementation(&self) -> &str {
        &self.implementation
    }

    fn err(&self, cmd: &VehicleCommand, msg: &str) -> VehicleReply {
        VehicleReply::error(cmd.kind, cmd.step, cmd.t_ns, &self.implementation, msg)
    }

    /// Handles one command; the flag is true when the participant must stop after replying.
    pub fn handle(&mut self, cmd: &VehicleCommand) -> (VehicleReply, bool) {
        if cmd.schema_version != schemas::SCHEMA_VERSION {
            let m = format!("schema version {} received, {} spoken here", cmd.schema_version, schemas::SCHEMA_VERSION);
            return (self.err(cmd, &m), true);
        }
        let ok = |s: VehicleSignals, t_ns: i64| VehicleReply::ok(cmd.kind, cmd.step, t_ns, self.digest, &self.implementation, s);
        match cmd.kind {
            kind::HELLO => (ok(VehicleSignals::default(), cmd.t_ns), false),
            kind::INITIALIZE => {
                let s = self.model.initialize();
                self.next_step = Some(cmd.step);
                (VehicleReply::ok(cmd.kind, cmd.step, cmd.t_ns, self.digest, &self.implementation, s), false)
            }
            kind::STEP => {
                if self.next_step != Some(cmd.step) {
                    let m = format!("step {} received, expected {:?}", cmd.step, self.next_step);
                    return (self.err(cmd, &m), true);
                }
                if cmd.dt_ns <= 0 {
                    return (self.err(cmd, &format!("dt_ns = {} must be > 0", cmd.dt_ns)), true);
                }
                let forces = ForceInput::from_command(cmd);
                let mut s = self.model.step(&forces, cmd.dt_ns as f64 * 1e-9);
                if self.inject_nan_at_step.is_some_and(|n| cmd.step >= n) {
                    s.damper_stroke_m[0] = f64::NAN;
                }
                self.next_step = Some(cmd.step + 1);
                (VehicleReply::ok(cmd.kind, cmd.step, cmd.t_ns + cmd.dt_ns, self.digest, &self.implementation, s), false)
            }
            kind::STOP => (ok(VehicleSignals::default(), cmd.t_ns), true),
            other => (self.err(cmd, &format!("unknown command kind {other}")), true),
        }
    }
}
