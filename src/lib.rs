//! fm2cover plans UAV coverage missions: it picks the zigzag band angle α with the
//! shortest path by Differential Evolution, then turns that zigzag into a smooth,
//! obstacle-free 3D path at a fixed height above the ground with Fast Marching
//! Square (González et al., "Coverage Mission for UAVs using Differential Evolution
//! and Fast Marching Square Methods"). The core (`terrain` … `plan`) knows nothing of
//! HTTP; `api` and `jobs` serve it.

pub mod api;
pub mod cli;
pub mod config;
pub mod control;
pub mod coverage;
pub mod examples;
pub mod export;
pub mod fm2;
pub mod fmm;
pub mod geometry;
pub mod jobs;
pub mod optimize;
pub mod plan;
pub mod replan;
pub mod request;
pub mod terrain;
