//! Wheel–rail contact, equivalent conicity, track geometry and irregularities (the reference
//! locomotive's wheel–rail states and the reference study's tracks).
//!
//! [`geometry`] holds the interface the vehicle model consumes every step: the contact
//! geometry of a wheelset as a function of its lateral displacement ([`ContactGeometry`]) and
//! the creep-force law ([`CreepModel`]).
//!
//! Modules: [`profile`] (SIMPACK/CSV profiles), [`contact`] (contact lookup table),
//! [`conicity`] (EN 15302), [`creep`] (Kalker + Shen–Hedrick–Elkins), [`track`] (design line,
//! S-curve, frame), [`irregularity`] (spectra, synthesis, measured files), [`states`] (the
//! three shipped wheel–rail states). Nothing here writes a file: the CSV/PNG reports of the CLI
//! are `orchestrator::reports::wheelrail`'s.

// `!(x > 0.0)` is used on purpose: it is true for NaN, so bad input falls on the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod conicity;
pub mod contact;
pub mod creep;
pub mod geometry;
pub mod hertz;
pub mod irregularity;
pub mod profile;
pub mod states;
pub mod track;

pub use geometry::{
    ConeContact, ContactGeometry, CreepForce, CreepModel, Creepage, PerfectTangent, TrackGeometry,
    TrackPoint, WheelContact, WheelsetGeometry,
};
