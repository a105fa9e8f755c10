//! Fast Marching Square (paper §III-C, §IV, Algorithm 1; DESIGN §1.4): the corridor
//! W0 around the zigzag, the velocity map W, the flight-level imposition, arrival
//! times from the goal and the path by gradient descent.

pub mod ceiling;
pub mod corridor;
pub mod detour;
pub mod field;
pub mod planner;
pub mod refine;
pub mod velocity;
pub mod window;

pub use corridor::corridor_mask;
pub use field::ArrivalField;
pub use planner::{
    check_window_size, flight_point, max_climb_deg, plan_path, solve_between, Fm2Error, Fm2Path,
    Fm2Settings, Fm2Timings, DEFAULT_MAX_CLIMB_DEG,
};
pub use refine::PlanningGrid;
pub use velocity::{flight_level_speeds, velocity_2d};
pub use window::Window;
