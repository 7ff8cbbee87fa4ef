//! Number formats of the report (one place, so that tables agree).

/// `1.23e-4`; `—` for a non-finite value.
pub fn sci(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if x.is_finite() {
        format!("{x:.2e}")
    } else {
        "—".to_string()
    }
}

/// A signed percentage, `+3.2 %`.
pub fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:+.1} %", 100.0 * x)
    } else {
        "—".to_string()
    }
}

/// A duration in seconds with three significant figures or more.
pub fn secs(x: f64) -> String {
    if !x.is_finite() {
        "—".to_string()
    } else if x >= 100.0 {
        format!("{x:.0}")
    } else if x >= 1.0 {
        format!("{x:.2}")
    } else if x >= 0.01 {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        assert_eq!(sci(0.000123), "1.23e-4");
        assert_eq!(sci(f64::NAN), "—");
        assert_eq!(pct(-0.0321), "-3.2 %");
        assert_eq!(secs(0.0412), "0.041");
        assert_eq!(secs(8.2), "8.20");
        assert_eq!(secs(0.001), "1.00e-3");
    }
}
