//! shearcell analysis: reads logs (never links the engine) into polars frames and computes the
//! paper's coarse-grained fields, shear band, sub-networks and sweep tables.

pub mod aggregate;
pub mod analysis;
pub mod band;
pub mod cg;
pub mod classify;
pub mod colormap;
pub mod export;
pub mod fields;
pub mod figure_data;
pub mod figures;
pub mod grid;
pub mod info;
pub mod load;
pub mod partial_volume;
pub mod pdf;
#[cfg(feature = "rerun")]
pub mod rerun_view;
pub mod steady;
pub mod summary;
pub mod sweep;
pub mod tables;
pub mod tensor;
pub mod vtk;
