//! Zero-copy wire messages (iceoryx2 publish-subscribe payloads).
//!
//! Every participant has two services under the run's root, `yawdamp/<run-id>/<participant>/cmd`
//! (orchestrator → participant) and `…/reply` (participant → orchestrator), see [`service_name`].
//! Each message is `#[repr(C)]` with fixed-size fields only, so an implementation in any
//! language can map it; `docs/protocol.md` lists the layouts byte by byte.
//!
//! The protocol: `HELLO` → `INITIALIZE` → `STEP` (n = 0, 1, …) → `STOP`. Every command is
//! answered by exactly one reply of the same kind and step index.

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use zerocopy::{Immutable, IntoBytes};

/// Command and reply kinds (the `kind` field).
pub mod kind {
    /// Orchestrator asks for identity; the reply carries implementation, schema version and
    /// parameter digest.
    pub const HELLO: u32 = 1;
    /// Set the initial state at `t_ns`; the reply carries the initial outputs.
    pub const INITIALIZE: u32 = 2;
    /// Advance from `t_ns` to `t_ns + dt_ns`; the reply carries the outputs at the end.
    pub const STEP: u32 = 3;
    /// End of run: the participant replies and exits with status 0.
    pub const STOP: u32 = 4;
}

/// Reply status (the `status` field).
pub mod status {
    pub const OK: u32 = 0;
    /// The participant failed; `message` says why. The run ends.
    pub const ERROR: u32 = 1;
}

/// Length of the fixed text fields.
pub const NAME_LEN: usize = 64;
pub const MESSAGE_LEN: usize = 192;

/// Service name of one direction of one participant.
pub fn service_name(run_id: &str, participant: &str, direction: Direction) -> String {
    let dir = match direction {
        Direction::Command => "cmd",
        Direction::Reply => "reply",
    };
    format!("yawdamp/{run_id}/{participant}/{dir}")
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    Command,
    Reply,
}

/// Writes `s` into a fixed, NUL-padded byte field (truncated at a char boundary).
pub fn put_str<const N: usize>(dst: &mut [u8; N], s: &str) {
    *dst = [0; N];
    let mut end = s.len().min(N);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    dst[..end].copy_from_slice(&s.as_bytes()[..end]);
}

/// Reads a fixed, NUL-padded byte field.
pub fn get_str<const N: usize>(src: &[u8; N]) -> String {
    let end = src.iter().position(|&b| b == 0).unwrap_or(N);
    String::from_utf8_lossy(&src[..end]).into_owned()
}

/// The first 32 bytes of every command: what to do, for which step, over which time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, IntoBytes, Immutable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
pub struct CommandHeader {
    /// One of [`kind`].
    pub kind: u32,
    pub schema_version: u32,
    /// Step index n (0-based); for HELLO/INITIALIZE/STOP the index of the next step.
    pub step: u64,
    /// Simulation time at the start of the step, ns.
    pub t_ns: i64,
    /// Step length, ns.
    pub dt_ns: i64,
}

impl CommandHeader {
    /// A header of `kind` for `step` at `t_ns` over `dt_ns`, in this schema version.
    pub fn new(kind: u32, step: u64, t_ns: i64, dt_ns: i64) -> Self {
        Self {
            kind,
            schema_version: crate::SCHEMA_VERSION,
            step,
            t_ns,
            dt_ns,
        }
    }
}

/// The first 104 bytes of every reply: which command it answers, how it went, who answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, IntoBytes, Immutable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
pub struct ReplyHeader {
    /// The kind of the command answered ([`kind`]).
    pub kind: u32,
    /// One of [`status`].
    pub status: u32,
    /// The step index of the command answered.
    pub step: u64,
    /// Simulation time of the outputs (end of the step for STEP), ns.
    pub t_ns: i64,
    pub schema_version: u32,
    pub _reserved: u32,
    /// Digest of the parameters the participant runs with (FNV-1a 64 of its JSON config).
    pub param_digest: u64,
    /// Implementation name, NUL-padded UTF-8.
    pub implementation: [u8; NAME_LEN],
}

/// The last 16 bytes of every message, set by the sender's transport ([`Sealed::seal`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, IntoBytes, Immutable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
pub struct Seal {
    /// Per-link message counter (0, 1, … in each direction).
    pub seq: u64,
    /// [`checksum`] of every byte of the message before this field.
    pub checksum: u64,
}

