//! Opening the store: WAL, `synchronous=NORMAL`, `foreign_keys=ON`, a busy timeout,
//! immediate write transactions, and the schema migrated to the latest version
//! (guarded by `PRAGMA user_version`, in one immediate transaction). Migrations are the
//! files `migrations/NNNN_name.sql`, embedded at build time. A database whose schema
//! is newer than this binary is refused before anything in it changes; a new database
//! appears complete or not at all (see [`Store::open`]); a read-only open never writes,
//! falls back to `immutable=1` where SQLite cannot create the WAL index, and reads a
//! database of an older schema from a migrated temporary copy ([`MigratedCopy`]).

use std::path::{Path, PathBuf};
use std::sync::LazyLock;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use include_dir::{include_dir, Dir};
use rusqlite::{Connection, OpenFlags, TransactionBehavior, MAIN_DB};
use thiserror::Error;

static MIGRATIONS_DIR: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/migrations");

/// The embedded migrations, in file-name order.
pub(crate) static MIGRATIONS: LazyLock<Vec<&'static str>> = LazyLock::new(|| {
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
    /// Opening or first reading the database failed (e.g. not a database).
    #[error("{path}: {source}")]
    Open {
        /// The database.
        path: String,
        /// The error.
        #[source]
        source: rusqlite::Error,
    },
    /// Creating a new database failed.
    #[error("{path}: cannot create the database: {source}")]
    Create {
        /// The database.
        path: String,
        /// The error.
        #[source]
        source: rusqlite::Error,
    },
    /// Migrating the schema failed.
    #[error("{path}: migrating the schema: {source}")]
    Migrate {
        /// The database.
        path: String,
        /// The error.
        #[source]
        source: rusqlite::Error,
    },
    /// A database opened for writing that this process cannot write.
    #[error("{path}: read-only ({reason}); this command writes the database: use a copy in a writable folder")]
    ReadOnly {
        /// The database.
        path: String,
        /// What SQLite or the file system said.
        reason: String,
    },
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
    /// A read-only open of an older schema whose migrated copy could not be made.
    #[error("{path}: schema version {found} is older than this binary's; reading it needs a migrated copy, which failed: {reason}")]
    ReadCopy {
        /// The database.
        path: String,
        /// Its `user_version`.
        found: usize,
        /// Why the copy failed.
        reason: String,
    },
    /// A campaign whose stored spec (`campaigns.spec_json`) cannot be read back.
    #[error("{path}: campaign `{name}`: its stored spec cannot be read ({reason}); register it again with `shatter run SPEC`")]
    StoredSpec {
        /// The campaign name.
        name: String,
        /// The database.
        path: String,
        /// Why.
        reason: String,
    },
    /// A read-only open of a file that does not exist.
    #[error("{0}: no such database (`shatter run SPEC` creates it)")]
    Missing(String),
    /// A file that a command would create exists already.
    #[error("{0}: exists already; refusing to overwrite it")]
    Exists(String),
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
    note: Option<String>,
    /// For a read-only open of an older schema: the migrated copy the connection
    /// reads (removed when the store is dropped).
    copy: Option<MigratedCopy>,
}

/// A copy of a database of an older schema, migrated to this binary's, in a new
/// temporary folder that is removed when this is dropped. The copy is made with
/// `VACUUM INTO` (which reads the `-wal` too, and writes nothing to the source).
pub(crate) struct MigratedCopy {
    path: PathBuf,
    dir: PathBuf,
}

