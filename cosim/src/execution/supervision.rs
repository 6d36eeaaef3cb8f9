//! Supervision: waiting for the replies of one exchange while watching every participant that
//! still owes one (a dead process is reported at once, a silent one after the timeout).

use super::{Coupled, RunError};
use crate::participant::Fault;
use schemas::wire::{DamperReply, VehicleReply};
use std::time::{Duration, Instant};

/// Which replies an exchange waits for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Want {
    Vehicle,
    Dampers,
    All,
}

impl Want {
    fn vehicle(self) -> bool {
        matches!(self, Want::Vehicle | Want::All)
    }
    fn dampers(self) -> bool {
        matches!(self, Want::Dampers | Want::All)
    }
}

/// The replies of one exchange: the vehicle's if it was waited for, and one per damper (in the
/// order of [`Coupled::dampers`]) if they were.
#[derive(Debug)]
pub(crate) struct Replies {
    pub vehicle: Option<VehicleReply>,
    pub dampers: Vec<DamperReply>,
}

impl Replies {
    /// The vehicle's reply (only call when the exchange waited for it).
    pub(super) fn vehicle(&mut self) -> VehicleReply {
        self.vehicle
            .take()
            .unwrap_or_else(|| unreachable!("collect waited for the vehicle"))
    }
}

/// Waits for the replies `want` names, for step `step`, supervising the participants.
pub(crate) fn collect(
    c: &mut Coupled,
    want: Want,
    step: u64,
    t_s: f64,
    timeout: Duration,
    backoff: &transport::Backoff,
) -> Result<Replies, RunError> {
    let mut backoff = backoff.clone();
    let t0 = Instant::now();
    let fault = |p: &str, f: Fault| RunError::Fault {
        participant: p.to_string(),
        t_s,
        step,
        fault: f,
    };
    let mut vehicle: Option<VehicleReply> = None;
    let mut dampers: Vec<Option<DamperReply>> =
        vec![None; if want.dampers() { c.dampers.len() } else { 0 }];
    let mut polls: u32 = 0;
    loop {
        let mut pending = false;
        if want.vehicle() && vehicle.is_none() {
            match c.vehicle.poll() {
                Ok(Some(r)) => vehicle = Some(r),
                Ok(None) => pending = true,
                Err(f) => return Err(fault(c.vehicle.name(), f)),
            }
        }
        for (slot, (_, d, _)) in dampers.iter_mut().zip(c.dampers.iter_mut()) {
            if slot.is_none() {
                match d.poll() {
                    Ok(Some(r)) => *slot = Some(r),
                    Ok(None) => pending = true,
                    Err(f) => return Err(fault(d.name(), f)),
                }
            }
        }
        if !pending {
            if let Some(p) = c.parker.as_ref() {
                p.disarm();
            }
            return Ok(Replies {
                vehicle,
                dampers: dampers.into_iter().flatten().collect(),
            });
        }
        backoff.snooze_on(c.parker.as_ref());
        polls = polls.wrapping_add(1);
        if backoff.is_sleeping() || polls.is_multiple_of(256) {
            if want.vehicle() && vehicle.is_none() {
                c.vehicle
                    .check_alive()
                    .map_err(|f| fault(c.vehicle.name(), f))?;
            }
            for (slot, (_, d, _)) in dampers.iter().zip(c.dampers.iter_mut()) {
                if slot.is_none() {
                    d.check_alive().map_err(|f| fault(d.name(), f))?;
                }
            }
            if t0.elapsed() > timeout {
                let who = if want.vehicle() && vehicle.is_none() {
                    c.vehicle.name().to_string()
                } else {
                    let i = dampers.iter().position(Option::is_none).unwrap_or(0);
                    c.dampers[i].1.name().to_string()
                };
                return Err(RunError::Timeout {
                    participant: who,
                    t_s,
                    step,
                    timeout_s: timeout.as_secs_f64(),
                });
            }
        }
    }
}
