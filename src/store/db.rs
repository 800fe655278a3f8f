//! Opening the store: WAL, `synchronous=NORMAL`, `foreign_keys=ON`, a busy timeout,
//! immediate write transactions, and the schema migrated to the latest version with
//! `rusqlite_migration` (guarded by `PRAGMA user_version`). Migrations are the files
//! `migrations/NNNN_name.sql`, embedded at build time; a database whose schema is
//! newer than this binary is refused.

use std::path::{Path, PathBuf};
use std::sync::LazyLock;
use std::time::Duration;

use include_dir::{include_dir, Dir};
use rusqlite::{Connection, OpenFlags, TransactionBehavior};
use rusqlite_migration::{Migrations, M};
use thiserror::Error;

static MIGRATIONS_DIR: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/migrations");

/// The embedded migrations, in file-name order.
static MIGRATIONS: LazyLock<Vec<&'static str>> = LazyLock::new(|| {
    let mut files: Vec<_> = MIGRATIONS_DIR
        .files()
        .filter(|f| f.path().extension().is_some_and(|e| e == "sql"))
        .collect();
    files.sort_by_key(|f| f.path().to_path_buf());
    files.iter().filter_map(|f| f.contents_utf8()).collect()
});

/// The schema version this binary writes: the number of migrations.
pub static SCHEMA_VERSION: LazyLock<usize> = LazyLock::new(|| MIGRATIONS.len());

/// How long a connection waits for another process's write lock.
pub const BUSY_TIMEOUT: Duration = Duration::from_secs(30);

