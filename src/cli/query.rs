//! `shatter query "SQL"`: runs one statement on a read-only connection
//! (`SQLITE_OPEN_READ_ONLY` and `query_only`) and prints the rows as an aligned
//! table, CSV or JSON, as they come. Only statements that read are run: one that
//! would write (`VACUUM INTO`, ...) is refused when prepared, and an authorizer denies
//! `ATTACH` and `DETACH`, so that SQLite never opens or creates another file. A
//! progress handler stops the query at `--timeout` or at SIGINT/SIGTERM; `--max-rows`
//! bounds the output. Also the table printer of `plan` and `status`.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use rusqlite::hooks::{AuthAction, AuthContext, Authorization};
use rusqlite::types::ValueRef;

use super::ExitError;
use shatter::report::csv_field;

/// Output formats of `query`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned columns for reading.
    Table,
    /// RFC 4180 CSV with a header row, full precision.
    Csv,
    /// A JSON array of objects, full precision.
    Json,
}

/// Arguments of `shatter query`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// One SQL statement (tables: campaigns, campaign_jobs, jobs, runs, fragments,
    /// series, breaks; views: run_points, campaign_points).
    pub sql: String,
    /// The database.
    #[arg(long, default_value = "shatter.sqlite")]
    pub db: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Stop the query after this many seconds (0: no limit).
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub timeout: f64,
    /// Print at most this many rows (then say that there were more).
    #[arg(long, value_name = "N")]
    pub max_rows: Option<u64>,
}

/// Rows a table buffers to size its columns; later rows reuse those widths.
const TABLE_BLOCK: usize = 1000;

/// One value of a result row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// SQL NULL.
    Null,
    /// An integer.
    Int(i64),
    /// A float.
    Real(f64),
    /// Text.
    Text(String),
    /// A blob (shown as its length).
    Blob(usize),
}

impl Cell {
    fn from_ref(v: ValueRef<'_>) -> Cell {
        match v {
            ValueRef::Null => Cell::Null,
            ValueRef::Integer(i) => Cell::Int(i),
            ValueRef::Real(x) => Cell::Real(x),
            ValueRef::Text(t) => Cell::Text(String::from_utf8_lossy(t).into_owned()),
            ValueRef::Blob(b) => Cell::Blob(b.len()),
        }
    }

    /// For tables: floats with 6 significant digits.
    fn short(&self) -> String {
        match self {
            Cell::Null => "NULL".into(),
            Cell::Int(i) => i.to_string(),
            Cell::Real(x) => short_float(*x),
            Cell::Text(s) => s.clone(),
            Cell::Blob(n) => format!("<{n} bytes>"),
        }
    }

    /// For CSV: full precision (shortest round-trip form).
    fn full(&self) -> String {
        match self {
            Cell::Null => String::new(),
            Cell::Real(x) => x.to_string(),
            other => other.short(),
        }
    }

    fn json(&self) -> serde_json::Value {
        match self {
            Cell::Null => serde_json::Value::Null,
            Cell::Int(i) => (*i).into(),
            Cell::Real(x) => {
                serde_json::Number::from_f64(*x).map_or(serde_json::Value::Null, Into::into)
            }
            Cell::Text(s) => s.clone().into(),
            Cell::Blob(n) => format!("<{n} bytes>").into(),
        }
    }
}

fn short_float(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return x.to_string();
    }
    let a = x.abs();
    if (1e-4..1e7).contains(&a) {
        let digits = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.5e}")
    }
}

/// Runs `stmt` with `params` and collects every row.
pub(crate) fn collect_rows<P: rusqlite::Params>(
    stmt: &mut rusqlite::Statement<'_>,
    params: P,
) -> rusqlite::Result<Vec<Vec<Cell>>> {
    let n = stmt.column_count();
    let mut rows = stmt.query(params)?;
    let mut out = Vec::new();
    while let Some(row) = rows.next()? {
        out.push(
            (0..n)
                .map(|i| row.get_ref(i).map(Cell::from_ref))
                .collect::<Result<_, _>>()?,
        );
    }
    Ok(out)
}

/// Column widths and alignment of an aligned table, from its header and first rows.
struct Layout {
    width: Vec<usize>,
    right: Vec<bool>,
}

impl Layout {
    fn new(header: &[String], rows: &[Vec<Cell>]) -> Layout {
        let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
        for r in rows {
            for (w, c) in width.iter_mut().zip(r) {
                *w = (*w).max(c.short().chars().count());
            }
        }
        let right: Vec<bool> = (0..header.len())
            .map(|i| {
                rows.iter()
                    .all(|r| matches!(r[i], Cell::Int(_) | Cell::Real(_) | Cell::Null))
                    && !rows.is_empty()
            })
            .collect();
        Layout { width, right }
    }