impl MigratedCopy {
    /// Copies and migrates `source` (read `immutable=1` where `immutable`); the error
    /// says why in words.
    pub(crate) fn new(source: &Path, immutable: bool) -> Result<MigratedCopy, String> {
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let dir =
            std::env::temp_dir().join(format!("shatter-migrated-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| {
            format!(
                "cannot make a folder for a migrated copy ({}): {e}",
                dir.display()
            )
        })?;
        let copy = MigratedCopy {
            path: dir.join("copy.sqlite"),
            dir,
        };
        let fail = |what: &str, e: &dyn std::fmt::Display| format!("{what}: {e}");
        {
            // Read-only, but without `query_only`, which VACUUM INTO needs.
            let flags = OpenFlags::SQLITE_OPEN_READ_ONLY
                | OpenFlags::SQLITE_OPEN_NO_MUTEX
                | OpenFlags::SQLITE_OPEN_URI;
            let mut uri = file_uri(source);
            if immutable {
                uri.push_str("?immutable=1");
            }
            let conn = Connection::open_with_flags(uri, flags)
                .map_err(|e| fail("opening it to copy", &e))?;
            conn.busy_timeout(BUSY_TIMEOUT)
                .map_err(|e| fail("opening it to copy", &e))?;
            conn.execute("VACUUM INTO ?1", [copy.path.to_string_lossy().as_ref()])
                .map_err(|e| fail("copying it to a temporary file", &e))?;
        }
        Store::open(&copy.path).map_err(|e| fail("migrating a temporary copy", &e))?;
        Ok(copy)
    }

    /// The migrated copy.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for MigratedCopy {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The `user_version` of an open connection.
pub fn schema_version(conn: &Connection) -> Result<usize, StoreError> {
    let v: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    Ok(v.max(0) as usize)
}

/// How long a read-only open waits for a database that another process is creating
/// (no schema yet) to get its schema.
pub const CREATION_WAIT: Duration = Duration::from_secs(5);

impl Store {
    /// Opens (creating it if needed) the database at `path` for writing, and migrates
    /// it to the latest schema.
    ///
    /// Nothing is changed in a database that is refused: the schema version is read
    /// before any pragma is set. A new database is built under a temporary name in the
    /// same folder and linked into place complete (schema and WAL mode), so that
    /// processes starting at once on a new path, and readers, never see it half made.
    /// Migrations run in one `BEGIN IMMEDIATE` transaction that re-reads the version.
    pub fn open(path: &Path) -> Result<Store, StoreError> {
        let name = path.display().to_string();
        let in_place = if path.exists() {
            false
        } else {
            !create_new(path)?
        };
        let mut flags = OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        if in_place {
            flags |= OpenFlags::SQLITE_OPEN_CREATE;
        }
        let opened = |source| StoreError::Open {
            path: name.clone(),
            source,
        };
        let mut conn = Connection::open_with_flags(path, flags).map_err(opened)?;
        conn.busy_timeout(BUSY_TIMEOUT).map_err(opened)?;
        // The version first: a refused database must stay as it is.
        let found = match schema_version(&conn) {
            Ok(v) => v,
            Err(e) if !writable(path) => return Err(read_only(path, e)),
            Err(StoreError::Sqlite(e)) => return Err(opened(e)),
            Err(e) => return Err(e),
        };
        if found > *SCHEMA_VERSION {
            return Err(StoreError::TooNew {
                path: name,
                found,
                supported: *SCHEMA_VERSION,
            });
        }
        if conn.is_readonly(MAIN_DB).map_err(opened)? || !writable(path) {
            return Err(StoreError::ReadOnly {
                path: name,
                reason: "cannot write the file or its folder".into(),
            });
        }
        set_write_pragmas(&conn, path).map_err(opened)?;
        if found < *SCHEMA_VERSION {
            migrate(&mut conn, &name)?;
        }
        conn.pragma_update(None, "foreign_keys", "ON")
            .map_err(opened)?;
        conn.set_transaction_behavior(TransactionBehavior::Immediate);
        Ok(Store {
            conn,
            path: path.to_path_buf(),
            note: None,
            copy: None,
        })
    }

