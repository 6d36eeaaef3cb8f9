//! The damper side of the protocol, without transport: turns a [`DamperCommand`] into a
//! [`DamperReply`] by calling the model. The `damper-proc` binary runs it behind iceoryx2; the
//! orchestrator's in-process mode calls the very same function, which is why both modes give
//! bit-identical results.

use crate::{Damper, DamperConfig, ModelError, StrokeInput};
use schemas::wire::{DamperCommand, DamperReply, DamperSignals, flags, kind};

/// A damper model behind the protocol state machine.
pub struct DamperHandler {
    model: Box<dyn Damper>,
    digest: u64,
    implementation: String,
    next_step: Option<u64>,
    /// Test hook: report a non-finite force from this step on (fault-injection tests).
    pub inject_nan_at_step: Option<u64>,
}

impl std::fmt::Debug for DamperHandler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "DamperHandler({})", self.implementation)
    }
}

fn ns_to_s(ns: i64) -> f64 {
    ns as f64 * 1e-9
}

impl DamperHandler {
    pub fn new(config: &DamperConfig) -> Result<Self, ModelError> {
        let model = config.build()?;
        let implementation = model.implementation().to_string();
        Ok(Self { model, digest: config.digest(), implementation, next_step: None, inject_nan_at_step: None })
    }

    pub fn implementation(&self) -> &str {
        &self.implementation
    }

    fn ok(&self, cmd: &DamperCommand, t_ns: i64, s: DamperSignals) -> DamperReply {
        DamperReply::ok(cmd.kind, cmd.step, t_ns, self.digest, &self.implementation, s)
    }

    fn err(&self, cmd: &DamperCommand, msg: &str) -> DamperReply {
        DamperReply::error(cmd.kind, cmd.step, cmd.t_ns, &self.implementation, msg)
    }

    /// Handles one command; the flag is true when the participant must stop after replying.
    pub fn handle(&mut self, cmd: &DamperCommand) -> (DamperReply, bool) {
        if cmd.schema_version != schemas::SCHEMA_VERSION {
            let m = format!("schema version {} received, {} spoken here", cmd.schema_version, schemas::SCHEMA_VERSION);
            return (self.err(cmd, &m), true);
        }
        match cmd.kind {
            kind::HELLO => (self.ok(cmd, cmd.t_ns, DamperSignals::default()), false),
            kind::INITIALIZE => {
                let s = self.model.initialize(cmd.stroke_start_m, cmd.velocity_start_m_per_s);
                self.next_step = Some(cmd.step);
                (self.ok(cmd, cmd.t_ns, s), false)
            }
            kind::STEP => {
                if self.next_step != Some(cmd.step) {
                    let m = format!("step {} received, expected {:?}", cmd.step, self.next_step);
                    return (self.err(cmd, &m), true);
                }
                if cmd.dt_ns <= 0 {
                    return (self.err(cmd, &format!("dt_ns = {} must be > 0", cmd.dt_ns)), true);
                }
                let input = StrokeInput::from_command(cmd);
                let dt_s = ns_to_s(cmd.dt_ns);
                let mut s = if cmd.flags & flags::JACOBIAN != 0 { self.model.step_with_jacobian(&input, dt_s) } else { self.model.step(&input, dt_s) };
                if self.inject_nan_at_step.is_some_and(|n| cmd.step >= n) {
                    s.force_n = f64::NAN;
                }
                self.next_step = Some(cmd.step + 1);
                (self.ok(cmd, cmd.t_ns + cmd.dt_ns, s), false)
            }
            kind::STOP => (self.ok(cmd, cmd.t_ns, DamperSignals::default()), true),
            other => (self.err(cmd, &format!("unknown command kind {other}")), true),
        }
    }
}