/// What can go wrong with the store.
#[derive(Debug, Error)]
pub enum StoreError {
    /// An SQLite error.
    #[error(transparent)]
    Sqlite(#[from] rusqlite::Error),
    /// Migrating the schema failed.
    #[error("migrating the schema: {0}")]
    Migration(#[from] rusqlite_migration::Error),
    /// The database was written by a newer `shatter`.
    #[error("{path}: schema version {found} is newer than this binary's {supported}: use a newer shatter")]
    TooNew {
        /// The database.
        path: String,
        /// Its `user_version`.
        found: usize,
        /// This binary's schema version.
        supported: usize,
    },
    /// A read-only open of a database that has not been migrated to this version.
    #[error("{path}: schema version {found} is older than this binary's {supported}: run `shatter run` on it once to upgrade it")]
    TooOld {
        /// The database.
        path: String,
        /// Its `user_version`.
        found: usize,
        /// This binary's schema version.
        supported: usize,
    },
    /// A read-only open of a file that does not exist.
    #[error("{0}: no such database (`shatter run SPEC` creates it)")]
    Missing(String),
    /// A campaign name reused with a different model.
    #[error("campaign `{name}` already exists in {path} with a different model ({detail}); give this spec a new name")]
    CampaignConflict {
        /// The campaign name.
        name: String,
        /// The database.
        path: String,
        /// The first difference.
        detail: String,
    },
    /// A campaign that is not in the database.
    #[error("{path}: no campaign named `{name}`")]
    NoSuchCampaign {
        /// The campaign name.
        name: String,
        /// The database.
        path: String,
    },
}

/// An open store: one connection and the path it came from.
pub struct Store {
    pub(crate) conn: Connection,
    path: PathBuf,
}

/// The `user_version` of an open connection.
pub fn schema_version(conn: &Connection) -> Result<usize, StoreError> {
    let v: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    Ok(v.max(0) as usize)
}

impl Store {
    /// Opens (creating it if needed) the database at `path` for writing, and migrates
    /// it to the latest schema.
    pub fn open(path: &Path) -> Result<Store, StoreError> {
        let mut conn = Connection::open(path)?;
        conn.busy_timeout(BUSY_TIMEOUT)?;
        let mode: String = conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
        if !mode.eq_ignore_ascii_case("wal") {
            tracing::warn!("{}: journal_mode is {mode}, not wal", path.display());
        }
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.pragma_update(None, "foreign_keys", "ON")?;
        conn.set_transaction_behavior(TransactionBehavior::Immediate);
        let store = Store {
            conn,
            path: path.to_path_buf(),
        };
        store.check_not_newer()?;
        let mut store = store;
        store.migrate()?;
        Ok(store)
    }

    /// Opens an existing database read-only (`SQLITE_OPEN_READ_ONLY` and
    /// `query_only`): nothing done through it can change the file.
    pub fn open_read_only(path: &Path) -> Result<Store, StoreError> {
        if !path.exists() {
            return Err(StoreError::Missing(path.display().to_string()));
        }
        let flags = OpenFlags::SQLITE_OPEN_READ_ONLY
            | OpenFlags::SQLITE_OPEN_NO_MUTEX
            | OpenFlags::SQLITE_OPEN_URI;
        let conn = Connection::open_with_flags(path, flags)?;
        conn.busy_timeout(BUSY_TIMEOUT)?;
        conn.pragma_update(None, "query_only", "ON")?;
        let store = Store {
            conn,
            path: path.to_path_buf(),
        };
        store.check_not_newer()?;
        let found = schema_version(&store.conn)?;
        if found < *SCHEMA_VERSION {
            return Err(StoreError::TooOld {
                path: store.path_str(),
                found,
                supported: *SCHEMA_VERSION,
            });
        }
        Ok(store)
    }

    /// The connection (for queries).
    pub fn conn(&self) -> &Connection {
        &self.conn
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub(crate) fn path_str(&self) -> String {
        self.path.display().to_string()
    }

    fn check_not_newer(&self) -> Result<(), StoreError> {
        let found = schema_version(&self.conn)?;
        if found > *SCHEMA_VERSION {
            return Err(StoreError::TooNew {
                path: self.path_str(),
                found,
                supported: *SCHEMA_VERSION,
            });
        }
        Ok(())
    }

    fn migrate(&mut self) -> Result<(), StoreError> {
        let migrations = Migrations::new(MIGRATIONS.iter().map(|sql| M::up(sql)).collect());
        if let Err(e) = migrations.to_latest(&mut self.conn) {
            // Another process may have migrated between our read of user_version and
            // our (immediate) transaction: then the schema is there and all is well.
            if schema_version(&self.conn)? != *SCHEMA_VERSION {
                return Err(e.into());
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn migrations_are_numbered_without_gaps() {
        let mut names: Vec<String> = MIGRATIONS_DIR
            .files()
            .map(|f| f.path().display().to_string())
            .collect();
        names.sort();
        assert!(!names.is_empty());
        for (i, name) in names.iter().enumerate() {
            let want = format!("{:04}_", i + 1);
            assert!(name.starts_with(&want), "{name} should start with {want}");
            assert!(name.ends_with(".sql"), "{name}");
        }
        Migrations::new(MIGRATIONS.iter().map(|sql| M::up(sql)).collect())
            .validate()
            .unwrap();
    }

    #[test]
    fn open_sets_pragmas_and_migrates() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.sqlite");
        let s = Store::open(&path).unwrap();
        let mode: String = s
            .conn
            .query_row("PRAGMA journal_mode", [], |r| r.get(0))
            .unwrap();
        assert_eq!(mode, "wal");
        let fk: i64 = s
            .conn
            .query_row("PRAGMA foreign_keys", [], |r| r.get(0))
            .unwrap();
        assert_eq!(fk, 1);
        let sync: i64 = s
            .conn
            .query_row("PRAGMA synchronous", [], |r| r.get(0))
            .unwrap();
        assert_eq!(sync, 1, "NORMAL");
        assert_eq!(schema_version(&s.conn).unwrap(), *SCHEMA_VERSION);
        drop(s);
        // Opening again is a no-op.
        Store::open(&path).unwrap();
    }

    #[test]
    fn newer_schema_is_refused_both_ways() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.sqlite");
        let s = Store::open(&path).unwrap();
        s.conn
            .pragma_update(None, "user_version", (*SCHEMA_VERSION + 1) as i64)
            .unwrap();
        drop(s);
        for e in [Store::open(&path).err(), Store::open_read_only(&path).err()] {
            let e = e.expect("refused").to_string();
            assert!(e.contains("newer than this binary"), "{e}");
        }
    }

    #[test]
    fn read_only_cannot_write() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.sqlite");
        drop(Store::open(&path).unwrap());
        let s = Store::open_read_only(&path).unwrap();
        assert!(s.conn.execute("DELETE FROM jobs", []).is_err());
        assert!(Store::open_read_only(&dir.path().join("none.sqlite")).is_err());
    }
}
