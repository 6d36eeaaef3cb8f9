//! The vehicle side of the protocol, without transport: a vehicle model behind the one protocol
//! state machine of every participant ([`schemas::protocol::Handler`], see
//! `damper_proc::participant`): the `vehicle-proc` binary and the orchestrator's in-process mode
//! call the same function.

use crate::{ModelError, Vehicle, VehicleConfig};
use schemas::protocol::{Handler, Model};
use schemas::wire::{VehicleCommand, VehicleReply, VehicleSignals};

/// A vehicle model as a protocol participant: [`Handler<VehicleModel>`].
pub type VehicleHandler = Handler<VehicleModel>;

/// A [`Vehicle`] as the protocol's [`Model`]: STEP with the command's damper forces.
pub struct VehicleModel(Box<dyn Vehicle>);

impl Model for VehicleModel {
    type Config = VehicleConfig;
    type Error = ModelError;
    type Command = VehicleCommand;
    type Reply = VehicleReply;

    fn build(config: &VehicleConfig) -> Result<Self, ModelError> {
        Ok(Self(config.build()?))
    }
    fn digest(config: &VehicleConfig) -> u64 {
        config.digest()
    }
    fn implementation(&self) -> &str {
        self.0.implementation()
    }
    fn initialize(&mut self, _cmd: &VehicleCommand) -> VehicleSignals {
        self.0.initialize()
    }
    fn step(&mut self, cmd: &VehicleCommand, dt_s: f64) -> VehicleSignals {
        self.0.step(&cmd.forces, dt_s)
    }
    fn poison(s: &mut VehicleSignals) {
        s.damper_stroke_m[0] = f64::NAN;
    }
}
