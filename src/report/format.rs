//! The number and text formats of the report, one home for each: numbers for
//! reading (4 significant digits), estimates with their errors (rounded to the
//! error), numbers exactly as stored (grid coordinates, file names), and the quoting
//! of CSV fields and Markdown cells.

/// Formats a number for reading: 4 significant digits, scientific notation outside
/// [1e-3, 1e5).
/// `n` with the singular or the plural noun: "1 run", "2 runs".
pub fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

pub fn fmt_num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let mag = x.abs().log10().floor() as i32;
    if !(-3..5).contains(&mag) {
        return format!("{x:.3e}");
    }
    let decimals = (3 - mag).max(0) as usize;
    format!("{x:.decimals$}")
}

/// Formats `x ± err` with the error to two significant digits and the value to the
/// same decimal place; scientific values share one exponent: `(1.234 ± 0.056)e8`.
pub fn fmt_est(x: f64, err: Option<f64>) -> String {
    let Some(e) = err.filter(|e| e.is_finite() && *e > 0.0 && x.is_finite()) else {
        return if err == Some(0.0) {
            format!("{} ± 0", fmt_num(x))
        } else {
            fmt_num(x)
        };
    };
    let big = x.abs().max(e);
    let mag = big.log10().floor() as i32;
    let (scale, suffix) = if (-3..5).contains(&mag) {
        (0, String::new())
    } else {
        (mag, format!("e{mag}"))
    };
    let (xs, es) = (x / 10f64.powi(scale), e / 10f64.powi(scale));
    // Two significant digits of the error, at most seven of the value.
    let x_mag = if xs == 0.0 {
        0
    } else {
        xs.abs().log10().floor() as i32
    };
    let decimals = (1 - es.log10().floor() as i32).min(6 - x_mag).max(0) as usize;
    if suffix.is_empty() {
        format!("{xs:.decimals$} ± {es:.decimals$}")
    } else {
        format!("({xs:.decimals$} ± {es:.decimals$}){suffix}")
    }
}

/// A number as short as it reads exactly (`90`, `2.5`).
pub fn fmt_short(x: f64) -> String {
    format!("{x}")
}

/// Text for a Markdown table cell: `|` escaped, one line.
pub fn md_escape(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// An RFC 4180 CSV field: quoted when it holds a comma, a quote or a line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_rounded_for_reading() {
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(0.123456), "0.1235");
        assert_eq!(fmt_num(250.0), "250.0");
        assert_eq!(fmt_num(12345.0), "12345");
        assert_eq!(fmt_num(1.5e8), "1.500e8");
        assert_eq!(fmt_num(2.5e-5), "2.500e-5");
    }

    #[test]
    fn estimates_round_to_the_error() {
        assert_eq!(fmt_est(257.34, Some(12.3)), "257 ± 12");
        assert_eq!(fmt_est(1.8351, Some(0.0412)), "1.835 ± 0.041");
        assert_eq!(fmt_est(0.5123, None), "0.5123");
        assert_eq!(fmt_est(3.0, Some(0.0)), "3.000 ± 0");
        assert_eq!(fmt_est(1.234e8, Some(5.6e6)), "(1.234 ± 0.056)e8");
        // A vanishing error does not print a wall of digits.
        assert_eq!(fmt_est(-74.7351224, Some(4e-14)), "-74.73512 ± 0.00000");
    }

    #[test]
    fn fields_are_quoted_only_when_needed() {
        assert_eq!(csv_field("a"), "a");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(md_escape("a|b\nc"), "a\\|b c");
        assert_eq!(fmt_short(90.0), "90");
        assert_eq!(fmt_short(2.5), "2.5");
    }
}
