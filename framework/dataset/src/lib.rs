//! sous's learning data: the windowed dataset the learned monitors are trained on.
//!
//! An episode (one run of a collection tree on one food and seed) is cut into 0.1 s windows, each
//! with the paper's 832 features, what the robot was doing (the knife's skill), the simulator's
//! true contact state where there is one, and the label a network learns. Windows are stored as
//! Parquet, one file per episode, readable by pandas, polars and PyTorch without custom code
//! (`docs/dataset.md` lists the columns).

pub mod store;
pub mod window;

pub use window::{MICS, WindowRow};
