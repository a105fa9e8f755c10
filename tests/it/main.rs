//! Integration tests: one binary, a module per area.

mod api;
mod cli;
mod de_sweep;
mod exports;
mod planner;
mod viewer;
