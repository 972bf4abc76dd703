//! Measurement: accuracy of a replay against the real frames ([`eval`]), its
//! loss stage by stage ([`stages`]), and
//! the core's maths in `f64` ([`reference`](mod@reference)), which the
//! fixed-point output is scored against.

pub mod eval;
pub mod reference;
pub mod stages;