/// The stroke imposed on a damper over one coupling step `[t_n, t_n + dt]`: the damper
/// command's input, and the very value a damper model is stepped with (`damper_proc::Damper`).
#[derive(Debug, Clone, Copy, PartialEq, Default, IntoBytes, Immutable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
pub struct StrokeInput {
    /// Stroke at t_n and at t_n + dt (Jacobi: extrapolated by the orchestrator), m.
    pub stroke_start_m: f64,
    pub stroke_end_m: f64,
    /// Stroke velocity at t_n and at t_n + dt, m/s.
    pub velocity_start_m_per_s: f64,
    pub velocity_end_m_per_s: f64,
}

impl StrokeInput {
    /// Stroke and stroke velocity at fraction `s ∈ [0, 1]` of a step of `dt_s`, by cubic
    /// Hermite interpolation of the end values (exact for a cubic stroke, C¹ across steps).
    #[inline]
    pub fn at(&self, s: f64, dt_s: f64) -> (f64, f64) {
        let (x0, x1) = (self.stroke_start_m, self.stroke_end_m);
        let (m0, m1) = (
            self.velocity_start_m_per_s * dt_s,
            self.velocity_end_m_per_s * dt_s,
        );
        let s2 = s * s;
        let s3 = s2 * s;
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        let x = h00 * x0 + h10 * m0 + h01 * x1 + h11 * m1;
        let dh00 = 6.0 * s2 - 6.0 * s;
        let dh10 = 3.0 * s2 - 4.0 * s + 1.0;
        let dh01 = -6.0 * s2 + 6.0 * s;
        let dh11 = 3.0 * s2 - 2.0 * s;
        let v = if dt_s > 0.0 {
            (dh00 * x0 + dh10 * m0 + dh01 * x1 + dh11 * m1) / dt_s
        } else {
            self.velocity_end_m_per_s
        };
        (x, v)
    }

    /// A constant-velocity step from `(x, v)` over `dt_s` (Jacobi extrapolation).
    #[inline]
    pub fn extrapolated(stroke_m: f64, velocity_m_per_s: f64, dt_s: f64) -> Self {
        Self {
            stroke_start_m: stroke_m,
            stroke_end_m: stroke_m + velocity_m_per_s * dt_s,
            velocity_start_m_per_s: velocity_m_per_s,
            velocity_end_m_per_s: velocity_m_per_s,
        }
    }
}

/// Orchestrator → damper.
#[derive(Debug, Clone, Copy, PartialEq, IntoBytes, Immutable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
#[cfg_attr(feature = "iceoryx2", type_name("yawdamp::DamperCommand"))]
pub struct DamperCommand {
    pub header: CommandHeader,
    /// The stroke over the step (STEP; INITIALIZE uses the start values).
    pub stroke: StrokeInput,
    /// Bit set of [`flags`]: what the orchestrator asks for besides the force (STEP only).
    pub flags: u32,
    pub _reserved: u32,
    pub seal: Seal,
}

/// Bits of [`DamperCommand::flags`].
pub mod flags {
    /// Reply with the interface Jacobian (`dforce_dstroke_n_per_m`, `dforce_dvelocity_ns_per_m`)
    /// at the end of the step. A damper that cannot compute it replies zeros (the vehicle then
    /// holds the force over the step, as in Jacobi).
    pub const JACOBIAN: u32 = 1;
}

/// Outputs of a damper at the end of a step (also the in-process model output).
#[derive(
    Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema, IntoBytes, Immutable,
)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
#[cfg_attr(feature = "iceoryx2", type_name("yawdamp::DamperSignals"))]
pub struct DamperSignals {
    /// Axial force, N, positive in tension.
    pub force_n: f64,
    /// Rebound-chamber pressure, Pa (0 for non-hydraulic models).
    pub pressure_rebound_pa: f64,
    /// Compression-chamber pressure, Pa (0 for non-hydraulic models).
    pub pressure_compression_pa: f64,
    /// Reservoir pressure, Pa (0 for non-hydraulic models).
    pub pressure_reservoir_pa: f64,
    /// FSD auxiliary-piston travel of the rebound valve, m (0 without FSD).
    pub aux_travel_rebound_m: f64,
    /// FSD auxiliary-piston travel of the compression valve, m (0 without FSD).
    pub aux_travel_compression_m: f64,
    /// Flow through the FSD bypass of the rebound valve, m³/s (0 without FSD).
    pub fsd_flow_rebound_m3_per_s: f64,
    /// Flow through the FSD bypass of the compression valve, m³/s (0 without FSD).
    pub fsd_flow_compression_m3_per_s: f64,
    /// Oil-column (piston) displacement relative to the damper body, m: stroke minus the joint
    /// deflection.
    pub piston_stroke_m: f64,
    /// Interface Jacobian ∂F/∂s at the end of the step (only when asked by [`flags::JACOBIAN`],
    /// otherwise 0): how the force changes with the stroke over the next coupling step, N/m (for
    /// a spring-like element the discrete-step stiffness).
    pub dforce_dstroke_n_per_m: f64,
    /// Interface Jacobian ∂F/∂v at the end of the step (only when asked by [`flags::JACOBIAN`],
    /// otherwise 0): how the force changes with the stroke velocity, N·s/m.
    pub dforce_dvelocity_ns_per_m: f64,
    /// Oil temperature, °C (the hydraulic models' lumped thermal state; 0 for models without
    /// one: Maxwell, dashpot, external dampers that do not model it).
    pub oil_temperature_c: f64,
}

