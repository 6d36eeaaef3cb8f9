//! The lockstep execution: handshake, initialisation, the fixed-step loop, and the observers.
//! It owns the only clock: simulation time in integer nanoseconds ([`Clock`]).
//!
//! One place per concern, after libcosim's algorithm / execution / observer split:
//! * [`algorithm`]: what each participant is sent for a step (Jacobi, Gauss-Seidel, interface
//!   Jacobian) and in which order they run;
//! * [`supervision`]: waiting for the replies while watching the participants;
//! * [`checks`]: the protocol checks of every reply and the divergence guards;
//! * this module: the protocol sequence (hello → initialize → step … → stop) and the loop.

mod algorithm;
mod checks;
mod supervision;

use crate::observers::{DamperSample, Identity, Observer, Outcome, RunInfo, StepRecord};
use crate::participant::{Fault, Participant};
use algorithm::{DamperState, Interface, Schedule};
use schemas::Position;
use schemas::wire::{DamperCommand, DamperReply, StrokeInput, VehicleCommand, VehicleReply, kind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use supervision::{Want, collect};
use transport::Backoff;

use schemas::Algorithm;

/// Why a run ended early. Each names the participant and the simulation time.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{participant} failed at t = {t_s:.6} s (step {step}): {fault}")]
    Fault {
        participant: String,
        t_s: f64,
        step: u64,
        fault: Fault,
    },
    #[error("{participant} did not answer step {step} (t = {t_s:.6} s) within {timeout_s} s")]
    Timeout {
        participant: String,
        t_s: f64,
        step: u64,
        timeout_s: f64,
    },
    #[error("{participant} at t = {t_s:.6} s (step {step}): {message}")]
    Protocol {
        participant: String,
        t_s: f64,
        step: u64,
        message: String,
    },
    #[error("{participant} returned a non-finite {field} at t = {t_s:.6} s (step {step})")]
    NonFinite {
        participant: String,
        t_s: f64,
        step: u64,
        field: String,
    },
    #[error("{participant} diverged at t = {t_s:.6} s (step {step}): {quantity} = {value} {why}")]
    Diverged {
        participant: String,
        t_s: f64,
        step: u64,
        quantity: String,
        value: f64,
        why: String,
    },
    #[error("interrupted at t = {t_s:.6} s after {steps} completed steps")]
    Interrupted { t_s: f64, steps: u64 },
}

impl RunError {
    /// The participant the error names, if any.
    pub fn participant(&self) -> Option<&str> {
        match self {
            RunError::Fault { participant, .. }
            | RunError::Timeout { participant, .. }
            | RunError::Protocol { participant, .. }
            | RunError::NonFinite { participant, .. }
            | RunError::Diverged { participant, .. } => Some(participant),
            RunError::Interrupted { .. } => None,
        }
    }
}

pub type VehicleParticipant = Box<dyn Participant<VehicleCommand, VehicleReply>>;
pub type DamperParticipant = Box<dyn Participant<DamperCommand, DamperReply>>;

/// The participants of one coupled run.
pub struct Coupled {
    pub vehicle: VehicleParticipant,
    /// Expected parameter digest of the vehicle (checked at hello), if known.
    pub vehicle_digest: Option<u64>,
    pub dampers: Vec<(Position, DamperParticipant, Option<u64>)>,
    /// Where the orchestrator blocks between polls (its wake segment); `None` in-process.
    pub parker: Option<transport::Parker>,
    /// Called once the participants are shut down and their links dropped, before the observers
    /// finish: a multi-process run releases its shared memory here (drops its node and sweeps),
    /// so that an orchestrator killed while the log is finalised leaves none.
    pub release: Option<Box<dyn FnOnce()>>,
}

impl Coupled {
    /// Ends every participant's process (graceful: they were sent STOP).
    pub fn shutdown(&mut self, graceful: bool) {
        self.vehicle.shutdown(graceful);
        for (_, d, _) in &mut self.dampers {
            d.shutdown(graceful);
        }
    }
}

/// Options of an execution.
#[derive(Debug, Clone)]
pub struct ExecOptions {
    pub algorithm: Algorithm,
    /// The coupling step and the number of steps.
    pub clock: Clock,
    pub step_timeout: Duration,
    /// Set by Ctrl-C / SIGTERM: the run ends cleanly at the next step.
    pub stop: Arc<AtomicBool>,
    pub backoff: Backoff,
    /// Record the wall time of every step (for the benchmark).
    pub time_steps: bool,
    /// Divergence guard: |damper force| above this ends the run, N.
    pub max_damper_force_n: f64,
    /// Divergence guard on wheel lift-off (vehicles that report Q): a wheel with Q below
    /// `q_n` for more than `max_steps` consecutive steps ends the run.
    pub wheel_lift: Option<WheelLift>,
}

