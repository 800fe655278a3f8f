//! `shatter query "SQL"`: runs one statement on a read-only connection
//! (`SQLITE_OPEN_READ_ONLY` and `query_only`) and prints the rows as an aligned
//! table, CSV or JSON. Also the table printer of `plan` and `status`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use rusqlite::types::ValueRef;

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
}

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

/// Prints `rows` under `header` as aligned columns (numbers right-aligned).
pub(crate) fn print_table(
    out: &mut impl Write,
    header: &[String],
    rows: &[Vec<Cell>],
) -> std::io::Result<()> {
    let text: Vec<Vec<String>> = rows
        .iter()
        .map(|r| r.iter().map(Cell::short).collect())
        .collect();
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for r in &text {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let right: Vec<bool> = (0..header.len())
        .map(|i| {
            rows.iter()
                .all(|r| matches!(r[i], Cell::Int(_) | Cell::Real(_) | Cell::Null))
                && !rows.is_empty()
        })
        .collect();
    let line = |cells: &[String]| -> String {
        let parts: Vec<String> = cells
            .iter()
            .enumerate()
            .map(|(i, c)| {
                if right[i] {
                    format!("{c:>w$}", w = width[i])
                } else {
                    format!("{c:<w$}", w = width[i])
                }
            })
            .collect();
        parts.join("  ").trim_end().to_string()
    };
    writeln!(out, "{}", line(header))?;
    let rule: Vec<String> = width.iter().map(|&w| "-".repeat(w)).collect();
    writeln!(out, "{}", rule.join("  "))?;
    for r in &text {
        writeln!(out, "{}", line(r))?;
    }
    Ok(())
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Runs `shatter query`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let db = args.db.display().to_string();
    let store = super::open_read_only(&args.db)?;
    let mut stmt = store
        .conn()
        .prepare(&args.sql)
        .with_context(|| format!("{db}: invalid query"))?;
    let header: Vec<String> = stmt.column_names().map(|s| s.to_string()).collect();
    let rows = collect_rows(&mut stmt, []).with_context(|| format!("{db}: query failed"))?;
    let mut out = std::io::stdout().lock();
    match args.format {
        Format::Table => {
            print_table(&mut out, &header, &rows)?;
            writeln!(
                out,
                "({} row{})",
                rows.len(),
                if rows.len() == 1 { "" } else { "s" }
            )?;
        }
        Format::Csv => {
            let h: Vec<String> = header.iter().map(|h| csv_field(h)).collect();
            writeln!(out, "{}", h.join(","))?;
            for r in &rows {
                let f: Vec<String> = r.iter().map(|c| csv_field(&c.full())).collect();
                writeln!(out, "{}", f.join(","))?;
            }
        }
        Format::Json => {
            // Objects keep the column order.
            let objects: Vec<String> = rows
                .iter()
                .map(|r| {
                    let fields: Vec<String> = header
                        .iter()
                        .zip(r)
                        .map(|(h, c)| {
                            format!("{}:{}", serde_json::Value::from(h.as_str()), c.json())
                        })
                        .collect();
                    format!("{{{}}}", fields.join(","))
                })
                .collect();
            writeln!(out, "[{}]", objects.join(",\n "))?;
        }
    }
    Ok(())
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
