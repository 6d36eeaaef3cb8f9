//! Where the processes of one multi-process run execute, and how each waits.
//!
//! The step's critical path is the vehicle's own step (≈ 18 µs) while the four dampers
//! (≈ 2.5 µs each) run beside it. On two cores that is only reached when the vehicle has a core
//! to itself and the dampers and the orchestrator share the other: the vehicle may then spin
//! between steps (it takes time from no one), while the dampers and the orchestrator hand their
//! CPU round with `yield` polls before they park. Left to the scheduler, the six processes of a
//! run migrate and spin against each other on both cores, the vehicle's among them.
//!
//! [`plan`] decides from the CPUs this process may use (`sched_getaffinity`, so `taskset` and
//! cgroup limits are respected):
//! * one CPU: nothing pinned, every participant parks at once (spinning only delays the peer
//!   that has the work);
//! * two CPUs: the vehicle alone on the first (spinning up to 1 ms before it parks); the
//!   orchestrator and the dampers on the second (the default spin-then-park);
//! * three or more: the vehicle on the first, the orchestrator on the second, the dampers on the
//!   rest (spinning like the vehicle when each has a CPU of its own).
//!
//! [`Placement::Off`] leaves everything to the scheduler with the default wait strategy (used by
//! studies running several runs at once, whose processes outnumber the cores anyway: there each
//! job's worker thread is pinned to a CPU of its own when there are enough, so one run's
//! processes share one CPU, `studies::jobs`).

use nix::sched::{CpuSet, sched_getaffinity, sched_setaffinity};
use nix::unistd::Pid;

/// Whether a run places its processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Placement {
    /// Pin the vehicle alone on one CPU, the orchestrator and the dampers on the other(s), and
    /// give each participant the wait strategy of its CPU ([`plan`]).
    Auto,
    /// Leave placement to the scheduler (the default wait strategy everywhere).
    #[default]
    Off,
}

/// The wait strategy a participant gets, as the value of `YAWDAMP_PARTICIPANT_SPINS`
/// (`count/µs`, see `transport::Backoff`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Role {
    /// CPUs the process is pinned to (empty: not pinned).
    pub cpus: Vec<usize>,
    /// Spin polls before parking, and their wall-time bound in µs.
    pub spins: Option<(u32, u64)>,
}

impl Role {
    fn unpinned() -> Self {
        Self {
            cpus: vec![],
            spins: None,
        }
    }
    /// The environment a spawned participant gets for this role.
    pub fn env(&self) -> Vec<(String, String)> {
        self.spins
            .map(|(n, us)| vec![("YAWDAMP_PARTICIPANT_SPINS".to_string(), format!("{n}/{us}"))])
            .unwrap_or_default()
    }
}

/// The placement of one run's processes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    pub orchestrator: Role,
    pub vehicle: Role,
    pub dampers: Role,
}

/// A participant alone on its CPU: spins up to 1 ms before it parks (it takes time from no one;
/// the gap between two of the vehicle's steps is the orchestrator's and the dampers' share).
pub const ALONE_SPINS: (u32, u64) = (20_000, 1_000);
/// A participant alone with its process on one CPU (one CPU in all): parks at once, spinning
/// only delays the process that has the work.
pub const PARK_SPINS: (u32, u64) = (0, 0);

/// `YAWDAMP_<name>` as `count/µs`, for tuning runs (`YAWDAMP_VEHICLE_SPINS`,
/// `YAWDAMP_DAMPER_SPINS` override the plan's wait strategy of that role).
fn env_spins(name: &str) -> Option<(u32, u64)> {
    let v = std::env::var(format!("YAWDAMP_{name}")).ok()?;
    let (n, us) = v.split_once('/')?;
    Some((n.trim().parse().ok()?, us.trim().parse().ok()?))
}

/// The placement for `n_dampers` dampers on the CPUs `allowed` (see the module doc), with the
/// tuning overrides of the environment.
pub fn plan(allowed: &[usize], n_dampers: usize) -> Plan {
    let mut p = plan_for(allowed, n_dampers);
    if let Some(s) = env_spins("VEHICLE_SPINS") {
        p.vehicle.spins = Some(s);
    }
    if let Some(s) = env_spins("DAMPER_SPINS") {
        p.dampers.spins = Some(s);
    }
    p
}