    /// Opens an existing database read-only (`SQLITE_OPEN_READ_ONLY` and
    /// `query_only`, URI file names off): nothing done through it can change the file.
    ///
    /// A WAL database in a folder this process cannot write (where SQLite cannot
    /// create the `-shm` index) is opened `immutable=1` instead, with a
    /// [`note`](Store::note) saying so. A database with no schema yet (being created
    /// by another process) is waited for up to [`CREATION_WAIT`].
    pub fn open_read_only(path: &Path) -> Result<Store, StoreError> {
        if !path.exists() {
            return Err(StoreError::Missing(path.display().to_string()));
        }
        let name = path.display().to_string();
        let opened = |source| StoreError::Open {
            path: name.clone(),
            source,
        };
        let (conn, note) = match open_ro(path, false) {
            Ok(conn) => (conn, None),
            Err(e) if is_wal_file(path) && !writable_dir(path) => {
                let conn = open_ro(path, true).map_err(|_| opened(e))?;
                let wal = wal_path(path);
                let ignored = std::fs::metadata(&wal).is_ok_and(|m| m.len() > 0);
                let mut note = format!(
                    "{name}: opened as immutable: this process cannot write its folder, \
                     which SQLite needs to read a WAL database; changes made while this \
                     command runs are not seen"
                );
                if ignored {
                    note.push_str(&format!(
                        "; {} holds committed data that is NOT read: open the database \
                         once where its folder is writable to fold it in",
                        wal.display()
                    ));
                }
                (conn, Some(note))
            }
            Err(e) => return Err(opened(e)),
        };
        let mut store = Store {
            conn,
            path: path.to_path_buf(),
            note,
            copy: None,
        };
        let started = Instant::now();
        let found = loop {
            let found = schema_version(&store.conn).map_err(|e| match e {
                StoreError::Sqlite(e) => opened(e),
                e => e,
            })?;
            if found == 0 && started.elapsed() < CREATION_WAIT && store.is_empty()? {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
            break found;
        };
        if found > *SCHEMA_VERSION {
            return Err(StoreError::TooNew {
                path: name,
                found,
                supported: *SCHEMA_VERSION,
            });
        }
        if found < *SCHEMA_VERSION {
            if found == 0 {
                return Err(StoreError::TooOld {
                    path: name,
                    found,
                    supported: *SCHEMA_VERSION,
                });
            }
            // An older schema (a committed result file, say): read a migrated copy,
            // and leave the file as it is.
            let immutable = store.note.is_some();
            let copy =
                MigratedCopy::new(path, immutable).map_err(|reason| StoreError::ReadCopy {
                    path: name.clone(),
                    found,
                    reason,
                })?;
            store.conn = open_ro(copy.path(), false).map_err(opened)?;
            let note = format!(
                "{name}: schema version {found} (this binary's is {}): read from a migrated \
                 temporary copy; the file is unchanged (`shatter run` or `shatter merge` \
                 into it upgrades it)",
                *SCHEMA_VERSION
            );
            store.note = Some(match store.note.take() {
                Some(n) => format!("{n}; {note}"),
                None => note,
            });
            store.copy = Some(copy);
        }
        Ok(store)
    }

    /// The file the connection reads: the database, or for a read-only open of an
    /// older schema its migrated copy.
    pub(crate) fn read_path(&self) -> &Path {
        self.copy.as_ref().map_or(&self.path, |c| c.path())
    }

    /// The connection (for queries).
    pub fn conn(&self) -> &Connection {
        &self.conn
    }

    /// The connection, mutable (for hooks such as a progress handler).
    pub fn conn_mut(&mut self) -> &mut Connection {
        &mut self.conn
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Something the user should know about how the database was opened (e.g. as
    /// immutable), if anything.
    pub fn note(&self) -> Option<&str> {
        self.note.as_deref()
    }

    pub(crate) fn path_str(&self) -> String {
        self.path.display().to_string()
    }

    /// Whether the database has no tables at all (a new, empty file).
    fn is_empty(&self) -> Result<bool, StoreError> {
        let n: i64 = self
            .conn
            .query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get(0))
            .map_err(|source| StoreError::Open {
                path: self.path_str(),
                source,
            })?;
        Ok(n == 0)
    }
}

/// Opens `path` read-only; `immutable` through a `file:` URI with `immutable=1`.
pub(crate) fn open_ro(path: &Path, immutable: bool) -> Result<Connection, rusqlite::Error> {
    let flags = OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    let conn = if immutable {
        let uri = format!("{}?immutable=1", file_uri(path));
        Connection::open_with_flags(uri, flags | OpenFlags::SQLITE_OPEN_URI)?
    } else {
        Connection::open_with_flags(path, flags)?
    };
    conn.busy_timeout(BUSY_TIMEOUT)?;
    conn.pragma_update(None, "query_only", "ON")?;
    // The open is lazy: read the header now so that a failure shows here.
    conn.query_row("PRAGMA user_version", [], |r| r.get::<_, i64>(0))?;
    Ok(conn)
}

/// WAL, `synchronous=NORMAL` (outside any transaction).
fn set_write_pragmas(conn: &Connection, path: &Path) -> Result<(), rusqlite::Error> {
    let mode: String = conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
    if !mode.eq_ignore_ascii_case("wal") {
        tracing::warn!("{}: journal_mode is {mode}, not wal", path.display());
    }
    conn.pragma_update(None, "synchronous", "NORMAL")
}

/// Migrates `conn` to [`SCHEMA_VERSION`] in one immediate transaction, re-reading the
/// version inside it (another process may have migrated meanwhile). Foreign keys must
/// be off (the default of a new connection): migrations may rebuild tables.
fn migrate(conn: &mut Connection, path: &str) -> Result<(), StoreError> {
    let failed = |source| StoreError::Migrate {
        path: path.to_string(),
        source,
    };
    // Outside the transaction (a pragma that is a no-op inside one).
    conn.pragma_update(None, "foreign_keys", "OFF")
        .map_err(failed)?;
    let tx = conn
        .transaction_with_behavior(TransactionBehavior::Immediate)
        .map_err(failed)?;
    let found = schema_version(&tx).map_err(|e| match e {
        StoreError::Sqlite(source) => failed(source),
        e => e,
    })?;
    if found > *SCHEMA_VERSION {
        return Err(StoreError::TooNew {
            path: path.to_string(),
            found,
            supported: *SCHEMA_VERSION,
        });
    }
    for sql in &MIGRATIONS[found..] {
        tx.execute_batch(sql).map_err(failed)?;
    }
    if found < *SCHEMA_VERSION {
        tx.pragma_update(None, "user_version", *SCHEMA_VERSION as i64)
            .map_err(failed)?;
    }
    tx.commit().map_err(failed)
}

/// Creates the database `path` complete: built under a temporary name beside it, then
/// hard-linked into place (which fails if `path` appeared meanwhile: then another
/// process made it, and theirs is used). Returns false where the file system has no
/// hard links: then the caller creates the file in place.
fn create_new(path: &Path) -> Result<bool, StoreError> {
    let name = path.display().to_string();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let file = path
        .file_name()
        .map_or_else(|| "db".into(), |f| f.to_string_lossy().into_owned());
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let tmp = dir.join(format!(".{file}.new-{}-{nanos}", std::process::id()));
    let remove_tmp = || {
        for p in [tmp.clone(), wal_path(&tmp), shm_path(&tmp)] {
            let _ = std::fs::remove_file(p);
        }
    };
    let build = || -> Result<(), StoreError> {
        let flags = OpenFlags::SQLITE_OPEN_READ_WRITE
            | OpenFlags::SQLITE_OPEN_CREATE
            | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let created = |source| StoreError::Create {
            path: name.clone(),
            source,
        };
        let mut conn = Connection::open_with_flags(&tmp, flags).map_err(created)?;
        conn.busy_timeout(BUSY_TIMEOUT).map_err(created)?;
        // Schema in rollback-journal mode: once committed it is in the file itself,
        // whatever happens to a `-wal` at close. Then the switch to WAL (the header).
        migrate(&mut conn, &name)?;
        set_write_pragmas(&conn, path).map_err(created)?;
        conn.close().map_err(|(_, e)| created(e))?;
        if std::fs::metadata(wal_path(&tmp)).is_ok_and(|m| m.len() > 0) {
            return Err(StoreError::Create {
                path: name.clone(),
                source: rusqlite::Error::SqliteFailure(
                    rusqlite::ffi::Error::new(rusqlite::ffi::SQLITE_IOERR),
                    Some("the new database's WAL was not checkpointed at close".into()),
                ),
            });
        }
        Ok(())
    };
    if let Err(e) = build() {
        remove_tmp();
        return Err(e);
    }
    let linked = std::fs::hard_link(&tmp, path);
    remove_tmp();
    match linked {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(true),
        Err(e) => {
            tracing::debug!("{name}: no hard link ({e}); creating the database in place");
            Ok(false)
        }
    }
}

/// The error for a database that cannot be opened for writing.
fn read_only(path: &Path, e: StoreError) -> StoreError {
    StoreError::ReadOnly {
        path: path.display().to_string(),
        reason: match e {
            StoreError::Sqlite(e) => e.to_string(),
            e => e.to_string(),
        },
    }
}

/// Whether this process may write `path` and the folder it is in (`access(2)`).
fn writable(path: &Path) -> bool {
    access_w(path) && writable_dir(path)
}

/// Whether this process may create files in the folder of `path`.
fn writable_dir(path: &Path) -> bool {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => access_w(d),
        _ => access_w(Path::new(".")),
    }
}

fn access_w(path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let Ok(c) = std::ffi::CString::new(path.as_os_str().as_bytes()) else {
            return false;
        };
        // SAFETY: a valid NUL-terminated path; access only reads it.
        unsafe { libc::access(c.as_ptr(), libc::W_OK) == 0 }
    }
    #[cfg(not(unix))]
    {
        std::fs::metadata(path).is_ok_and(|m| !m.permissions().readonly())
    }
}

/// Whether `path` must be read `immutable=1`: a WAL database in a folder this process
/// cannot write (SQLite cannot create its `-shm` index there). An error if its `-wal`
/// file then holds data, which an immutable read would miss.
pub(crate) fn read_immutable(path: &Path) -> Result<bool, String> {
    if !is_wal_file(path) || writable_dir(path) {
        return Ok(false);
    }
    let wal = wal_path(path);
    if std::fs::metadata(&wal).is_ok_and(|m| m.len() > 0) {
        return Err(format!(
            "{} holds committed data that cannot be read from a folder this process \
             cannot write; open the database once where its folder is writable",
            wal.display()
        ));
    }
    Ok(true)
}

/// Whether the file's header says WAL mode (file format bytes 18 and 19 are 2).
fn is_wal_file(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 20];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok()
        && head.starts_with(b"SQLite format 3\0")
        && head[18] == 2
        && head[19] == 2
}

