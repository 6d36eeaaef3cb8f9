//! Types shared by every yawdamp binary: the zero-copy wire messages exchanged over iceoryx2
//! ([`wire`]), the participant positions and the coupling vocabulary. No I/O lives here.
//!
//! Sign conventions used everywhere in the project:
//! * damper **stroke** is the change of damper length from its mounted length, positive when the
//!   damper extends (rebound);
//! * damper **force** is positive in tension (the damper pulls its two ends together), so a
//!   dissipative damper has `force_n * stroke_velocity > 0`;
//! * vehicle lateral `y` is positive to the left looking in the running direction, `z` up.
//!
//! ```
//! use schemas::wire::{ForceInput, StrokeInput};
//! use schemas::{Algorithm, Position};
//! // One spelling of every name, in scenario files, on the command line and in the logs.
//! assert_eq!(Algorithm::parse("interface-jacobian"), Some(Algorithm::InterfaceJacobian));
//! assert_eq!(Position::parse("front_left"), Some(Position::FrontLeft));
//! // A damper extending (rebound: stroke growing) over a step, and the forces a vehicle holds.
//! let s = StrokeInput {
//!     stroke_start_m: 0.0,
//!     stroke_end_m: 1e-4,
//!     velocity_start_m_per_s: 0.1,
//!     velocity_end_m_per_s: 0.1,
//! };
//! assert!(s.stroke_end_m > s.stroke_start_m);
//! let f = ForceInput::held([1.0e3, 0.0, 0.0, 0.0]);
//! assert_eq!(f.applied(0, 0.5, 0.0, 0.0), 1.0e3);
//! ```

pub mod doc;
pub mod protocol;
pub mod time;
pub mod validate;
pub mod wire;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Version of the wire layout. A participant whose `hello` carries another version is refused.
/// Bump it on any change of a `#[repr(C)]` type in [`wire`].
pub const SCHEMA_VERSION: u32 = 3;

/// The environment variable through which the orchestrator gives its participant processes the
/// run's own directory (`<temporary directory>/yawdamp-run-<run id>`, removed at the run's end
/// whatever the outcome): where a damper unpacks an FMU. A participant whose orchestrator died
/// removes it on its way out once it is empty.
pub const RUN_DIR_ENV: &str = "YAWDAMP_RUN_DIR";

/// The four yaw-damper positions, numbered as on the wire (index into the `[f64; 4]` arrays).
/// "Front" is the leading bogie (bogie 1); "left" is +y.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Position {
    FrontLeft = 0,
    FrontRight = 1,
    RearLeft = 2,
    RearRight = 3,
}

impl Position {
    pub const ALL: [Position; 4] = [
        Position::FrontLeft,
        Position::FrontRight,
        Position::RearLeft,
        Position::RearRight,
    ];

    pub fn index(self) -> usize {
        self as usize
    }

    /// kebab-case name, as in scenario files and on the CLI (`front-left`).
    pub fn name(self) -> &'static str {
        match self {
            Position::FrontLeft => "front-left",
            Position::FrontRight => "front-right",
            Position::RearLeft => "rear-left",
            Position::RearRight => "rear-right",
        }
    }

    /// snake_case name, as in scenario tables and MCAP topics (`front_left`).
    pub fn snake(self) -> &'static str {
        match self {
            Position::FrontLeft => "front_left",
            Position::FrontRight => "front_right",
            Position::RearLeft => "rear_left",
            Position::RearRight => "rear_right",
        }
    }

    pub fn parse(s: &str) -> Option<Position> {
        let s = s.replace('_', "-");
        Position::ALL.into_iter().find(|p| p.name() == s)
    }
}

impl std::fmt::Display for Position {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Coupling algorithm of the lockstep loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Algorithm {
    /// All participants step in parallel on the outputs of t_n; the dampers see the stroke
    /// extrapolated linearly over the step from (x_n, v_n), the vehicle holds F_n.
    Jacobi,
    /// The vehicle steps first with F_n; the dampers then step on the stroke interpolated
    /// between the vehicle's t_n and t_{n+1} outputs.
    GaussSeidel,
    /// Linear-implicit (interface-Jacobian) coupling: the Jacobi schedule (all in parallel), but
    /// each damper also returns ∂F/∂s and ∂F/∂v at the end of its step, and the vehicle applies
    /// `F_n + ∂F/∂s·(s − s_ref) + ∂F/∂v·(v − v_ref)` inside its own sub-steps: the stiff part of
    /// the damper is integrated implicitly by the vehicle, so the one-step delay no longer feeds
    /// energy into the damper–frame–carbody modes. No extra round trip. The default: the one
    /// algorithm converged at 1 ms for the stiff dampers (docs/validation.md).
    #[default]
    InterfaceJacobian,
}

impl Algorithm {
    /// Every algorithm, in the order the CLI lists them.
    pub const ALL: [Algorithm; 3] = [
        Algorithm::Jacobi,
        Algorithm::GaussSeidel,
        Algorithm::InterfaceJacobian,
    ];

    /// The one spelling of the name: scenario files (serde's kebab-case, checked equal by a
    /// test), the CLI's `--algorithm` values, the log's metadata and the coupling verdict.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Jacobi => "jacobi",
            Algorithm::GaussSeidel => "gauss-seidel",
            Algorithm::InterfaceJacobian => "interface-jacobian",
        }
    }

    pub fn parse(s: &str) -> Option<Algorithm> {
        Algorithm::ALL.into_iter().find(|a| a.name() == s)
    }
}

impl std::fmt::Display for Algorithm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// FNV-1a 64-bit digest, used for parameter digests in `hello` (stable across platforms and
/// languages: an external implementation can compute it over the same JSON bytes).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_algorithm_has_one_name_in_files_cli_and_logs() {
        for a in Algorithm::ALL {
            // serde's spelling (scenario files, JSON) is `name()`, and `parse` inverts it.
            let json = serde_json_like(a);
            assert_eq!(json, a.name(), "{a:?}");
            assert_eq!(Algorithm::parse(a.name()), Some(a));
            let back: Algorithm = toml::from_str::<AlgOnly>(&format!("a = \"{}\"", a.name()))
                .unwrap()
                .a;
            assert_eq!(back, a);
        }
        assert_eq!(Algorithm::parse("jacobbi"), None);
    }

    #[derive(Serialize, Deserialize)]
    struct AlgOnly {
        a: Algorithm,
    }

    fn serde_json_like(a: Algorithm) -> String {
        let t = toml::to_string(&AlgOnly { a }).unwrap();
        t.trim()
            .trim_start_matches("a = ")
            .trim_matches('"')
            .to_string()
    }

    #[test]
    fn fnv1a64_matches_published_test_vectors() {
        // Reference values of the FNV-1a 64-bit test suite (Fowler/Noll/Vo).
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn positions_round_trip_through_names() {
        for p in Position::ALL {
            assert_eq!(Position::parse(p.name()), Some(p));
            assert_eq!(Position::parse(p.snake()), Some(p));
        }
        assert_eq!(Position::parse("middle-left"), None);
    }
}
