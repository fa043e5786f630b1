//! shearcell's DEM engine: spheres and walls with the linear contact law of Luding (2008), as
//! used in the split-bottom study of `shared/paper.md`. See ARCHITECTURE.md for the parts.

pub mod boundary;
pub mod branch;
pub mod checks;
pub mod config;
pub mod contact;
pub mod drift;
pub mod engine;
pub mod neighbor;
pub mod output;
pub mod protocol;
pub mod rng;
pub mod run;
pub mod scene;
pub mod snapshot;
pub mod state;
pub mod walls;

pub use engine::Simulation;
