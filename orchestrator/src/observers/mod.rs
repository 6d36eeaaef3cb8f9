//! The application's observers, beside the engine's ([`cosim::observers`]): the ride and safety
//! metrics of a locomotive run ([`metrics_obs`]) and their record ([`metrics_file`]).

pub mod metrics_file;
pub mod metrics_obs;
