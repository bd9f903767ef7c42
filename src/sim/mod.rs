//! The simulation pass (in progress): the fleet flown through its plan by
//! quadrotor models with their controllers, avoiding each other in real
//! time and meeting disturbances. Today it holds [`orca`], the 3-D
//! reciprocal collision avoidance step; the dynamics, the controller of the
//! paper's eq. 12–15, the disturbances and the report's `simulation`
//! section come with the simulation issue.

pub mod orca;
