//! Simulator step benchmark (being built).
fn main() {}