/// Wheel lift-off guard of [`ExecOptions`].
#[derive(Debug, Clone, Copy)]
pub struct WheelLift {
    pub q_n: f64,
    pub max_steps: u64,
}

/// What a completed (or failed) run reports besides its observers.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    pub completed_steps: u64,
    pub identities: Vec<Identity>,
    /// Wall time of each step, ns (only with `time_steps`).
    pub step_wall_ns: Vec<u64>,
    pub wall_s: f64,
}

/// The simulation clock of a run: the step in integer nanoseconds and the step count, built once
/// from the scenario ([`schemas::time::StepClock`]).
pub(crate) use schemas::time::StepClock as Clock;

/// Runs the whole protocol and loop. Observers see `start`, every completed step, and
/// `finish` on every exit path (completed, failed or interrupted). Participants are sent STOP
/// after a completed or interrupted run and shut down in every case.
pub fn execute(
    mut c: Coupled,
    opts: &ExecOptions,
    info: RunInfo,
    observers: &mut [&mut dyn Observer],
) -> Result<Summary, RunError> {
    let started = Instant::now();
    let mut summary = Summary::default();
    let mut info = info;
    let mut begun = false;
    let result = run_loop(&mut c, opts, &mut info, observers, &mut summary, &mut begun);
    let graceful = match &result {
        Ok(()) | Err(RunError::Interrupted { .. }) => {
            let _ = send_stop(&mut c, opts, summary.completed_steps);
            true
        }
        Err(_) => false,
    };
    c.shutdown(graceful);
    summary.wall_s = started.elapsed().as_secs_f64();
    // The run's transport is released before its outputs are finalised.
    let release = c.release.take();
    drop(c);
    if let Some(release) = release {
        release();
    }
    let outcome = match &result {
        Ok(()) => Outcome::Completed {
            steps: summary.completed_steps,
        },
        Err(e @ RunError::Interrupted { .. }) => Outcome::Interrupted {
            steps: summary.completed_steps,
            message: e.to_string(),
        },
        Err(e) => Outcome::Failed {
            steps: summary.completed_steps,
            message: e.to_string(),
            participant: e.participant().map(str::to_string),
        },
    };
    if !begun {
        for o in observers.iter_mut() {
            o.start(&info);
        }
    }
    for o in observers.iter_mut() {
        o.finish(&outcome);
    }
    result.map(|_| summary)
}

fn send_stop(c: &mut Coupled, opts: &ExecOptions, step: u64) -> Result<(), RunError> {
    let clock = opts.clock;
    let (t_ns, dt_ns) = (clock.t(step).as_ns(), clock.dt.as_ns());
    c.vehicle
        .post(&VehicleCommand::new(kind::STOP, step, t_ns, dt_ns))
        .ok();
    for (_, d, _) in &mut c.dampers {
        d.post(&DamperCommand::new(kind::STOP, step, t_ns, dt_ns))
            .ok();
    }
    collect(
        c,
        Want::All,
        step,
        clock.t_s(step),
        Duration::from_secs(2),
        &opts.backoff,
    )
    .map(|_| ())
}

/// A fault of posting to a participant, at step `step`.
fn post_fault(clock: &Clock, step: u64) -> impl Fn(&str, Fault) -> RunError + '_ {
    move |name: &str, f: Fault| RunError::Fault {
        participant: name.into(),
        t_s: clock.t_s(step),
        step,
        fault: f,
    }
}

fn post_vehicle(c: &mut Coupled, cmd: &VehicleCommand, clock: &Clock) -> Result<(), RunError> {
    c.vehicle
        .post(cmd)
        .map_err(|f| post_fault(clock, cmd.header.step)(c.vehicle.name(), f))
}

fn post_dampers(c: &mut Coupled, cmds: &[DamperCommand], clock: &Clock) -> Result<(), RunError> {
    for ((_, d, _), cmd) in c.dampers.iter_mut().zip(cmds) {
        d.post(cmd)
            .map_err(|f| post_fault(clock, cmd.header.step)(d.name(), f))?;
    }
    Ok(())
}