fn plan_for(allowed: &[usize], n_dampers: usize) -> Plan {
    match allowed {
        [] => Plan {
            orchestrator: Role::unpinned(),
            vehicle: Role::unpinned(),
            dampers: Role::unpinned(),
        },
        [_] => {
            let park = Role {
                cpus: vec![],
                spins: Some(PARK_SPINS),
            };
            Plan {
                orchestrator: Role::unpinned(),
                vehicle: park.clone(),
                dampers: park,
            }
        }
        [v, o] => Plan {
            orchestrator: Role {
                cpus: vec![*o],
                spins: None,
            },
            vehicle: Role {
                cpus: vec![*v],
                spins: Some(ALONE_SPINS),
            },
            // Measured (BENCHMARKS.md): dampers that park at once on the shared CPU pay a
            // futex wake-up each per step (null step 19 µs against 8 µs spinning), so they keep
            // the default spin-then-park strategy, whose yields hand the CPU round.
            dampers: Role {
                cpus: vec![*o],
                spins: None,
            },
        },
        [v, o, rest @ ..] => Plan {
            orchestrator: Role {
                cpus: vec![*o],
                spins: None,
            },
            vehicle: Role {
                cpus: vec![*v],
                spins: Some(ALONE_SPINS),
            },
            dampers: Role {
                cpus: rest.to_vec(),
                spins: (n_dampers <= rest.len()).then_some(ALONE_SPINS),
            },
        },
    }
}

/// The CPUs this process may run on.
pub fn allowed_cpus() -> Vec<usize> {
    match sched_getaffinity(Pid::from_raw(0)) {
        Ok(set) => (0..CpuSet::count())
            .filter(|&c| set.is_set(c).unwrap_or(false))
            .collect(),
        Err(_) => vec![],
    }
}

/// A placement the kernel refused.
#[derive(Debug, thiserror::Error)]
pub enum PinError {
    #[error("CPU {cpu}: {source}")]
    Cpu { cpu: usize, source: nix::Error },
    #[error("sched_setaffinity of pid {pid} to CPUs {cpus:?}: {source}")]
    Affinity {
        pid: u32,
        cpus: Vec<usize>,
        source: nix::Error,
    },
}

/// Pins `pid` (0: the calling thread) to `cpus`; nothing when `cpus` is empty.
pub fn pin(pid: u32, cpus: &[usize]) -> Result<(), PinError> {
    if cpus.is_empty() {
        return Ok(());
    }
    let mut set = CpuSet::new();
    for &c in cpus {
        set.set(c)
            .map_err(|source| PinError::Cpu { cpu: c, source })?;
    }
    sched_setaffinity(Pid::from_raw(pid as i32), &set).map_err(|source| PinError::Affinity {
        pid,
        cpus: cpus.to_vec(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plan for one, two, three and five CPUs, as the module doc states it.
    #[test]
    fn the_vehicle_gets_a_cpu_of_its_own_when_there_are_two() {
        let one = plan(&[3], 4);
        assert!(
            one.vehicle.cpus.is_empty()
                && one.dampers.spins == Some(PARK_SPINS)
                && one.vehicle.spins == Some(PARK_SPINS)
        );
        let two = plan(&[0, 1], 4);
        assert_eq!(
            (
                two.vehicle.cpus.clone(),
                two.orchestrator.cpus.clone(),
                two.dampers.cpus.clone()
            ),
            (vec![0], vec![1], vec![1])
        );
        assert_eq!(
            (two.vehicle.spins, two.dampers.spins),
            (Some(ALONE_SPINS), None)
        );
        let three = plan(&[0, 1, 2], 4);
        assert_eq!(
            (three.dampers.cpus.clone(), three.dampers.spins),
            (vec![2], None)
        );
        let six = plan(&[0, 1, 2, 3, 4, 5], 4);
        assert_eq!(
            (six.dampers.cpus.clone(), six.dampers.spins),
            (vec![2, 3, 4, 5], Some(ALONE_SPINS))
        );
        assert_eq!(
            one.dampers.env(),
            vec![("YAWDAMP_PARTICIPANT_SPINS".to_string(), "0/0".to_string())]
        );
        assert!(two.dampers.env().is_empty());
        assert!(plan(&[], 4).vehicle.env().is_empty());
    }

    /// Pinning this thread to one allowed CPU is seen by `sched_getaffinity`, and restoring the
    /// old set works (validated against the kernel's own record of the mask).
    #[test]
    fn pinning_is_what_the_kernel_reports() {
        let before = allowed_cpus();
        assert!(!before.is_empty());
        std::thread::spawn(move || {
            pin(0, &before[..1]).unwrap();
            assert_eq!(allowed_cpus(), before[..1].to_vec());
            pin(0, &before).unwrap();
            assert_eq!(allowed_cpus(), before);
        })
        .join()
        .unwrap();
    }
}
