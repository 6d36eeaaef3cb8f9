//! The vehicle model chosen in a scenario (`[vehicle] model = "…"`) and its factory.

use crate::bench_rig::{BenchRig, BenchRigParams};
use crate::loco::{ContactParams, Locomotive, LocomotiveParams};
use crate::test_bogie::{TestBogie, TestBogieParams};
use crate::wheelrail::creep::{CreepParams, KalkerShe};
use crate::wheelrail::states::{WheelRailState, contact_table};
use crate::wheelrail::track::{Track, TrackSpec};
use crate::{ModelError, Vehicle};
use schemas::validate::{ConfigError, Validate};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A vehicle model selected by name with its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum VehicleConfig {
    /// The damper bench rig (prescribed sine stroke).
    BenchRig(BenchRigParams),
    /// The linear test vehicle used to verify the coupling.
    TestBogie(TestBogieParams),
    /// The Bo'-Bo' locomotive on a track (the reference locomotive on the reference study's
    /// tracks).
    Locomotive(Box<LocomotiveConfig>),
}

/// The locomotive, its wheel–rail state, its track and its speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LocomotiveConfig {
    /// Constant running speed, km/h.
    pub speed_km_per_h: f64,
    /// Wheel–rail state by EN 15302 conicity at 3 mm: `low` (0.04), `normal` (0.10), `high`
    /// (0.70); the shipped wheel profiles on UIC60 1:40 (vehicle-proc/data).
    pub wheel_rail: WheelRailState,
    /// The track: segments and irregularities.
    #[serde(default)]
    pub track: TrackSpec,
    /// The multibody model's parameters (the reference locomotive's data and the ASSUMED values
    /// typical of 200 km/h Bo'-Bo' locomotives).
    #[serde(default)]
    pub params: LocomotiveParams,
    /// Elastic normal contact (track compliance).
    #[serde(default)]
    pub contact: ContactParams,
    /// Creep law (Kalker with Shen–Hedrick–Elkins saturation).
    #[serde(default)]
    pub creep: CreepParams,
}

impl LocomotiveConfig {
    pub fn speed_m_per_s(&self) -> f64 {
        self.speed_km_per_h / 3.6
    }

    /// Simulated time at which the leading wheelset reaches the end of the track, s: the model
    /// starts with the rear wheelset at the track's start (carbody centre at half the wheelset
    /// span, [`crate::loco::Locomotive::start_distance_m`]) and runs at constant speed. Past it the
    /// wheelsets run on the last track point's geometry.
    pub fn track_end_time_s(&self) -> f64 {
        let span_m = self.params.bogie_centre_distance_m + self.params.wheelbase_m;
        let length_m: f64 = self.track.segments.iter().map(|s| s.length_m()).sum();
        (length_m - span_m) / self.speed_m_per_s()
    }

    /// Builds the model: the contact table of the state, the creep law, the track (a measured
    /// irregularity file path is taken relative to the working directory).
    pub fn build(&self) -> Result<Locomotive, ModelError> {
        let contact = Arc::new(contact_table(self.wheel_rail));
        let creep = Arc::new(KalkerShe { params: self.creep });
        let track = Track::build(&self.track, None)
            .map_err(|e| ModelError::Build(format!("vehicle.track: {e}")))?;
        Locomotive::with_contact_params(
            self.params,
            self.contact,
            contact,
            creep,
            Arc::new(track),
            self.speed_m_per_s(),
        )
    }

    /// Simulated time for the leading wheelset to reach the end of the track, s.
    pub fn track_time_s(&self) -> Result<f64, ModelError> {
        let l = self.build()?;
        Ok((l.end_distance_m() - l.start_distance_m()) / self.speed_m_per_s())
    }
}

impl Validate for LocomotiveConfig {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        schemas::validate::in_range(path, "speed_km_per_h", self.speed_km_per_h, 1.0, 500.0)?;
        self.track
            .validate(&schemas::validate::join(path, "track"))?;
        self.params
            .validate(&schemas::validate::join(path, "params"))?;
        self.creep
            .validate(&schemas::validate::join(path, "creep"))?;
        schemas::validate::positive(
            &schemas::validate::join(path, "contact"),
            "normal_stiffness_n_per_m",
            self.contact.normal_stiffness_n_per_m,
        )?;
        schemas::validate::non_negative(
            &schemas::validate::join(path, "contact"),
            "normal_damping_ns_per_m",
            self.contact.normal_damping_ns_per_m,
        )
    }
}