/// HELLO to every participant: checks each identity and records it in `info` and `summary`.
fn handshake(
    c: &mut Coupled,
    opts: &ExecOptions,
    clock: &Clock,
    info: &mut RunInfo,
    summary: &mut Summary,
) -> Result<(), RunError> {
    let dt_ns = opts.clock.dt.as_ns();
    post_vehicle(c, &VehicleCommand::new(kind::HELLO, 0, 0, dt_ns), clock)?;
    let hello: Vec<DamperCommand> =
        vec![DamperCommand::new(kind::HELLO, 0, 0, dt_ns); c.dampers.len()];
    post_dampers(c, &hello, clock)?;
    let mut r = collect(
        c,
        Want::All,
        0,
        0.0,
        opts.step_timeout.max(Duration::from_secs(5)),
        &opts.backoff,
    )?;
    let v = r.vehicle();
    let mut ids = vec![checks::identity(
        "vehicle".into(),
        c.vehicle.name(),
        c.vehicle.mode(),
        (&v).into(),
        c.vehicle_digest,
    )?];
    for ((p, d, expected), reply) in c.dampers.iter().zip(&r.dampers) {
        ids.push(checks::identity(
            format!("damper {p}"),
            d.name(),
            d.mode(),
            reply.into(),
            *expected,
        )?);
    }
    summary.identities = ids.clone();
    info.participants = ids;
    Ok(())
}

/// INITIALIZE: the vehicle first (its initial strokes start the dampers). Returns the
/// interface at t = 0.
fn initialize(c: &mut Coupled, opts: &ExecOptions, clock: &Clock) -> Result<Interface, RunError> {
    let dt_ns = opts.clock.dt.as_ns();
    post_vehicle(
        c,
        &VehicleCommand::new(kind::INITIALIZE, 0, 0, dt_ns),
        clock,
    )?;
    let v = collect(c, Want::Vehicle, 0, 0.0, opts.step_timeout, &opts.backoff)?.vehicle();
    checks::vehicle(clock, c.vehicle.name(), &v, kind::INITIALIZE, 0)?;
    let mut at = Interface {
        vehicle: v.signals,
        ..Interface::default()
    };
    let cmds: Vec<DamperCommand> = c
        .dampers
        .iter()
        .map(|(p, _, _)| {
            let k = p.index();
            let mut cmd = DamperCommand::new(kind::INITIALIZE, 0, 0, dt_ns);
            let (x, v) = (
                at.vehicle.damper_stroke_m[k],
                at.vehicle.damper_velocity_m_per_s[k],
            );
            cmd.stroke = StrokeInput {
                stroke_start_m: x,
                stroke_end_m: x,
                velocity_start_m_per_s: v,
                velocity_end_m_per_s: v,
            };
            cmd
        })
        .collect();
    post_dampers(c, &cmds, clock)?;
    let r = collect(c, Want::Dampers, 0, 0.0, opts.step_timeout, &opts.backoff)?;
    for (((p, d, _), reply), cmd) in c.dampers.iter().zip(&r.dampers).zip(&cmds) {
        checks::damper(
            clock,
            d.name(),
            reply,
            kind::INITIALIZE,
            0,
            opts.max_damper_force_n,
        )?;
        at.dampers[p.index()] = DamperState {
            signals: reply.signals,
            stroke_m: cmd.stroke.stroke_end_m,
            velocity_m_per_s: cmd.stroke.velocity_end_m_per_s,
            free_rate_n_per_s: 0.0,
        };
    }
    Ok(at)
}

/// The record observers see for the interface `at` (t = 0 or the end of a step).
fn record(
    step: u64,
    t_ns: i64,
    at: &Interface,
    present: &[Position],
    applied: [[f64; 4]; 2],
) -> StepRecord {
    let mut dampers = [None; 4];
    for p in present {
        let d = &at.dampers[p.index()];
        dampers[p.index()] = Some(DamperSample {
            stroke_m: d.stroke_m,
            velocity_m_per_s: d.velocity_m_per_s,
            signals: d.signals,
        });
    }
    StepRecord {
        step,
        t_ns,
        vehicle: at.vehicle,
        damper_force_applied_n: applied[0],
        damper_force_applied_end_n: applied[1],
        dampers,
    }
}

