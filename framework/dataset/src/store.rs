//! Parquet files of windows.
