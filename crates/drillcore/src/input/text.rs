//! How configuration values and ranges are written in error messages: numbers as Python
//! prints them (`repr` and `%g`), so a message reads the same from Rust and from Python.

/// A float as Python's `repr` writes it: `100.0`, `0.1`, `1e-09`, `1e+16`, `inf`, `nan`.
pub fn repr(v: f64) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf" } else { "-inf" }.into();
    }
    // Rust's `{:?}` is the shortest round-trip form with Python's switch to exponents
    // (exponent < -4 or >= 16); only the exponent's spelling differs.
    let s = format!("{v:?}");
    match s.split_once('e') {
        None => s,
        Some((mantissa, exp)) => {
            let (sign, digits) = match exp.strip_prefix('-') {
                Some(d) => ('-', d),
                None => ('+', exp),
            };
            let mantissa = mantissa.strip_suffix(".0").unwrap_or(mantissa);
            format!("{mantissa}e{sign}{digits:0>2}")
        }
    }
}

/// A float as Python's `%.{precision}g` writes it (`g(1000.0, 6)` is `1000`, `g(1e-9, 6)` is
/// `1e-09`).
pub fn g_prec(v: f64, precision: usize) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf" } else { "-inf" }.into();
    }
    if v == 0.0 {
        return if v.is_sign_negative() { "-0" } else { "0" }.into();
    }
    let p = precision.max(1);
    let sci = format!("{:.*e}", p - 1, v);
    let (mantissa, exp) = sci.split_once('e').expect("exponent form");
    let exp: i32 = exp.parse().expect("integer exponent");
    if exp < -4 || exp >= p as i32 {
        let mantissa = strip_zeros(mantissa);
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{mantissa}e{sign}{:02}", exp.abs())
    } else {
        let decimals = (p as i32 - 1 - exp).max(0) as usize;
        strip_zeros(&format!("{v:.decimals$}")).to_string()
    }
}

/// `%g`: six significant digits.
pub fn g(v: f64) -> String {
    g_prec(v, 6)
}

/// A time in a message (`t = 0 s`, `t = 1.8142161708596003 s`, `t = 1e-300 s`): [`repr`]
/// without the `.0` of a whole number, so it reads as Rust's `{}` for the times a run meets
/// and never as the ~300 digits `{}` writes for a tiny one.
pub fn time(v: f64) -> String {
    let s = repr(v);
    match s.strip_suffix(".0") {
        Some(whole) => whole.to_string(),
        None => s,
    }
}

fn strip_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// A string quoted as Python's `repr` quotes it (single quotes), cut to `max` characters so
/// a huge value is never echoed whole.
pub fn quote(s: &str, max: usize) -> String {
    let cut: String = s.chars().take(max).collect();
    let more = if s.chars().count() > max { "..." } else { "" };
    format!("'{}{more}'", cut.replace('\\', "\\\\").replace('\'', "\\'"))
}

/// A list of names as a Python tuple: `('impact', 'compliant')`.
pub fn tuple(names: &[&str]) -> String {
    let inner: Vec<String> = names.iter().map(|n| quote(n, usize::MAX)).collect();
    if inner.len() == 1 {
        format!("({},)", inner[0])
    } else {
        format!("({})", inner.join(", "))
    }
}

/// The closest of `candidates` to `word` (case-insensitive), if it is close enough to be a
/// likely typo (normalised Levenshtein similarity ≥ 0.6, as difflib's default cut-off).
pub fn closest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let w = word.to_lowercase();
    candidates
        .iter()
        .map(|c| (strsim::normalized_levenshtein(&w, &c.to_lowercase()), *c))
        .filter(|(score, _)| *score >= 0.6)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repr_is_pythons() {
        for (v, want) in [
            (100.0, "100.0"),
            (0.1, "0.1"),
            (-0.1, "-0.1"),
            (2500.0, "2500.0"),
            (1e-9, "1e-09"),
            (1e16, "1e+16"),
            (1.5e300, "1.5e+300"),
            (25000000.0, "25000000.0"),
            (f64::NAN, "nan"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(repr(v), want, "{v}");
        }
    }

    #[test]
    fn times_are_short_and_read_as_rust_writes_them() {
        for v in [0.0, 0.25, 1.8142161708596003, 30.0, 12.5] {
            assert_eq!(time(v), format!("{v}"));
        }
        assert_eq!(time(1e-300), "1e-300");
        assert_eq!(time(-5e-324), "-5e-324");
    }

    #[test]
    fn g_is_pythons() {
        for (v, want) in [
            (1000.0, "1000"),
            (0.2286, "0.2286"),
            (0.1143, "0.1143"),
            (1e-9, "1e-09"),
            (1e6, "1e+06"),
            (-1.0, "-1"),
            (0.5, "0.5"),
            (210e9, "2.1e+11"),
            (123456.0, "123456"),
            (1234567.0, "1.23457e+06"),
            (0.0001, "0.0001"),
        ] {
            assert_eq!(g(v), want, "{v}");
        }
        assert_eq!(g_prec(11.519173, 4), "11.52");
    }

    #[test]
    fn closest_finds_typos_only() {
        assert_eq!(closest("f0", &["f_0", "k_c"]), Some("f_0"));
        assert_eq!(closest("LQR", &["open_loop", "lqr"]), Some("lqr"));
        assert_eq!(closest("zzzz", &["open_loop", "lqr"]), None);
        assert_eq!(quote("ab'c", 2), "'ab...'");
    }
}