/// Damper → orchestrator.
#[derive(Debug, Clone, Copy, PartialEq, IntoBytes, Immutable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
#[cfg_attr(feature = "iceoryx2", type_name("yawdamp::DamperReply"))]
pub struct DamperReply {
    pub header: ReplyHeader,
    pub signals: DamperSignals,
    /// Error text when `header.status == ERROR`, NUL-padded UTF-8.
    pub message: [u8; MESSAGE_LEN],
    pub seal: Seal,
}

/// The four damper forces over one coupling step (index = [`crate::Position`]), N, tension
/// positive: a line in time between start and end, plus, for interface-Jacobian coupling, a
/// linear correction from the vehicle's own damper stroke and velocity ([`ForceInput::applied`]).
/// The vehicle command's input, and the very value a vehicle model is stepped with.
#[derive(Debug, Clone, Copy, PartialEq, Default, IntoBytes, Immutable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
pub struct ForceInput {
    /// Damper forces at t_n and t_n + dt, N. Jacobi and vehicle-first Gauss-Seidel pass F_n in
    /// both.
    pub damper_force_start_n: [f64; 4],
    pub damper_force_end_n: [f64; 4],
    /// Interface-Jacobian coupling: the force the vehicle applies at damper `i` over the step is
    /// `F_i(t) + K_i (s_i(t) − s_ref_i) + C_i (v_i(t) − v_ref_i)` with `F_i(t)` the line between
    /// the two force fields above, `s_i, v_i` the vehicle's own damper stroke and velocity, K
    /// (N/m) and C (N·s/m) the damper's reported derivatives and `s_ref, v_ref` (m, m/s) the
    /// stroke and velocity the damper was driven to when it computed F. All zero for Jacobi and
    /// Gauss-Seidel (force held).
    pub damper_stiffness_n_per_m: [f64; 4],
    pub damper_damping_ns_per_m: [f64; 4],
    pub damper_stroke_ref_m: [f64; 4],
    pub damper_velocity_ref_m_per_s: [f64; 4],
}

impl ForceInput {
    /// Forces at fraction `s ∈ [0, 1]` of the step, before the Jacobian correction.
    #[inline]
    pub fn at(&self, s: f64) -> [f64; 4] {
        core::array::from_fn(|i| {
            self.damper_force_start_n[i]
                + s * (self.damper_force_end_n[i] - self.damper_force_start_n[i])
        })
    }

    /// The force to apply at damper `i` at fraction `s` of the step when the vehicle's own damper
    /// stroke and velocity there are `stroke_m`, `velocity_m_per_s`:
    /// `F_i(s) + K_i (stroke − s_ref_i) + C_i (velocity − v_ref_i)` (the correction is 0 for
    /// Jacobi and Gauss-Seidel, whose K and C are 0).
    #[inline]
    pub fn applied(&self, i: usize, s: f64, stroke_m: f64, velocity_m_per_s: f64) -> f64 {
        self.damper_force_start_n[i]
            + s * (self.damper_force_end_n[i] - self.damper_force_start_n[i])
            + self.damper_stiffness_n_per_m[i] * (stroke_m - self.damper_stroke_ref_m[i])
            + self.damper_damping_ns_per_m[i]
                * (velocity_m_per_s - self.damper_velocity_ref_m_per_s[i])
    }

    /// Forces held constant over the step.
    #[inline]
    pub fn held(f: [f64; 4]) -> Self {
        Self {
            damper_force_start_n: f,
            damper_force_end_n: f,
            ..Self::default()
        }
    }
}

