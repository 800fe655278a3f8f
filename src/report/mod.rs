//! Reports: tables (Markdown, CSV), plots (SVG) and crack-pattern pictures.

pub mod pictures;
pub mod plots;
