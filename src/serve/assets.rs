//! The pages' script and style sheet, embedded at build time (`src/serve/assets/`)
//! and served from `/static/`: the pages load nothing from elsewhere.

/// The script of every page: polls the JSON routes, fills in the tables and draws
/// the plots as SVG.
pub const APP_JS: &str = include_str!("assets/app.js");

/// The style sheet of every page.
pub const STYLE_CSS: &str = include_str!("assets/style.css");