fn run_loop(
    c: &mut Coupled,
    opts: &ExecOptions,
    info: &mut RunInfo,
    observers: &mut [&mut dyn Observer],
    summary: &mut Summary,
    begun: &mut bool,
) -> Result<(), RunError> {
    let clock = opts.clock;
    let dt_ns = opts.clock.dt.as_ns();
    handshake(c, opts, &clock, info, summary)?;
    let mut at = initialize(c, opts, &clock)?;
    let present: Vec<Position> = c.dampers.iter().map(|(p, _, _)| *p).collect();
    info.initial = Some(record(0, 0, &at, &present, [[0.0; 4]; 2]));
    for o in observers.iter_mut() {
        o.start(info);
    }
    *begun = true;
    if opts.time_steps {
        summary.step_wall_ns = Vec::with_capacity(clock.steps.min(1 << 20) as usize);
    }

    let alg = opts.algorithm;
    let mut dcmds: Vec<DamperCommand> =
        vec![DamperCommand::new(kind::STEP, 0, 0, dt_ns); c.dampers.len()];
    let mut lift = checks::LiftGuard::default();
    for n in 0..clock.steps {
        if opts.stop.load(Ordering::Relaxed) {
            return Err(RunError::Interrupted {
                t_s: clock.t_s(n),
                steps: n,
            });
        }
        let t0 = opts.time_steps.then(Instant::now);
        let vcmd = algorithm::vehicle_command(alg, &at, n, &clock);
        let (v, replies): (VehicleReply, Vec<DamperReply>) = match algorithm::schedule(alg) {
            Schedule::Parallel => {
                for (cmd, (p, _, _)) in dcmds.iter_mut().zip(&c.dampers) {
                    *cmd = algorithm::damper_command(alg, &at, p.index(), n, &clock, None);
                }
                post_vehicle(c, &vcmd, &clock)?;
                post_dampers(c, &dcmds, &clock)?;
                let mut r = collect(
                    c,
                    Want::All,
                    n,
                    clock.t_s(n),
                    opts.step_timeout,
                    &opts.backoff,
                )?;
                let v = r.vehicle();
                checks::vehicle(&clock, c.vehicle.name(), &v, kind::STEP, n)?;
                (v, r.dampers)
            }
            Schedule::VehicleFirst => {
                post_vehicle(c, &vcmd, &clock)?;
                let v = collect(
                    c,
                    Want::Vehicle,
                    n,
                    clock.t_s(n),
                    opts.step_timeout,
                    &opts.backoff,
                )?
                .vehicle();
                checks::vehicle(&clock, c.vehicle.name(), &v, kind::STEP, n)?;
                for (cmd, (p, _, _)) in dcmds.iter_mut().zip(&c.dampers) {
                    *cmd =
                        algorithm::damper_command(alg, &at, p.index(), n, &clock, Some(&v.signals));
                }
                post_dampers(c, &dcmds, &clock)?;
                (
                    v,
                    collect(
                        c,
                        Want::Dampers,
                        n,
                        clock.t_s(n),
                        opts.step_timeout,
                        &opts.backoff,
                    )?
                    .dampers,
                )
            }
        };
        // (The vehicle's reply is checked in each schedule, before anything uses it.)
        lift.check(opts.wheel_lift, &clock, c.vehicle.name(), &v.signals, n)?;
        let applied_start = algorithm::applied_forces(&vcmd, 0.0, &at.vehicle);
        let applied_end = algorithm::applied_forces(&vcmd, 1.0, &v.signals);
        at.vehicle = v.signals;
        for (((p, d, _), reply), cmd) in c.dampers.iter().zip(&replies).zip(&dcmds) {
            checks::damper(
                &clock,
                d.name(),
                reply,
                kind::STEP,
                n,
                opts.max_damper_force_n,
            )?;
            let prev = at.dampers[p.index()];
            at.dampers[p.index()] = DamperState::after(
                &prev,
                reply.signals,
                cmd.stroke.stroke_end_m,
                cmd.stroke.velocity_end_m_per_s,
                clock.dt.as_secs_f64(),
            );
        }
        summary.completed_steps = n + 1;
        let rec = record(
            n,
            clock.t(n + 1).as_ns(),
            &at,
            &present,
            [applied_start, applied_end],
        );
        for o in observers.iter_mut() {
            o.step(&rec);
        }
        if let Some(t0) = t0 {
            summary.step_wall_ns.push(t0.elapsed().as_nanos() as u64);
        }
    }
    Ok(())
}
