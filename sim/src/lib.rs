//! Simulation for ictrl: rapier3d physics of the robots and (later) the imitation environment.
//!
//! | module | what |
//! |---|---|
//! | `physics/` | robot template (bodies, shapes, joints), one world per robot, terrain |
//! | `env/` | the imitation environment: bounded residual, observations, rewards, DR, metrics |
//! | `stand.rs` | the standing check and the physics benchmark |

pub mod env;
mod error;
pub mod physics;
mod stand;

pub use error::{Result, SimError};
pub use stand::{SimBench, StandReport, bench_sim, stand, standing_world};
