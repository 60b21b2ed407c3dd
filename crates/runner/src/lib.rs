//! The library behind the `powder` binary: scenes, Parquet storage,
//! progress and the subcommands. It is the only crate that knows files,
//! serialization and the terminal; the physics is in `packing-core`,
//! `shake-sim` and `analysis`.

// The doc comments of clap arguments are the command's --help text, where
// `<N>` is the usual placeholder notation, not an HTML tag.
#![allow(rustdoc::invalid_html_tags)]

pub mod cli;
pub mod commands;
pub mod crash;
pub mod limits;
pub mod progress;
pub mod scene;
pub mod store;
