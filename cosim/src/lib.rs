//! The yawdamp co-simulation engine: a lockstep master for one vehicle and four dampers that
//! exchange stroke and force every coupling step. It knows no model: a participant is anything
//! that answers the commands of [`schemas::wire`] (a child process over iceoryx2, or a handler in
//! this process), and the application (`orchestrator`) builds the participants of a scenario.
//!
//! * [`execution`]: the lockstep loop ([`execution::execute`]), the coupling algorithms, supervision
//!   of the participants, the protocol checks, [`execution::RunError`];
//! * [`participant`]: one participant as the execution sees it ([`participant::Participant`]:
//!   [`participant::Remote`] over iceoryx2, [`participant::InProcess`]) and their placement on
//!   the CPUs ([`participant::placement`]);
//! * [`observers`]: the [`observers::Observer`] interface (every completed step, read-only), the
//!   MCAP log ([`observers::mcap_log`]), the coupling-error monitor ([`observers::coupling`]),
//!   the in-memory [`observers::Recorder`], the progress bar, and the rebuilding of an
//!   interrupted log ([`observers::mcap_recover`]);
//! * [`outfile`]: output files written through a temporary name and renamed when complete.
//!
//! ```no_run
//! use cosim::observers::{Observer, Recorder};
//! // A `Recorder` keeps every step of a run in memory; the MCAP logger, the metrics and the
//! // coupling monitor are observers of the same kind, given to `execution::execute` together.
//! let mut rec = Recorder::default();
//! let _: &mut dyn Observer = &mut rec;
//! ```

pub mod execution;
pub mod observers;
pub mod outfile;
pub mod participant;

pub use execution::RunError;
