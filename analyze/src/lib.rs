//! shearcell analysis: reads logs (never links the engine) into polars frames.

pub mod export;
pub mod info;
pub mod load;
