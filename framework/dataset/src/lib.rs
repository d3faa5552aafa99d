//! sous's learning data: the windowed dataset the learned monitors are trained on.
//!
//! An episode (one run of a collection tree on one food and seed) is cut into 0.1 s windows, each
//! with the paper's 832 features, what the robot was doing (the knife's skill), the simulator's
//! true contact state where there is one, and the label a network learns. Windows are stored as
//! Parquet, one file per episode, readable by pandas, polars and PyTorch without custom code
//! (`docs/dataset.md` lists the columns).
//!
//! # Storage
//!
//! [`store::write_windows`] writes an episode's rows and metadata (keys like `sous.window_s`) to
//! one SNAPPY-compressed Parquet file, atomically and byte-for-byte reproducibly;
//! [`store::read_windows`] reads one back, naming the file and the column of whatever is wrong
//! with it; [`store::dataset_files`] lists a dataset's files. The columns are the row's fields in
//! order, then the 832 features under their layout names (`mic0.mfcc.0` … `wrench.t-0.tz`):
//! [`store::column_names`] lists them, and `check_dataset.py` checks files with pandas and pyarrow.

pub mod episode;
pub mod label;
pub mod store;
pub mod window;

pub use episode::{CycleData, EpisodeError, EpisodeInfo, Windower, Windowing};
pub use window::{MICS, WindowRow};
