//! Number and duration formats of the report, in one place.

/// A metric in a table: 3 significant-ish digits, `–` when undefined.
pub fn number(v: f64) -> String {
    if !v.is_finite() {
        "–".into()
    } else if v.abs() >= 1000.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

/// A step count in whole steps (a mean of step counts is rounded); "–" when not finite.
pub fn steps(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.0}")
    } else {
        "–".into()
    }
}

/// A value of `metric`: whole steps for the times to threshold, else [`number`].
pub fn metric_value(metric: &str, v: f64) -> String {
    if metric.contains("time_to_threshold") {
        steps(v)
    } else {
        number(v)
    }
}

/// Labels counted, in name order: `[("baseline", 2), ("pre", 1)]`.
pub fn counts<'a>(labels: impl IntoIterator<Item = &'a str>) -> Vec<(String, usize)> {
    let mut m: std::collections::BTreeMap<&str, usize> = Default::default();
    for l in labels {
        *m.entry(l).or_default() += 1;
    }
    m.into_iter().map(|(l, n)| (l.to_string(), n)).collect()
}

/// Counted labels as a cell: `0`, `3 (stuck before the change)` with one label, or
/// `3 (2 pre, 1 baseline)` with several.
pub fn tally(counts: &[(String, usize)]) -> String {
    let total: usize = counts.iter().map(|c| c.1).sum();
    match counts {
        [] => "0".into(),
        [(why, _)] => format!("{total} ({why})"),
        _ => {
            let each: Vec<String> = counts.iter().map(|(w, k)| format!("{k} {w}")).collect();
            format!("{total} ({})", each.join(", "))
        }
    }
}

/// An axis tick: `1.5k`, `2M`, `0.25`.
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if a >= 1e6 {
        format!("{}M", trim(v / 1e6))
    } else if a >= 1e3 {
        format!("{}k", trim(v / 1e3))
    } else {
        trim(v)
    }
}

/// Two decimals without trailing zeros.
fn trim(v: f64) -> String {
    let s = format!("{v:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// `3h 05m`, `12m 30s`, `45s`.
pub fn duration(s: f64) -> String {
    let s = s.round() as u64;
    match s {
        0..=59 => format!("{s}s"),
        60..=3599 => format!("{}m {:02}s", s / 60, s % 60),
        _ => format!("{}h {:02}m", s / 3600, (s % 3600) / 60),
    }
}

/// A Markdown table with a header row.
pub(crate) fn markdown_table(header: &[String], rows: &[Vec<String>]) -> String {
    let mut m = format!("| {} |\n|{}|\n", header.join(" | "), vec!["---"; header.len()].join("|"));
    for r in rows {
        m.push_str(&format!("| {} |\n", r.join(" | ")));
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        assert_eq!(
            (number(1234.5), number(12.34), number(0.1234)),
            ("1234".into(), "12.3".into(), "0.123".into())
        );
        assert_eq!(
            (tick(1500.0), tick(2e6), tick(0.25)),
            ("1.5k".into(), "2M".into(), "0.25".into())
        );
        assert_eq!(
            (duration(45.0), duration(750.0), duration(11100.0)),
            ("45s".into(), "12m 30s".into(), "3h 05m".into())
        );
    }
}