    fn line(&self, cells: &[String]) -> String {
        let parts: Vec<String> = cells
            .iter()
            .enumerate()
            .map(|(i, c)| {
                if self.right[i] {
                    format!("{c:>w$}", w = self.width[i])
                } else {
                    format!("{c:<w$}", w = self.width[i])
                }
            })
            .collect();
        parts.join("  ").trim_end().to_string()
    }

    fn head(&self, out: &mut impl Write, header: &[String]) -> std::io::Result<()> {
        writeln!(out, "{}", self.line(header))?;
        let rule: Vec<String> = self.width.iter().map(|&w| "-".repeat(w)).collect();
        writeln!(out, "{}", rule.join("  "))
    }

    fn row(&self, out: &mut impl Write, row: &[Cell]) -> std::io::Result<()> {
        let text: Vec<String> = row.iter().map(Cell::short).collect();
        writeln!(out, "{}", self.line(&text))
    }
}

/// Prints `rows` under `header` as aligned columns (numbers right-aligned).
pub(crate) fn print_table(
    out: &mut impl Write,
    header: &[String],
    rows: &[Vec<Cell>],
) -> std::io::Result<()> {
    let layout = Layout::new(header, rows);
    layout.head(out, header)?;
    for r in rows {
        layout.row(out, r)?;
    }
    Ok(())
}

/// Writes rows in one format as they come.
struct Sink<W: Write> {
    out: W,
    format: Format,
    header: Vec<String>,
    /// Table: the first rows, until the layout is fixed.
    pending: Vec<Vec<Cell>>,
    layout: Option<Layout>,
    rows: u64,
}

impl<W: Write> Sink<W> {
    fn new(out: W, format: Format, header: Vec<String>) -> std::io::Result<Sink<W>> {
        let mut sink = Sink {
            out,
            format,
            header,
            pending: Vec::new(),
            layout: None,
            rows: 0,
        };
        match format {
            Format::Csv => {
                let h: Vec<String> = sink.header.iter().map(|h| csv_field(h)).collect();
                writeln!(sink.out, "{}", h.join(","))?;
            }
            Format::Json => write!(sink.out, "[")?,
            Format::Table => {}
        }
        Ok(sink)
    }

    fn row(&mut self, row: Vec<Cell>) -> std::io::Result<()> {
        match self.format {
            Format::Table => {
                if let Some(layout) = &self.layout {
                    layout.row(&mut self.out, &row)?;
                } else {
                    self.pending.push(row);
                    if self.pending.len() >= TABLE_BLOCK {
                        self.fix_layout()?;
                    }
                }
            }
            Format::Csv => {
                let f: Vec<String> = row.iter().map(|c| csv_field(&c.full())).collect();
                writeln!(self.out, "{}", f.join(","))?;
            }
            Format::Json => {
                // Objects keep the column order.
                let fields: Vec<String> = self
                    .header
                    .iter()
                    .zip(&row)
                    .map(|(h, c)| format!("{}:{}", serde_json::Value::from(h.as_str()), c.json()))
                    .collect();
                let sep = if self.rows == 0 { "" } else { ",\n " };
                write!(self.out, "{sep}{{{}}}", fields.join(","))?;
            }
        }
        self.rows += 1;
        // Rows show up as they come, also through a pipe.
        if self.layout.is_some() || self.format != Format::Table {
            self.out.flush()?;
        }
        Ok(())
    }

    fn fix_layout(&mut self) -> std::io::Result<()> {
        let layout = Layout::new(&self.header, &self.pending);
        layout.head(&mut self.out, &self.header)?;
        for r in self.pending.drain(..) {
            layout.row(&mut self.out, &r)?;
        }
        self.layout = Some(layout);
        self.out.flush()
    }

    /// Prints what is buffered; with `complete`, also the end (row count, `]`).
    fn finish(&mut self, complete: bool) -> std::io::Result<()> {
        if self.format == Format::Table && self.layout.is_none() {
            self.fix_layout()?;
        }
        if complete {
            match self.format {
                Format::Table => writeln!(
                    self.out,
                    "({} row{})",
                    self.rows,
                    if self.rows == 1 { "" } else { "s" }
                )?,
                Format::Json => writeln!(self.out, "]")?,
                Format::Csv => {}
            }
        }
        self.out.flush()
    }
}

/// Why a query stopped early.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    Timeout,
    Signal,
}

/// Runs `shatter query`.
/// The refusal of a statement that would change the database.
fn write_refused(db: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "{db}: query: this statement would write, and `query` is read-only by design: it runs only statements that read (SELECT, WITH, EXPLAIN, PRAGMAs such as table_info); to change the database use the sqlite3 shell: sqlite3 {db}"
    )
}

