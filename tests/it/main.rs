//! Integration tests: one binary, a module per area.

mod access;
mod api;
mod budget;
mod cancel;
mod cli;
mod corpus;
mod de_sweep;
mod dem;
mod dockerfile;
mod exports;
mod fixtures;
mod fleet;
mod fleet_legs;
mod fuzz;
mod home;
mod hostile;
mod optimum;
mod planner;
mod readme;
mod replan;
mod saturation;
mod shutdown;
mod spacing;
mod survey;
mod viewer;
