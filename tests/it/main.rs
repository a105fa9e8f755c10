//! Integration tests: one binary, a module per area.

mod access;
mod api;
mod cli;
mod corpus;
mod de_sweep;
mod exports;
mod fuzz;
mod planner;
mod saturation;
mod shutdown;
