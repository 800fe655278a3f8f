//! `shatter params`: every model parameter key with its unit, default, allowed range
//! and one line of description; `--format json` for programs.

use shatter::sim::{Params, PARAM_DOCS};

/// Arguments of `shatter params`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// How `params` prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned columns for reading.
    Table,
    /// One JSON array of objects {key, unit, default, range, doc}.
    Json,
}

/// Runs `shatter params`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let defaults = Params::default().to_json();
    let default_of = |key: &str| {
        defaults.get(key).map_or(String::new(), |v| match v {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        })
    };
    match args.format {
        Format::Json => {
            let rows: Vec<serde_json::Value> = PARAM_DOCS
                .iter()
                .map(|d| {
                    serde_json::json!({
                        "key": d.key,
                        "unit": d.unit,
                        "default": defaults.get(d.key),
                        "range": d.range,
                        "doc": d.doc,
                    })
                })
                .collect();
            println!("{}", serde_json::Value::Array(rows));
        }
        Format::Table => {
            let header = ["key", "unit", "default", "range", "description"];
            let rows: Vec<[String; 5]> = PARAM_DOCS
                .iter()
                .map(|d| {
                    [
                        d.key.to_string(),
                        d.unit.to_string(),
                        default_of(d.key),
                        d.range.to_string(),
                        d.doc.to_string(),
                    ]
                })
                .collect();
            let mut width = header.map(str::len);
            for r in &rows {
                for (w, c) in width.iter_mut().zip(r.iter()).take(4) {
                    *w = (*w).max(c.len());
                }
            }
            let line = |cells: [&str; 5]| {
                let mut s = String::new();
                for (i, c) in cells.iter().enumerate() {
                    if i < 4 {
                        s.push_str(&format!("{c:<w$}  ", w = width[i]));
                    } else {
                        s.push_str(c);
                    }
                }
                println!("{}", s.trim_end());
            };
            line(header);
            for r in &rows {
                line([&r[0], &r[1], &r[2], &r[3], &r[4]]);
            }
            println!(
                "\nSet them with `simulate --set KEY=VALUE`, in a spec's [model] table, or sweep them in [sweep]. Units are CGS; angles in degrees."
            );
        }
    }
    Ok(())
}