/// Whether SQLite refused `e` because the read-only connection would have written
/// (`attempt to write a readonly database`, or the I/O error a journal-mode change
/// on a read-only connection gives).
fn is_write_attempt(e: &anyhow::Error) -> bool {
    use rusqlite::ErrorCode;
    e.chain().any(|c| {
        matches!(
            c.downcast_ref::<rusqlite::Error>(),
            Some(rusqlite::Error::SqliteFailure(f, _))
                if f.code == ErrorCode::ReadOnly || f.code == ErrorCode::SystemIoFailure
        )
    })
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let db = args.db.display().to_string();
    if !(args.timeout >= 0.0 && args.timeout.is_finite()) {
        anyhow::bail!(
            "--timeout {}: must be a number of seconds >= 0",
            args.timeout
        );
    }
    let mut store = super::open_read_only(&args.db)?;
    let signal = shatter::runner::signals::install().context("installing the signal handlers")?;
    let why: Arc<std::sync::Mutex<Option<Stop>>> = Arc::default();
    let conn = store.conn_mut();
    conn.authorizer(Some(|ctx: AuthContext<'_>| match ctx.action {
        AuthAction::Attach { .. } | AuthAction::Detach { .. } => Authorization::Deny,
        _ => Authorization::Allow,
    }))?;
    let deadline =
        (args.timeout > 0.0).then(|| Instant::now() + Duration::from_secs_f64(args.timeout));
    {
        let (signal, why) = (Arc::clone(&signal), Arc::clone(&why));
        conn.progress_handler(
            10_000,
            Some(move || {
                let stop = if signal.load(Ordering::Relaxed) {
                    Some(Stop::Signal)
                } else if deadline.is_some_and(|d| Instant::now() >= d) {
                    Some(Stop::Timeout)
                } else {
                    None
                };
                if stop.is_some() {
                    *why.lock().unwrap_or_else(|e| e.into_inner()) = stop;
                }
                stop.is_some()
            }),
        )?;
    }
    let conn = store.conn();
    let mut stmt = conn.prepare(&args.sql).map_err(|e| {
        if e.to_string().contains("not authorized") {
            anyhow::anyhow!(
                "{db}: query: ATTACH and DETACH are not allowed: a query reads only {db}"
            )
        } else {
            anyhow::Error::new(e).context(format!("{db}: invalid query"))
        }
    })?;
    if !stmt.readonly() {
        return Err(write_refused(&db));
    }
    let header: Vec<String> = stmt.column_names().map(|s| s.to_string()).collect();
    let n = header.len();
    let mut sink = Sink::new(std::io::stdout().lock(), args.format, header)?;
    let max = args.max_rows.unwrap_or(u64::MAX);
    let mut more = false;
    let result = (|| -> anyhow::Result<()> {
        let mut rows = stmt.query([])?;
        while let Some(row) = rows.next()? {
            if sink.rows >= max {
                more = true;
                break;
            }
            let cells = (0..n)
                .map(|i| row.get_ref(i).map(Cell::from_ref))
                .collect::<Result<_, _>>()?;
            sink.row(cells)?;
            if signal.load(Ordering::Relaxed) {
                *why.lock().unwrap_or_else(|e| e.into_inner()) = Some(Stop::Signal);
                anyhow::bail!("interrupted");
            }
        }
        Ok(())
    })();
    if let Err(e) = result {
        if is_broken_pipe(&e) {
            return Ok(()); // the reader went away (`| head`): nothing more to say
        }
        let _ = sink.finish(false);
        if is_write_attempt(&e) {
            return Err(write_refused(&db));
        }
        let printed = sink.rows;
        let stop = *why.lock().unwrap_or_else(|e| e.into_inner());
        return Err(match stop {
            Some(Stop::Timeout) => anyhow::anyhow!(
                "{db}: query stopped after {} s (--timeout); {printed} row(s) printed",
                args.timeout
            ),
            Some(Stop::Signal) => ExitError {
                code: super::EXIT_INTERRUPTED,
                message: format!("{db}: query interrupted; {printed} row(s) printed"),
            }
            .into(),
            None => e.context(format!("{db}: query failed")),
        });
    }
    match sink.finish(true) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return Ok(()),
        r => r?,
    }
    if more {
        eprintln!("note: stopped at --max-rows {max}; the query has more rows");
    }
    Ok(())
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_floats() {
        let table: &[(f64, &str)] = &[
            (0.0, "0"),
            (1.0, "1"),
            (123.456789, "123.457"),
            (0.30000000000000004, "0.3"),
            (1234567.0, "1234567"),
            (1e-9, "1.00000e-9"),
            (-2.5, "-2.5"),
        ];
        for &(x, want) in table {
            assert_eq!(short_float(x), want, "{x}");
        }
    }

    #[test]
    fn csv_quoting() {
        assert_eq!(csv_field("a"), "a");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
    }

    #[test]
    fn table_alignment() {
        let mut out = Vec::new();
        let header = vec!["name".to_string(), "n".to_string()];
        let rows = vec![
            vec![Cell::Text("a".into()), Cell::Int(10)],
            vec![Cell::Text("bcd".into()), Cell::Int(2)],
        ];
        print_table(&mut out, &header, &rows).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "name   n\n----  --\na     10\nbcd    2\n"
        );
    }
}
