//! The library behind the `powder` binary: scenes, Parquet storage,
//! progress and the subcommands. It is the only crate that knows files,
//! serialization and the terminal; the physics is in `packing-core`,
//! `shake-sim` and `analysis`.

pub mod cli;
pub mod commands;
pub mod progress;
pub mod scene;
pub mod store;
