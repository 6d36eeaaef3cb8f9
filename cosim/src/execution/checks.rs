//! Protocol checks of every reply and the divergence guards. Each error names the participant,
//! the step and the simulation time.

use super::{Clock, RunError, WheelLift};
use crate::observers::Identity;
use schemas::Position;
use schemas::wire::{
    DamperReply, MESSAGE_LEN, Reply, ReplyHeader, VehicleReply, VehicleSignals, get_str, kind,
    status,
};

fn check_header(
    clock: &Clock,
    name: &str,
    h: &ReplyHeader,
    message: &[u8; MESSAGE_LEN],
    want_kind: u32,
    step: u64,
) -> Result<(), RunError> {
    let proto = |m: String| RunError::Protocol {
        participant: name.to_string(),
        t_s: clock.t_s(step),
        step,
        message: m,
    };
    let (kind_, rstep) = (h.kind, h.step);
    if h.status != status::OK {
        return Err(proto(format!("reported an error: {}", get_str(message))));
    }
    if kind_ != want_kind {
        return Err(proto(format!(
            "answered with message kind {kind_}, expected {want_kind}"
        )));
    }
    if rstep != step {
        return Err(proto(format!(
            "answered with step index {rstep}, expected {step}"
        )));
    }
    Ok(())
}

/// A vehicle reply: header, finite strokes, velocities and wheel loads.
pub(crate) fn vehicle(
    clock: &Clock,
    name: &str,
    r: &VehicleReply,
    want_kind: u32,
    step: u64,
) -> Result<(), RunError> {
    check_header(clock, name, &r.header, &r.message, want_kind, step)?;
    let s = &r.signals;
    let non_finite = |field: String| RunError::NonFinite {
        participant: name.into(),
        t_s: clock.t_s(step + 1),
        step,
        field,
    };
    for i in 0..4 {
        if !s.damper_stroke_m[i].is_finite() || !s.damper_velocity_m_per_s[i].is_finite() {
            return Err(non_finite(format!(
                "damper stroke or velocity at {}",
                Position::ALL[i]
            )));
        }
    }
    for (i, q) in s.wheel_vertical_force_n.iter().enumerate() {
        if !q.is_finite() {
            return Err(non_finite(format!("wheel_vertical_force_n[{i}]")));
        }
    }
    Ok(())
}

/// A damper reply: header, a finite force within the structural limit, finite derivatives.
pub(crate) fn damper(
    clock: &Clock,
    name: &str,
    r: &DamperReply,
    want_kind: u32,
    step: u64,
    max_force_n: f64,
) -> Result<(), RunError> {
    check_header(clock, name, &r.header, &r.message, want_kind, step)?;
    let s = &r.signals;
    for (field, v) in [
        ("force_n", s.force_n),
        ("dforce_dstroke_n_per_m", s.dforce_dstroke_n_per_m),
        ("dforce_dvelocity_ns_per_m", s.dforce_dvelocity_ns_per_m),
    ] {
        if !v.is_finite() {
            return Err(RunError::NonFinite {
                participant: name.into(),
                t_s: clock.t_s(step + 1),
                step,
                field: field.into(),
            });
        }
    }
    if s.force_n.abs() > max_force_n {
        return Err(RunError::Diverged {
            participant: name.into(),
            t_s: clock.t_s(step + 1),
            step,
            quantity: "force_n".into(),
            value: s.force_n,
            why: format!("N exceeds the structural limit run.max_damper_force_n = {max_force_n} N"),
        });
    }
    Ok(())
}

/// The wheel lift-off guard: counts, per wheel, the consecutive steps with Q below the lift
/// threshold, and fails when one exceeds the allowed time.
#[derive(Debug, Default)]
pub(crate) struct LiftGuard {
    lifted: [u64; 8],
}

impl LiftGuard {
    pub(super) fn check(
        &mut self,
        guard: Option<WheelLift>,
        clock: &Clock,
        name: &str,
        s: &VehicleSignals,
        step: u64,
    ) -> Result<(), RunError> {
        let Some(w) = guard else { return Ok(()) };
        for (i, q) in s.wheel_vertical_force_n.iter().enumerate() {
            if *q >= w.q_n {
                self.lifted[i] = 0;
                continue;
            }
            self.lifted[i] += 1;
            if self.lifted[i] > w.max_steps {
                let side = if i % 2 == 0 { "left" } else { "right" };
                let dur = clock.t_s(self.lifted[i]);
                return Err(RunError::Diverged {
                    participant: name.into(),
                    t_s: clock.t_s(step + 1),
                    step,
                    quantity: format!(
                        "wheel_vertical_force_n[{i}] (wheelset {}, {side})",
                        i / 2 + 1
                    ),
                    value: *q,
                    why: format!(
                        "N: below run.wheel_lift_q_n = {} N for {dur:.6} s, longer than run.max_wheel_lift_s (wheel lift-off)",
                        w.q_n
                    ),
                });
            }
        }
        Ok(())
    }
}

/// A HELLO reply as [`identity`] reads it: its header and error text.
pub(crate) struct Hello<'a> {
    pub header: &'a ReplyHeader,
    pub message: &'a [u8; MESSAGE_LEN],
}

impl<'a, R: Reply> From<&'a R> for Hello<'a> {
    fn from(r: &'a R) -> Self {
        Hello {
            header: r.header(),
            message: r.message(),
        }
    }
}

/// Checks a HELLO reply (status, kind, schema version, expected digest) and returns the
/// participant's identity.
pub(crate) fn identity(
    role: String,
    name: &str,
    mode: String,
    hello: Hello<'_>,
    expected: Option<u64>,
) -> Result<Identity, RunError> {
    let h = hello.header;
    let proto = |m: String| RunError::Protocol {
        participant: name.to_string(),
        t_s: 0.0,
        step: 0,
        message: m,
    };
    if h.status != status::OK {
        return Err(proto(format!("refused hello: {}", get_str(hello.message))));
    }
    if h.kind != kind::HELLO {
        return Err(proto(format!(
            "answered hello with message kind {}",
            h.kind
        )));
    }
    if h.schema_version != schemas::SCHEMA_VERSION {
        return Err(proto(format!(
            "speaks schema version {}, this orchestrator speaks {}",
            h.schema_version,
            schemas::SCHEMA_VERSION
        )));
    }
    if let Some(e) = expected
        && e != h.param_digest
    {
        return Err(proto(format!(
            "runs parameters with digest {:016x}, the scenario's digest is {e:016x}",
            h.param_digest
        )));
    }
    Ok(Identity {
        role,
        participant: name.into(),
        implementation: get_str(&h.implementation),
        schema_version: h.schema_version,
        param_digest: format!("{:016x}", h.param_digest),
        mode,
    })
}
