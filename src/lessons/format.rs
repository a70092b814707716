//! The one way geolab writes a number for a person (the outcome contract's formatter):
//! the GUI's metrics, timings and colour bars, the CLI's text output and the report
//! pages all call these, so that one number reads the same everywhere.
//!
//! - a count: every digit, grouped by threes (`1,048,576`), with its noun in the
//!   singular or the plural (`1 vertex`, `2,562 vertices`);
//! - a real: 4 significant digits as a plain decimal for 10⁻⁴ ≤ |x| < 10⁴ (`0.0004058`,
//!   `0.1623`, `5.036`), the whole number grouped from 10⁴ on (`403,641`), `e` notation
//!   only outside 10⁻⁴ ≤ |x| < 10¹⁵ (`2.500e-7`);
//! - a duration: seconds with the SI prefix that puts 1 to 999 before it (`23.00 ms`,
//!   `3.700 µs`, `6.800 s`).

/// A whole number with a comma every three digits (`-1,234,567`); non-finite values
/// as `—`.
pub fn count(v: f64) -> String {
    if !v.is_finite() {
        return "—".to_owned();
    }
    let digits = format!("{:.0}", v.abs());
    let mut out = String::with_capacity(digits.len() + digits.len() / 3 + 1);
    if v < 0.0 && digits != "0" {
        out.push('-');
    }
    for (k, c) in digits.chars().enumerate() {
        if k > 0 && (digits.len() - k).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// A count with its noun, grouped and singular for 1 (`1 vertex`, `2,562 vertices`,
/// `14,400 queries`, `3 rows`).
pub fn count_of(n: usize, noun: &str) -> String {
    if n == 1 {
        return format!("1 {noun}");
    }
    let plural = if let Some(stem) = noun.strip_suffix("ex") {
        // vertex → vertices, index → indices
        format!("{stem}ices")
    } else if let Some(stem) = noun
        .strip_suffix('y')
        .filter(|stem| !stem.ends_with(['a', 'e', 'o', 'u']))
    {
        // query → queries (a consonant before the y; day → days)
        format!("{stem}ies")
    } else if noun.ends_with(['s', 'x']) || noun.ends_with("ch") || noun.ends_with("sh") {
        format!("{noun}es")
    } else {
        format!("{noun}s")
    };
    format!("{} {plural}", count(n as f64))
}

/// A real number at a glance: 4 significant digits as a plain decimal for
/// 10⁻⁴ ≤ |x| < 10⁴ (trailing zeros kept: they say the precision); from 10⁴ on, the
/// whole number grouped by threes (`403,641`, `1,048,576`: the digits past the fourth
/// are there, and a reader counts groups faster than exponents); `e` notation only
/// outside 10⁻⁴ ≤ |x| < 10¹⁵; 0 as `0`; a non-finite value as `—`.
pub fn number(v: f64) -> String {
    if !v.is_finite() {
        return "—".to_owned();
    }
    if v == 0.0 {
        return "0".to_owned();
    }
    let magnitude = v.abs();
    if (9_999.5..1e15).contains(&magnitude) {
        return count(v.round());
    }
    if (1e-4..1e4).contains(&magnitude) {
        let exponent = magnitude.log10().floor() as i32;
        let decimals = (3 - exponent).max(0) as usize;
        let text = format!("{v:.decimals$}");
        // Rounding may carry into one more digit (9.9996 → 10.000, 0.99996 → 1.0000):
        // then one decimal fewer keeps 4 significant digits.
        let carried = text
            .parse::<f64>()
            .is_ok_and(|r| r.abs() >= 10f64.powi(exponent + 1));
        if decimals > 0 && carried {
            return format!("{v:.prec$}", prec = decimals - 1);
        }
        text
    } else {
        format!("{v:.3e}")
    }
}

/// Seconds with an SI prefix and 4 significant digits (`6.800 s`, `23.00 ms`,
/// `3.700 µs`, `12.00 ns`); 0 as `0 s`; a non-finite value as `—`.
pub fn seconds(secs: f64) -> String {
    if !secs.is_finite() {
        return "—".to_owned();
    }
    if secs == 0.0 {
        return "0 s".to_owned();
    }
    let magnitude = secs.abs();
    // The prefix is chosen on the value as rounded to 4 digits, so that 0.99996 s is
    // `1.000 s`, not `1000 ms`.
    let rounded = |scale: f64| {
        let x = magnitude * scale;
        let exponent = x.log10().floor();
        (x / 10f64.powf(exponent - 3.0)).round() * 10f64.powf(exponent - 3.0)
    };
    for (scale, prefix) in [(1.0, ""), (1e3, "m"), (1e6, "µ"), (1e9, "n")] {
        if rounded(scale) >= 1.0 || prefix == "n" {
            return format!("{} {prefix}s", number(secs * scale));
        }
    }
    unreachable!("the loop returns at its last prefix")
}

/// A wall-clock duration as a person says it, to the second: `0 s`, `12 s`, `1 min 05
/// s`, `2 h 03 min` (a run's time so far, an estimate); a non-finite value as `—`.
pub fn seconds_rounded(secs: f64) -> String {
    if !secs.is_finite() {
        return "—".to_owned();
    }
    let whole = secs.max(0.0).round() as u64;
    match whole {
        s if s < 60 => format!("{s} s"),
        s if s < 3600 => format!("{} min {:02} s", s / 60, s % 60),
        s => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

/// A value with its unit: durations (`s`) through [`seconds`], everything else as
/// [`number`] and the unit after a space (none when the unit is empty).
pub fn quantity(v: f64, unit: &str) -> String {
    match unit {
        "s" => seconds(v),
        "" => number(v),
        _ => format!("{} {unit}", number(v)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_to_the_second() {
        assert_eq!(seconds_rounded(0.2), "0 s");
        assert_eq!(seconds_rounded(12.4), "12 s");
        assert_eq!(seconds_rounded(65.0), "1 min 05 s");
        assert_eq!(seconds_rounded(7385.0), "2 h 03 min");
        assert_eq!(seconds_rounded(f64::NAN), "—");
    }

    #[test]
    fn counts_take_their_noun_in_the_right_number() {
        assert_eq!(count_of(1, "vertex"), "1 vertex");
        assert_eq!(count_of(2562, "vertex"), "2,562 vertices");
        assert_eq!(count_of(14_400, "query"), "14,400 queries");
        assert_eq!(count_of(0, "face"), "0 faces");
        assert_eq!(count_of(2, "day"), "2 days");
        assert_eq!(count_of(3, "box"), "3 boxes");
        assert_eq!(count_of(1_048_576, "row"), "1,048,576 rows");
    }

    #[test]
    fn counts_group_by_threes() {
        assert_eq!(count(14400.0), "14,400");
        assert_eq!(count(52.0), "52");
        assert_eq!(count(1234567.0), "1,234,567");
        assert_eq!(count(-1234.0), "-1,234");
        assert_eq!(count(0.0), "0");
        assert_eq!(count(f64::NAN), "—");
    }

    #[test]
    fn reals_read_at_a_glance() {
        assert_eq!(number(5.035883), "5.036");
        assert_eq!(number(0.16232), "0.1623");
        assert_eq!(number(-55.91), "-55.91");
        assert_eq!(number(1.0), "1.000");
        assert_eq!(number(0.0015), "0.001500");
        assert_eq!(number(9.99996), "10.00");
        assert_eq!(number(0.99996), "1.000");
        assert_eq!(number(-0.0099996), "-0.01000");
        assert_eq!(number(123456.7), "123,457");
        assert_eq!(number(403_641.2), "403,641");
        assert_eq!(number(1.5e6), "1,500,000");
        assert_eq!(number(9999.6), "10,000");
        assert_eq!(number(9999.4), "9999");
        assert_eq!(number(-68_203.17), "-68,203");
        assert_eq!(number(2.5e15), "2.500e15");
        assert_eq!(number(2.5e-7), "2.500e-7");
        assert_eq!(number(0.0), "0");
        assert_eq!(number(f64::INFINITY), "—");
    }

    #[test]
    fn durations_take_the_prefix_that_fits() {
        assert_eq!(seconds(6.8), "6.800 s");
        assert_eq!(seconds(0.023), "23.00 ms");
        assert_eq!(seconds(3.7e-6), "3.700 µs");
        assert_eq!(seconds(1.2e-8), "12.00 ns");
        assert_eq!(seconds(0.99996), "1.000 s");
        assert_eq!(seconds(0.0009999), "999.9 µs");
        assert_eq!(seconds(1234.6), "1235 s");
        assert_eq!(seconds(0.0), "0 s");
        assert_eq!(quantity(0.5, "s"), "500.0 ms");
        assert_eq!(quantity(4.058e-4, "units"), "0.0004058 units");
        assert_eq!(quantity(4.058e-5, "units"), "4.058e-5 units");
        assert_eq!(quantity(0.25, ""), "0.2500");
    }
}
