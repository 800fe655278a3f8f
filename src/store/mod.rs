//! The SQLite result store: open, pragmas, migrations, claiming jobs, writing results.
