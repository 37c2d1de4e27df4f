//! Numbers for people: messages print a value with the digits it has, not the noise of its
//! last bits (`0.20199999999999996` is `0.202`).
//!
//! ```
//! use oif_core::number::significant;
//! assert_eq!(significant(0.20199999999999996, 6), "0.202");
//! assert_eq!(significant(-1.5e-7, 6), "-1.5e-7");
//! assert_eq!(significant(123_456_789.0, 6), "1.23457e8");
//! assert_eq!(significant(2.0, 6), "2");
//! ```

/// `x` rounded to `digits` significant digits (at least 1), without trailing zeros: fixed
/// notation from 10⁻⁴ to 10^digits, scientific (`1.5e-7`) beyond; `0`, `NaN`, `inf` and
/// `-inf` as such.
pub fn significant(x: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let exponent = x.abs().log10().floor() as i32;
    if (-4..digits as i32).contains(&exponent) {
        let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
        trim(&format!("{x:.decimals$}"))
    } else {
        let s = format!("{:.*e}", digits - 1, x);
        match s.split_once('e') {
            Some((mantissa, e)) => format!("{}e{e}", trim(mantissa)),
            None => s,
        }
    }
}

/// A fixed-point number without the zeros after its last significant decimal.
fn trim(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s.to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::significant;

    #[test]
    fn values_keep_their_digits_and_lose_their_noise() {
        for (x, want) in [
            (0.1 + 0.2, "0.3"),
            (1.0 / 3.0, "0.333333"),
            (2.0 / 3.0 * 1e-5, "6.66667e-6"),
            (-0.000_123_4, "-0.0001234"),
            (999_999.7, "1000000"),
            (99_999.97, "100000"),
            (42.0, "42"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
            (-0.0, "0"),
        ] {
            assert_eq!(significant(x, 6), want, "{x:?}");
        }
        assert_eq!(significant(0.20199999999999996, 3), "0.202");
        assert_eq!(significant(123.456, 1), "1e2");
    }
}
