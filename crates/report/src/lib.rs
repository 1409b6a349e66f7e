#![doc = include_str!("../README.md")]
//!
//! # Layout
//!
//! - [`figure`]: a figure as panels of named series, rendered to SVG and PNG.
//! - [`document`]: a page as blocks, rendered to Markdown and self-contained HTML.
//! - [`pages`]: the content of each kind of result: [`pages::run`] (with the paper's
//!   [`pages::paper`] data and [`pages::sensitivity`]), [`pages::study`], [`pages::tune`],
//!   [`pages::compare`], [`pages::verify`].
//! - [`folders`]: each result folder written whole (the engine's files and the pages) into a
//!   claimed destination, and [`folders::remake`].
//! - [`terminal`]: the tables the command line prints.

pub mod document;
pub mod figure;
pub mod folders;
pub mod pages;
pub mod terminal;