/// Orchestrator → vehicle.
#[derive(Debug, Clone, Copy, PartialEq, IntoBytes, Immutable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
#[cfg_attr(feature = "iceoryx2", type_name("yawdamp::VehicleCommand"))]
pub struct VehicleCommand {
    pub header: CommandHeader,
    /// The damper forces over the step (STEP).
    pub forces: ForceInput,
    pub seal: Seal,
}

/// Outputs of a vehicle (or bench rig) at the end of a step.
#[derive(
    Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema, IntoBytes, Immutable,
)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
#[cfg_attr(feature = "iceoryx2", type_name("yawdamp::VehicleSignals"))]
pub struct VehicleSignals {
    /// Damper stroke (length change) and its rate at each position, m and m/s.
    pub damper_stroke_m: [f64; 4],
    pub damper_velocity_m_per_s: [f64; 4],
    /// Distance travelled along the track, m, and speed, m/s.
    pub distance_m: f64,
    pub speed_m_per_s: f64,
    /// Carbody floor lateral acceleration above bogie 1 and bogie 2 centres, m/s².
    pub carbody_lateral_accel_m_per_s2: [f64; 2],
    /// Carbody floor vertical acceleration above the bogie centres, m/s².
    pub carbody_vertical_accel_m_per_s2: [f64; 2],
    /// Carbody lateral displacement and yaw relative to the track frame, m and rad.
    pub carbody_lateral_m: f64,
    pub carbody_yaw_rad: f64,
    /// Bogie frame lateral acceleration (at the frame centre), m/s², frames 1 and 2.
    pub frame_lateral_accel_m_per_s2: [f64; 2],
    /// Bogie frame lateral displacement and yaw relative to the track, m and rad.
    pub frame_lateral_m: [f64; 2],
    pub frame_yaw_rad: [f64; 2],
    /// Wheelset lateral displacement and yaw relative to the track, m and rad (1..4 from front).
    pub wheelset_lateral_m: [f64; 4],
    pub wheelset_yaw_rad: [f64; 4],
    /// Wheelset lateral (track-plane) force from the axle boxes and the drive coupling, N ("H force").
    pub wheelset_lateral_force_n: [f64; 4],
    /// Wheel–rail vertical force Q and lateral force Y per wheel, N: index 2k = left, 2k+1 =
    /// right of wheelset k.
    pub wheel_vertical_force_n: [f64; 8],
    pub wheel_lateral_force_n: [f64; 8],
}

/// Vehicle → orchestrator.
#[derive(Debug, Clone, Copy, PartialEq, IntoBytes, Immutable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[repr(C)]
#[cfg_attr(feature = "iceoryx2", type_name("yawdamp::VehicleReply"))]
pub struct VehicleReply {
    pub header: ReplyHeader,
    pub signals: VehicleSignals,
    /// Error text when `header.status == ERROR`, NUL-padded UTF-8.
    pub message: [u8; MESSAGE_LEN],
    pub seal: Seal,
}

/// A command message: its header (the protocol state machine reads nothing else,
/// [`crate::protocol::Handler`]).
pub trait Command {
    fn header(&self) -> &CommandHeader;
}

/// A reply message: a [`ReplyHeader`], the participant's signals, an error text, a seal.
pub trait Reply: Sized {
    /// What the participant reports at the end of a step.
    type Signals: Default;
    /// A reply with this header and these signals, no error text, unsealed.
    fn new(header: ReplyHeader, signals: Self::Signals) -> Self;
    fn header(&self) -> &ReplyHeader;
    fn header_mut(&mut self) -> &mut ReplyHeader;
    fn message(&self) -> &[u8; MESSAGE_LEN];
    fn message_mut(&mut self) -> &mut [u8; MESSAGE_LEN];

    /// A reply of `kind` for `step` carrying `signals`, with status OK.
    fn ok(
        kind: u32,
        step: u64,
        t_ns: i64,
        digest: u64,
        implementation: &str,
        signals: Self::Signals,
    ) -> Self {
        let mut h = ReplyHeader {
            kind,
            status: status::OK,
            step,
            t_ns,
            schema_version: crate::SCHEMA_VERSION,
            _reserved: 0,
            param_digest: digest,
            implementation: [0; NAME_LEN],
        };
        put_str(&mut h.implementation, implementation);
        Self::new(h, signals)
    }

    /// An error reply naming what went wrong.
    fn error(kind: u32, step: u64, t_ns: i64, implementation: &str, message: &str) -> Self {
        let mut r = Self::ok(
            kind,
            step,
            t_ns,
            0,
            implementation,
            Self::Signals::default(),
        );
        r.header_mut().status = status::ERROR;
        put_str(r.message_mut(), message);
        r
    }
}

