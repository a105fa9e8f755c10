//! The eikonal solver (Fast Marching Method, 2D and 3D) and gradient descent on its arrival times.
//!
//! [`arrival_times`] solves |∇T|·F = 1 from any number of [`Source`]s on a [`Shape`]d
//! grid; [`point_source`] seeds a continuous point accurately; [`descend`] follows
//! −∇T from a start to the goal. Accuracy and descent rules follow DESIGN §1.4.

pub mod descent;
mod heap;
pub mod shape;
pub mod solver;

pub use descent::{descend, DescentError, DescentSettings};
pub use shape::Shape;
pub use solver::{
    arrival_times, arrival_times_cancellable, arrival_times_until, point_source, EikonalSolver,
    FastMarching, Order, Problem, Source,
};
