//! Exact numbers: decimal literals as rationals, and their display.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// An exact rational, as the spec's decimal literals denote them.
pub type Q = BigRational;

/// Largest decimal exponent accepted in a literal, so `1e999999` cannot exhaust memory.
pub const MAX_EXPONENT: i64 = 400;

/// Longest literal accepted (in bytes): a probability needs a few dozen digits, and a
/// literal of millions of digits would take seconds of big-integer arithmetic.
pub const MAX_LITERAL: usize = 1000;

/// Why a decimal literal was refused. Every input language (the spec, BIF, XDSL) reads
/// numbers through `parse_decimal`, so they all refuse the same things.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DecimalError {
    /// Not `-?digits(.digits)?([eE][+-]?digits)?` (a `_`, a letter, a second point, ...).
    Syntax(String),
    /// Longer than `MAX_LITERAL` bytes.
    TooLong(usize),
    /// The exponent (after the point's shift) is beyond +/-`MAX_EXPONENT`, or overflows.
    Exponent(String),
}

impl std::fmt::Display for DecimalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DecimalError::Syntax(t) => {
                write!(f, "`{t}` is not a number (digits, an optional `.digits` and an optional exponent `e-7`)")
            }
            DecimalError::TooLong(n) => write!(f, "numeric literal is {n} bytes long, the limit is {MAX_LITERAL}"),
            DecimalError::Exponent(t) => write!(f, "`{t}` has an exponent beyond +/-{MAX_EXPONENT}"),
        }
    }
}

impl std::error::Error for DecimalError {}

/// Parses a decimal literal `-?d+(.d+)?([eE][+-]?d+)?` exactly (ASCII digits only: no `_`,
/// no `+` before the mantissa, no spaces).
pub fn parse_decimal(text: &str) -> Result<Q, DecimalError> {
    if text.len() > MAX_LITERAL {
        return Err(DecimalError::TooLong(text.len()));
    }
    let syntax = || DecimalError::Syntax(text.to_string());
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let (mantissa, exp) = match text.find(['e', 'E']) {
        Some(k) => (&text[..k], Some(&text[k + 1..])),
        None => (text, None),
    };
    let unsigned = mantissa.strip_prefix('-').unwrap_or(mantissa);
    let (int, frac) = unsigned.split_once('.').unwrap_or((unsigned, ""));
    if !digits(int) || (unsigned.contains('.') && !digits(frac)) {
        return Err(syntax());
    }
    let exp: i64 = match exp {
        None => 0,
        Some(e) => {
            let body = e.strip_prefix(['+', '-']).unwrap_or(e);
            if !digits(body) {
                return Err(syntax());
            }
            // Too many digits for i64 is beyond the limit anyway.
            e.parse().map_err(|_| DecimalError::Exponent(text.to_string()))?
        }
    };
    let exp10 = exp.checked_sub(frac.len() as i64).ok_or_else(|| DecimalError::Exponent(text.to_string()))?;
    if exp10.checked_abs().is_none_or(|e| e > MAX_EXPONENT) {
        return Err(DecimalError::Exponent(text.to_string()));
    }
    let num: BigInt = format!("{int}{frac}").parse().map_err(|_| syntax())?;
    let num = if mantissa.starts_with('-') { -num } else { num };
    let pow = BigInt::from(10).pow(exp10.unsigned_abs() as u32);
    Ok(if exp10 >= 0 { Q::from_integer(num * pow) } else { Q::new(num, pow) })
}

/// Exact decimal text when the rational terminates in few digits, else `num/den`.
pub fn show(q: &Q) -> String {
    if q.is_integer() {
        return q.numer().to_string();
    }
    let mut den = q.denom().clone();
    let (two, five) = (BigInt::from(2), BigInt::from(5));
    let mut places = 0u32;
    let mut factor = BigInt::one();
    for p in [&two, &five] {
        while (&den % p).is_zero() {
            den /= p;
        }
    }
    if den.is_one() {
        // Find k with 10^k divisible by the denominator.
        while !((BigInt::from(10).pow(places)) % q.denom()).is_zero() {
            places += 1;
        }
        factor = BigInt::from(10).pow(places) / q.denom();
    }
    if den.is_one() && places <= 40 {
        let scaled = (q.numer() * factor).abs();
        let s = format!("{:0>width$}", scaled.to_string(), width = places as usize + 1);
        let (i, f) = s.split_at(s.len() - places as usize);
        let sign = if q.is_negative() { "-" } else { "" };
        return format!("{sign}{i}.{f}");
    }
    format!("{}/{}", q.numer(), q.denom())
}

/// Nearest f64.
pub fn to_f64(q: &Q) -> f64 {
    q.to_f64().unwrap_or(f64::NAN)
}

/// Exact integer value, if it is one and fits.
pub fn to_u64(q: &Q) -> Option<u64> {
    if q.is_integer() { q.numer().to_u64() } else { None }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_are_exact() {
        let a = parse_decimal("0.1").unwrap();
        let b = parse_decimal("0.2").unwrap();
        assert_eq!(a + b, parse_decimal("0.3").unwrap());
        assert_eq!(parse_decimal("1e-9").unwrap(), Q::new(1.into(), BigInt::from(10).pow(9)));
        assert_eq!(parse_decimal("2.5E2").unwrap(), Q::from_integer(250.into()));
        assert!(parse_decimal("1e9999").is_err());
    }

    #[test]
    fn one_grammar_refuses_what_it_does_not_define() {
        for bad in ["0.5_", "1_0e-1", "_1", "+1", "1.", ".5", "1e", "1e+", "0x10", "1.2.3", " 1", "1 ", "", "-", "١"] {
            assert!(matches!(parse_decimal(bad), Err(DecimalError::Syntax(_))), "{bad:?}");
        }
        for wraps in ["1e-9223372036854775808", "1e9223372036854775807", "1e99999999999999999999", "5e-401"] {
            assert!(matches!(parse_decimal(wraps), Err(DecimalError::Exponent(_))), "{wraps:?}");
        }
        assert!(matches!(parse_decimal(&"1".repeat(20_000_000)), Err(DecimalError::TooLong(20_000_000))));
        assert_eq!(parse_decimal("-0.5e+1").unwrap(), Q::from_integer((-5).into()));
        assert_eq!(parse_decimal("0.00001e-395").unwrap(), Q::new(1.into(), BigInt::from(10).pow(400)));
    }

    #[test]
    fn show_prints_terminating_decimals() {
        assert_eq!(show(&parse_decimal("0.995").unwrap()), "0.995");
        assert_eq!(show(&parse_decimal("-0.05").unwrap()), "-0.05");
        assert_eq!(show(&parse_decimal("12").unwrap()), "12");
        assert_eq!(show(&Q::new(1.into(), 3.into())), "1/3");
    }
}
