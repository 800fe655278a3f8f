//! Reports: tables (Markdown, CSV), plots (SVG) and crack-pattern pictures.