/// [`Sealed`] for every message: each ends in its `seal` and carries its step in its `header`.
macro_rules! impl_sealed {
    ($($m:ty),*) => {$(
        impl Sealed for $m {
            fn seal(&mut self, seq: u64) {
                self.seal.seq = seq;
                self.seal.checksum = checksum_before_seal(self.as_bytes());
            }
            fn seq(&self) -> u64 { self.seal.seq }
            fn intact(&self) -> bool { checksum_before_seal(self.as_bytes()) == self.seal.checksum }
            fn step_index(&self) -> u64 { self.header.step }
        }
    )*};
}

macro_rules! impl_messages {
    (commands: $($cmd:ty),*; replies: $($r:ty => $sig:ty),*) => {
        $(impl Command for $cmd {
            fn header(&self) -> &CommandHeader {
                &self.header
            }
        })*
        $(impl Reply for $r {
            type Signals = $sig;
            fn new(header: ReplyHeader, signals: $sig) -> Self {
                Self { header, signals, message: [0; MESSAGE_LEN], seal: Seal::default() }
            }
            fn header(&self) -> &ReplyHeader {
                &self.header
            }
            fn header_mut(&mut self) -> &mut ReplyHeader {
                &mut self.header
            }
            fn message(&self) -> &[u8; MESSAGE_LEN] {
                &self.message
            }
            fn message_mut(&mut self) -> &mut [u8; MESSAGE_LEN] {
                &mut self.message
            }
        }

        impl $r {
            /// [`Reply::ok`], callable without the trait in scope.
            pub fn ok(kind: u32, step: u64, t_ns: i64, digest: u64, implementation: &str, signals: $sig) -> Self {
                <Self as Reply>::ok(kind, step, t_ns, digest, implementation, signals)
            }
            /// [`Reply::error`], callable without the trait in scope.
            pub fn error(kind: u32, step: u64, t_ns: i64, implementation: &str, message: &str) -> Self {
                <Self as Reply>::error(kind, step, t_ns, implementation, message)
            }
        })*
        impl_sealed!($($cmd,)* $($r),*);
    };
}

impl_messages!(commands: DamperCommand, VehicleCommand; replies: DamperReply => DamperSignals, VehicleReply => VehicleSignals);

impl DamperCommand {
    pub fn new(kind: u32, step: u64, t_ns: i64, dt_ns: i64) -> Self {
        Self {
            header: CommandHeader::new(kind, step, t_ns, dt_ns),
            stroke: StrokeInput::default(),
            flags: 0,
            _reserved: 0,
            seal: Seal::default(),
        }
    }
}

impl VehicleCommand {
    pub fn new(kind: u32, step: u64, t_ns: i64, dt_ns: i64) -> Self {
        Self {
            header: CommandHeader::new(kind, step, t_ns, dt_ns),
            forces: ForceInput::default(),
            seal: Seal::default(),
        }
    }
}

/// The checksum of a wire message: FNV-1a (64-bit offset basis and prime, as
/// [`crate::fnv1a64`]) applied to little-endian 64-bit words instead of bytes, in four
/// interleaved lanes (word i goes to lane i mod 4) whose results are then hashed in lane order.
/// Words and lanes make it about 30 times cheaper than byte-wise FNV-1a on these messages
/// (400–700 bytes each); it detects any change of a single word and is not a MAC (a process
/// that can write the segment can also rewrite the checksum: see docs/reliability.md).
/// `bytes.len()` must be a multiple of 8 (every wire message is).
pub fn checksum(bytes: &[u8]) -> u64 {
    const BASIS: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let word = |b: &[u8]| u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
    let mut lane = [BASIS; 4];
    let mut blocks = bytes.chunks_exact(32);
    for b in &mut blocks {
        // Four independent multiply chains per block (the CPU overlaps them).
        lane[0] = (lane[0] ^ word(&b[0..8])).wrapping_mul(PRIME);
        lane[1] = (lane[1] ^ word(&b[8..16])).wrapping_mul(PRIME);
        lane[2] = (lane[2] ^ word(&b[16..24])).wrapping_mul(PRIME);
        lane[3] = (lane[3] ^ word(&b[24..32])).wrapping_mul(PRIME);
    }
    for (i, w) in blocks.remainder().chunks_exact(8).enumerate() {
        lane[i] = (lane[i] ^ word(w)).wrapping_mul(PRIME);
    }
    lane.iter().fold(BASIS, |h, &l| (h ^ l).wrapping_mul(PRIME))
}