impl VehicleConfig {
    pub fn model_name(&self) -> &'static str {
        match self {
            VehicleConfig::BenchRig(_) => "bench-rig",
            VehicleConfig::TestBogie(_) => "test-bogie",
            VehicleConfig::Locomotive(_) => "locomotive",
        }
    }

    // Capabilities: what a vehicle model has, asked of the configuration so that its users (the
    // orchestrator) never match on the model's kind. A new vehicle says here what it has.

    /// The track the vehicle runs on, if it runs on one (the locomotive; the bench rig and the
    /// test bogie have none).
    pub fn track(&self) -> Option<&TrackSpec> {
        match self {
            VehicleConfig::Locomotive(l) => Some(&l.track),
            VehicleConfig::BenchRig(_) | VehicleConfig::TestBogie(_) => None,
        }
    }

    /// The track, to change it (a study's `seed` override); `None` for a vehicle without one.
    pub fn track_mut(&mut self) -> Option<&mut TrackSpec> {
        match self {
            VehicleConfig::Locomotive(l) => Some(&mut l.track),
            VehicleConfig::BenchRig(_) | VehicleConfig::TestBogie(_) => None,
        }
    }

    /// The wheel–rail state of a vehicle with wheel–rail contact (the locomotive).
    pub fn wheel_rail(&self) -> Option<WheelRailState> {
        match self {
            VehicleConfig::Locomotive(l) => Some(l.wheel_rail),
            VehicleConfig::BenchRig(_) | VehicleConfig::TestBogie(_) => None,
        }
    }

    /// The wheel–rail state, to change it (a study's `wheel_rail` override); `None` for a
    /// vehicle without wheel–rail contact.
    pub fn wheel_rail_mut(&mut self) -> Option<&mut WheelRailState> {
        match self {
            VehicleConfig::Locomotive(l) => Some(&mut l.wheel_rail),
            VehicleConfig::BenchRig(_) | VehicleConfig::TestBogie(_) => None,
        }
    }

    /// Whether the vehicle reports wheel–rail forces (vertical wheel loads Q, so that wheel
    /// lift can be watched); the others report Q = 0.
    pub fn has_wheel_lift(&self) -> bool {
        self.wheel_rail().is_some()
    }

    /// Whether the vehicle has the ride and safety metrics of `crate::metrics` (carbody and
    /// frame accelerations, Y/Q, wheel forces): a vehicle with wheel–rail contact.
    pub fn has_ride_metrics(&self) -> bool {
        self.wheel_rail().is_some()
    }

    /// Whether the vehicle needs a damper at every position (the locomotive and the test bogie
    /// carry four; the bench rig drives whichever dampers it is given).
    pub fn needs_every_damper(&self) -> bool {
        match self {
            VehicleConfig::BenchRig(_) => false,
            VehicleConfig::TestBogie(_) | VehicleConfig::Locomotive(_) => true,
        }
    }

    /// Simulated time at which the leading wheelset reaches the end of the track, s
    /// ([`LocomotiveConfig::track_end_time_s`]); `None` without a track.
    pub fn track_end_time_s(&self) -> Option<f64> {
        match self {
            VehicleConfig::Locomotive(l) => Some(l.track_end_time_s()),
            VehicleConfig::BenchRig(_) | VehicleConfig::TestBogie(_) => None,
        }
    }

    pub fn build(&self) -> Result<Box<dyn Vehicle>, ModelError> {
        self.validate("")?;
        Ok(match self {
            VehicleConfig::BenchRig(p) => Box::new(BenchRig::new(*p)),
            VehicleConfig::TestBogie(p) => Box::new(TestBogie::new(*p)),
            VehicleConfig::Locomotive(c) => Box::new(c.build()?),
        })
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("vehicle configuration serialises")
    }

    pub fn digest(&self) -> u64 {
        schemas::fnv1a64(self.to_json().as_bytes())
    }
}

impl Validate for VehicleConfig {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        match self {
            VehicleConfig::BenchRig(p) => p.validate(path),
            VehicleConfig::TestBogie(p) => p.validate(path),
            VehicleConfig::Locomotive(c) => c.validate(path),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The capabilities follow the model: only the locomotive has a track, a wheel–rail state
    /// (readable and settable), wheel-lift reporting and the ride metrics, and its track end
    /// time is the one of its configuration; every vehicle but the bench rig needs four dampers. Validated against the models' documented outputs
    /// (the bench rig and the test bogie report no wheel–rail forces).
    #[test]
    fn capabilities_follow_the_vehicle_model() {
        let mut loco = VehicleConfig::Locomotive(Box::new(LocomotiveConfig {
            speed_km_per_h: 100.0,
            wheel_rail: WheelRailState::Normal,
            track: TrackSpec::default(),
            params: Default::default(),
            contact: Default::default(),
            creep: Default::default(),
        }));
        assert!(loco.has_wheel_lift() && loco.has_ride_metrics() && loco.needs_every_damper());
        assert_eq!(loco.wheel_rail(), Some(WheelRailState::Normal));
        assert!(loco.track().is_some());
        let VehicleConfig::Locomotive(l) = &loco else {
            unreachable!()
        };
        assert_eq!(loco.track_end_time_s(), Some(l.track_end_time_s()));
        *loco.wheel_rail_mut().unwrap() = WheelRailState::High;
        assert_eq!(loco.wheel_rail(), Some(WheelRailState::High));
        assert!(!VehicleConfig::BenchRig(BenchRigParams::default()).needs_every_damper());
        assert!(VehicleConfig::TestBogie(TestBogieParams::default()).needs_every_damper());
        for mut other in [
            VehicleConfig::BenchRig(BenchRigParams::default()),
            VehicleConfig::TestBogie(TestBogieParams::default()),
        ] {
            assert!(
                !other.has_wheel_lift() && !other.has_ride_metrics(),
                "{}",
                other.model_name()
            );
            assert!(
                other.wheel_rail().is_none()
                    && other.wheel_rail_mut().is_none()
                    && other.track().is_none()
                    && other.track_end_time_s().is_none()
            );
        }
    }
}