/// `FILE-wal`: where SQLite keeps committed transactions not yet checkpointed.
pub fn wal_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push("-wal");
    PathBuf::from(s)
}

fn shm_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push("-shm");
    PathBuf::from(s)
}

/// A `file:` URI for the existing `path` (`%`, `?` and `#` escaped), without query.
pub(crate) fn file_uri(path: &Path) -> String {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut uri = String::from("file:");
    for ch in abs.to_string_lossy().chars() {
        match ch {
            '%' => uri.push_str("%25"),
            '?' => uri.push_str("%3f"),
            '#' => uri.push_str("%23"),
            c => uri.push(c),
        }
    }
    uri
}

/// Every row of `sql` as one `|`-joined line of its values (`Debug` form): for tests
/// that compare tables between databases.
#[cfg(test)]
pub(crate) fn dump_rows(conn: &Connection, sql: &str) -> Vec<String> {
    let mut stmt = conn.prepare(sql).unwrap();
    let n = stmt.column_count();
    stmt.query_map([], |r| {
        Ok((0..n)
            .map(|i| format!("{:?}", r.get_ref(i).unwrap()))
            .collect::<Vec<_>>()
            .join("|"))
    })
    .unwrap()
    .collect::<Result<_, _>>()
    .unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rusqlite_migration::{Migrations, M};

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
    fn migration_2_gives_runs_ids_and_keeps_the_rows_by_key() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v1.sqlite");
        {
            let c = Connection::open(&path).unwrap();
            c.execute_batch(MIGRATIONS[0]).unwrap();
            c.pragma_update(None, "user_version", 1).unwrap();
            for key in ["b", "a"] {
                c.execute(
                    "INSERT INTO jobs (key, model_version, radius, v0, theta, seed, vn,
                         params_json, status, created_at)
                     VALUES (?1, 1, 3, 100, 90, 1, 100, '{}', 'done', '')",
                    [key],
                )
                .unwrap();
                c.execute(
                    "INSERT INTO runs VALUES (?1, 1, 10, 20, 1, 0.05, 2, 50, 40, 10, 1, 2, 2,
                         5, 1, 0.5, 3, 1e-4, 1e-5, 100, 1e-6, 1e-4, 'settled', 0.1, 1e5)",
                    [key],
                )
                .unwrap();
                for i in 0..2 {
                    c.execute(
                        "INSERT INTO fragments VALUES (?1, ?2, ?3, 5, 0, 0, 1, -1)",
                        rusqlite::params![key, i, 40.0 - 30.0 * f64::from(i)],
                    )
                    .unwrap();
                    c.execute(
                        "INSERT INTO series VALUES (?1, ?2, ?3, 1, 2, ?2)",
                        rusqlite::params![key, i, 1e-5 * f64::from(i)],
                    )
                    .unwrap();
                }
                c.execute(
                    "INSERT INTO breaks VALUES (?1, 0, 7, 1, 2, 1e-5, 10)",
                    [key],
                )
                .unwrap();
            }
        }
        let dump = dump_rows;
        let by_key = [
            "SELECT * FROM fragments ORDER BY key, idx",
            "SELECT * FROM series ORDER BY key, idx",
            "SELECT * FROM breaks ORDER BY key, idx",
        ];
        let before: Vec<Vec<String>> = {
            let c = Connection::open(&path).unwrap();
            by_key.iter().map(|q| dump(&c, q)).collect()
        };
        let s = Store::open(&path).unwrap();
        assert_eq!(schema_version(&s.conn).unwrap(), *SCHEMA_VERSION);
        let after: Vec<Vec<String>> = by_key.iter().map(|q| dump(&s.conn, q)).collect();
        assert_eq!(before, after, "the views show the rows as before");
        assert_eq!(
            dump(&s.conn, "SELECT run_id, key FROM runs ORDER BY run_id"),
            ["Integer(1)|Text([97])", "Integer(2)|Text([98])"]
        );
        assert_eq!(
            dump(
                &s.conn,
                "SELECT run_id, count(*) FROM fragment_rows GROUP BY run_id ORDER BY run_id"
            ),
            ["Integer(1)|Integer(2)", "Integer(2)|Integer(2)"]
        );
        // No child table repeats the key.
        for t in ["fragment_rows", "series_rows", "break_rows"] {
            let cols = dump(
                &s.conn,
                &format!("SELECT name FROM pragma_table_info('{t}')"),
            );
            assert!(
                cols.iter()
                    .any(|c| c == "Text([114, 117, 110, 95, 105, 100])"),
                "{t}: {cols:?}"
            );
            assert!(
                !cols.iter().any(|c| c == "Text([107, 101, 121])"),
                "{t}: {cols:?}"
            );
        }
        let fk: Vec<String> = dump(&s.conn, "PRAGMA foreign_key_check");
        assert!(fk.is_empty(), "{fk:?}");
    }

    #[test]
    fn every_column_of_every_table_and_view_has_a_unit() {
        let dir = tempfile::tempdir().unwrap();
        let s = Store::open(&dir.path().join("s.sqlite")).unwrap();
        let objects = dump_rows(
            &s.conn,
            "SELECT name FROM sqlite_master WHERE type IN ('table', 'view')
             AND name NOT LIKE 'sqlite_%' ORDER BY name",
        );
        assert!(objects.len() >= 14, "{objects:?}");
        let names = |sql: &str, arg: &str| -> Vec<String> {
            let mut stmt = s.conn.prepare(sql).unwrap();
            let mut v: Vec<String> = stmt
                .query_map([arg], |r| r.get::<_, String>(0))
                .unwrap()
                .map(Result::unwrap)
                .collect();
            v.sort();
            v
        };
        let tables = names(
            "SELECT name FROM sqlite_master WHERE type IN ('table', 'view')
             AND name NOT LIKE 'sqlite_%' AND ?1 = ?1",
            "",
        );
        for t in &tables {
            let have = names("SELECT name FROM pragma_table_info(?1)", t);
            let documented = names("SELECT name FROM columns WHERE tbl = ?1", t);
            assert_eq!(have, documented, "columns of {t}");
        }
        let documented_tables = names("SELECT DISTINCT tbl FROM columns WHERE ?1 = ?1", "");
        assert_eq!(
            documented_tables, tables,
            "no rows for tables that do not exist"
        );
        let blank: i64 = s
            .conn
            .query_row(
                "SELECT count(*) FROM columns WHERE unit = '' OR description = ''",
                [],
                |r| r.get(0),
            )
            .unwrap();
        assert_eq!(blank, 0);
        // The model parameters have the units that `shatter params` prints.
        for d in crate::sim::PARAM_DOCS {
            let unit: String = s
                .conn
                .query_row(
                    "SELECT unit FROM columns WHERE tbl = 'job_params' AND name = ?1",
                    [d.key],
                    |r| r.get(0),
                )
                .unwrap();
            assert_eq!(unit, d.unit, "job_params.{}", d.key);
        }
        // The observables of `runs` that `RunResult` documents in CGS carry its unit.
        let unit = |t: &str, c: &str| -> String {
            s.conn
                .query_row(
                    "SELECT unit FROM columns WHERE tbl = ?1 AND name = ?2",
                    [t, c],
                    |r| r.get(0),
                )
                .unwrap()
        };
        assert_eq!(unit("runs", "t_first_contact"), "s");
        assert_eq!(unit("runs", "plate_force_max"), "dyn");
        assert_eq!(unit("campaign_points", "specific_energy"), "erg/g");
    }

    #[test]
    fn migration_4_renames_t_contact_and_keeps_the_value() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v3.sqlite");
        {
            let c = Connection::open(&path).unwrap();
            for sql in &MIGRATIONS[..3] {
                c.execute_batch(sql).unwrap();
            }
            c.pragma_update(None, "user_version", 3).unwrap();
            c.execute(
                "INSERT INTO jobs (key, model_version, radius, v0, theta, seed, vn,
                     params_json, status, created_at)
                 VALUES ('a', 1, 3, 100, 90, 1, 100, '{}', 'done', '')",
                [],
            )
            .unwrap();
            c.execute(
                "INSERT INTO runs (key, model_version, n_polygons, n_beams, n_broken,
                     damage_ratio, n_fragments, m_total, m_max, m_2nd, moment_1, moment_2,
                     m_avg, e0, e_kinetic_final, e_broken, plate_force_max,
                     t_plate_force_max, t_contact, steps, dt, t_end, stop_reason,
                     wall_seconds, polygon_steps_per_second)
                 VALUES ('a', 1, 10, 20, 1, 0.05, 2, 50, 40, 10, 1, 2, 2, 5, 1, 0.5, 3,
                     1e-4, 1.25e-5, 100, 1e-6, 1e-4, 'settled', 0.1, 1e5)",
                [],
            )
            .unwrap();
        }
        let s = Store::open(&path).unwrap();
        let t: f64 = s
            .conn
            .query_row(
                "SELECT t_first_contact FROM run_points WHERE key = 'a'",
                [],
                |r| r.get(0),
            )
            .unwrap();
        assert_eq!(t, 1.25e-5);
        assert!(s.conn.prepare("SELECT t_contact FROM runs").is_err());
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