/// What the transport does to every message it sends ([`Sealed::seal`]) and receives
/// ([`Sealed::intact`]): a per-link sequence number and the [`checksum`] of the message.
pub trait Sealed {
    /// Sets `seq` and then `checksum` over every byte before it.
    fn seal(&mut self, seq: u64);
    fn seq(&self) -> u64;
    /// True when `checksum` is the checksum of the bytes before it.
    fn intact(&self) -> bool;
    /// The step index the message says it carries (for error messages).
    fn step_index(&self) -> u64;
}

/// The [`checksum`] of every byte of a message before its last 8: every message ends in its
/// [`Seal`], whose checksum is those last 8 bytes (the sequence number the 8 before, included).
fn checksum_before_seal(bytes: &[u8]) -> u64 {
    checksum(&bytes[..bytes.len() - 8])
}

#[cfg(all(test, feature = "iceoryx2"))]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    /// The layouts documented in docs/protocol.md; an external implementation relies on them.
    #[test]
    fn wire_layouts_are_the_documented_ones() {
        assert_eq!(size_of::<DamperCommand>(), 88);
        assert_eq!(offset_of!(DamperCommand, stroke.stroke_start_m), 32);
        assert_eq!(offset_of!(DamperCommand, flags), 64);
        assert_eq!(size_of::<DamperSignals>(), 96);
        assert_eq!(offset_of!(DamperReply, header.implementation), 40);
        assert_eq!(
            (
                size_of::<CommandHeader>(),
                size_of::<ReplyHeader>(),
                size_of::<Seal>()
            ),
            (32, 104, 16)
        );
        assert_eq!(offset_of!(DamperReply, signals), 104);
        assert_eq!(size_of::<DamperReply>(), 104 + 96 + MESSAGE_LEN + 16);
        assert_eq!(size_of::<VehicleCommand>(), 32 + 6 * 32 + 16);
        assert_eq!(align_of::<VehicleReply>(), 8);
    }

    /// `(field, offset, size, Rust type)` of every field in declaration order; the closure makes
    /// the compiler check that each listed type is the field's type.
    /// `(field, offset, size, Rust type)` of every field in declaration order (a nested field
    /// `header.kind` is listed by its own name, `kind`: the documented layout is flat); the
    /// closure makes the compiler check that each listed type is the field's type.
    macro_rules! fields {
        ($t:ty { $($($f:ident).+ : $ft:ty),* $(,)? }) => {{
            let _type_check = |v: &$t| { $( let _: &$ft = &v.$($f).+; )* };
            let last = |p: &'static str| p.rsplit('.').next().unwrap().trim();
            vec![$( (last(stringify!($($f).+)), offset_of!($t, $($f).+), size_of::<$ft>(), stringify!($ft).to_string()) ),*]
        }};
    }

    /// The iceoryx2 type name, which a peer in another language must give its payload type.
    #[allow(unsafe_code)]
    fn iox_type_name<T: ZeroCopySend>() -> &'static str {
        // SAFETY: `type_name` has no preconditions; it is `unsafe` only for implementers.
        unsafe { <T as ZeroCopySend>::type_name() }
    }

    /// The C type docs/protocol.md gives for a Rust field type.
    fn c_type(rust: &str) -> String {
        let scalar = |t: &str| match t {
            "u8" => "uint8_t".to_string(),
            "u32" => "uint32_t".to_string(),
            "u64" => "uint64_t".to_string(),
            "i64" => "int64_t".to_string(),
            "f64" => "double".to_string(),
            other => format!("struct {other}"),
        };
        match rust
            .strip_prefix('[')
            .and_then(|r| r.strip_suffix(']'))
            .and_then(|r| r.split_once("; "))
        {
            Some((t, n)) => format!("{}[{n}]", scalar(t)),
            None => scalar(rust),
        }
    }

    /// One documented field: name, offset, size, Rust type, C type.
    type DocRow = (String, usize, usize, String, String);

    /// The table of `type_name` in docs/protocol.md: the header line's size and alignment, and
    /// `(field, offset, size, Rust type, C type)` per row.
    fn doc_table(doc: &str, type_name: &str) -> (usize, usize, Vec<DocRow>) {
        let mut lines = doc
            .lines()
            .skip_while(|l| !l.starts_with(&format!("`{type_name}` · ")));
        let head = lines
            .next()
            .unwrap_or_else(|| panic!("docs/protocol.md has no section for `{type_name}`"));
        let parts: Vec<&str> = head.split(" · ").collect();
        let size = parts[1]
            .strip_suffix(" bytes")
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("size in `{head}`"));
        let align = parts[2]
            .strip_prefix("alignment ")
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("alignment in `{head}`"));
        let rows = lines
            .skip_while(|l| !l.starts_with('|'))
            .take_while(|l| l.starts_with('|'))
            .skip(2)
            .map(|l| {
                let c: Vec<String> = l
                    .split('|')
                    .map(|x| x.trim().trim_matches('`').to_string())
                    .collect();
                let num = |i: usize| {
                    c[i].parse::<usize>()
                        .unwrap_or_else(|_| panic!("`{type_name}` row `{l}`: column {i}"))
                };
                (c[5].clone(), num(1), num(2), c[3].clone(), c[4].clone())
            })
            .collect();
        (size, align, rows)
    }

    fn check_doc<T: ZeroCopySend>(doc: &str, fields: Vec<(&str, usize, usize, String)>) {
        let name = iox_type_name::<T>();
        let (size, align, rows) = doc_table(doc, name);
        assert_eq!(size, size_of::<T>(), "{name}: documented size");
        assert_eq!(align, align_of::<T>(), "{name}: documented alignment");
        // No padding anywhere, so the fields listed here are all of them.
        assert_eq!(
            fields.iter().map(|f| f.2).sum::<usize>(),
            size_of::<T>(),
            "{name}: fields missing or padding"
        );
        let want: Vec<DocRow> = fields
            .into_iter()
            .map(|(f, o, s, t)| (f.to_string(), o, s, t.clone(), c_type(&t)))
            .collect();
        assert_eq!(
            rows, want,
            "{name}: docs/protocol.md table differs from the Rust type"
        );
    }

    /// docs/protocol.md is what implementers in other languages read: every table there (field
    /// order, offsets, sizes, Rust and C types, struct size and alignment, type name) must be
    /// the Rust layout, and the documented schema version the constant.
    #[test]
    fn protocol_md_tables_are_the_wire_layouts() {
        let doc = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/protocol.md"));
        check_doc::<DamperCommand>(
            doc,
            fields!(DamperCommand {
                header.kind: u32, header.schema_version: u32, header.step: u64, header.t_ns: i64, header.dt_ns: i64,
                stroke.stroke_start_m: f64, stroke.stroke_end_m: f64, stroke.velocity_start_m_per_s: f64,
                stroke.velocity_end_m_per_s: f64, flags: u32, _reserved: u32, seal.seq: u64, seal.checksum: u64,
            }),
        );
        check_doc::<DamperSignals>(
            doc,
            fields!(DamperSignals {
                force_n: f64,
                pressure_rebound_pa: f64,
                pressure_compression_pa: f64,
                pressure_reservoir_pa: f64,
                aux_travel_rebound_m: f64,
                aux_travel_compression_m: f64,
                fsd_flow_rebound_m3_per_s: f64,
                fsd_flow_compression_m3_per_s: f64,
                piston_stroke_m: f64,
                dforce_dstroke_n_per_m: f64,
                dforce_dvelocity_ns_per_m: f64,
                oil_temperature_c: f64,
            }),
        );
        check_doc::<DamperReply>(
            doc,
            fields!(DamperReply {
                header.kind: u32, header.status: u32, header.step: u64, header.t_ns: i64, header.schema_version: u32,
                header._reserved: u32, header.param_digest: u64, header.implementation: [u8; 64],
                signals: DamperSignals, message: [u8; 192], seal.seq: u64, seal.checksum: u64,
            }),
        );
        check_doc::<VehicleCommand>(
            doc,
            fields!(VehicleCommand {
                header.kind: u32, header.schema_version: u32, header.step: u64, header.t_ns: i64, header.dt_ns: i64,
                forces.damper_force_start_n: [f64; 4], forces.damper_force_end_n: [f64; 4],
                forces.damper_stiffness_n_per_m: [f64; 4], forces.damper_damping_ns_per_m: [f64; 4],
                forces.damper_stroke_ref_m: [f64; 4], forces.damper_velocity_ref_m_per_s: [f64; 4],
                seal.seq: u64, seal.checksum: u64,
            }),
        );
        check_doc::<VehicleSignals>(
            doc,
            fields!(VehicleSignals {
                damper_stroke_m: [f64; 4],
                damper_velocity_m_per_s: [f64; 4],
                distance_m: f64,
                speed_m_per_s: f64,
                carbody_lateral_accel_m_per_s2: [f64; 2],
                carbody_vertical_accel_m_per_s2: [f64; 2],
                carbody_lateral_m: f64,
                carbody_yaw_rad: f64,
                frame_lateral_accel_m_per_s2: [f64; 2],
                frame_lateral_m: [f64; 2],
                frame_yaw_rad: [f64; 2],
                wheelset_lateral_m: [f64; 4],
                wheelset_yaw_rad: [f64; 4],
                wheelset_lateral_force_n: [f64; 4],
                wheel_vertical_force_n: [f64; 8],
                wheel_lateral_force_n: [f64; 8],
            }),
        );
        check_doc::<VehicleReply>(
            doc,
            fields!(VehicleReply {
                header.kind: u32, header.status: u32, header.step: u64, header.t_ns: i64, header.schema_version: u32,
                header._reserved: u32, header.param_digest: u64, header.implementation: [u8; 64],
                signals: VehicleSignals, message: [u8; 192], seal.seq: u64, seal.checksum: u64,
            }),
        );
        assert!(
            doc.contains(&format!(
                "`schemas::SCHEMA_VERSION` is **{}**",
                crate::SCHEMA_VERSION
            )),
            "docs/protocol.md states another schema version"
        );
        for (k, v) in [
            ("HELLO", kind::HELLO),
            ("INITIALIZE", kind::INITIALIZE),
            ("STEP", kind::STEP),
            ("STOP", kind::STOP),
        ] {
            assert!(
                doc.contains(&format!("`{v}` {k}")),
                "docs/protocol.md: kind {k} = {v}"
            );
        }
        assert!(
            doc.contains(&format!("`{}` OK", status::OK))
                && doc.contains(&format!("`{}` ERROR", status::ERROR))
        );
        assert_eq!(NAME_LEN, 64);
        assert_eq!(MESSAGE_LEN, 192);
        assert!(doc.contains(&format!("yawdamp/<run-id>/<participant>/{}", "cmd")));
        assert_eq!(
            service_name("R", "front-left", Direction::Command),
            "yawdamp/R/front-left/cmd"
        );
        assert_eq!(
            service_name("R", "front-left", Direction::Reply),
            "yawdamp/R/front-left/reply"
        );
    }

    /// The checksum against an independent byte-at-a-time evaluation of its definition (FNV-1a
    /// on words, four lanes), and sealing: a sealed message is intact, and a change of any one
    /// byte of it — payload, sequence number or the checksum itself — is detected.
    #[test]
    fn checksum_follows_its_definition_and_sealing_detects_every_single_byte_change() {
        let bytes: Vec<u8> = (0..96u32).map(|i| (i * 37 % 251) as u8).collect();
        let mut lanes = [0xcbf2_9ce4_8422_2325u64; 4];
        for i in 0..bytes.len() / 8 {
            let mut w = 0u64;
            for j in (0..8).rev() {
                w = (w << 8) | u64::from(bytes[8 * i + j]);
            }
            lanes[i % 4] ^= w;
            lanes[i % 4] = lanes[i % 4].wrapping_mul(1_099_511_628_211);
        }
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for l in lanes {
            h = (h ^ l).wrapping_mul(1_099_511_628_211);
        }
        assert_eq!(checksum(&bytes), h);
        let mut r = DamperReply::ok(
            kind::STEP,
            7,
            8_000_000,
            42,
            "c800",
            DamperSignals {
                force_n: 1234.5,
                ..Default::default()
            },
        );
        r.seal(3);
        assert!(r.intact());
        assert_eq!((r.seq(), r.step_index()), (3, 7));
        let n = size_of::<DamperReply>();
        for i in 0..n {
            let mut b = r.as_bytes().to_vec();
            b[i] ^= 0x01;
            // Rebuild the message from the changed bytes field by field is not needed: the
            // checksum of the changed body differs from the stored one, or (last 8 bytes) the
            // stored one differs from the body's.
            let body_sum = checksum(&b[..n - 8]);
            let stored = u64::from_le_bytes(b[n - 8..].try_into().unwrap());
            assert_ne!(body_sum, stored, "a flip of byte {i} went unnoticed");
        }
    }

    #[test]
    fn fixed_strings_round_trip_and_truncate_on_char_boundaries() {
        let mut b = [0u8; 8];
        put_str(&mut b, "fsd");
        assert_eq!(get_str(&b), "fsd");
        put_str(&mut b, "ééééé"); // 10 bytes, cut to 8 at a boundary
        assert_eq!(get_str(&b), "éééé");
    }
}
