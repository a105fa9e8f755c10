//! Integration tests: one binary, a module per area.

mod api;
mod cli;
mod de_sweep;
mod dockerfile;
mod exports;
mod planner;
mod readme;
mod replan;
mod viewer;
