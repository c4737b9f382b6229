//! Experiments: TOML configs, the (method, seed) grid runner, and the report.
pub mod buffers;
pub mod config;
pub mod report;
pub mod results;
pub mod runner;
