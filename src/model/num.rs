//! Exact numbers: decimal literals as rationals, and their display.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// An exact rational, as the spec's decimal literals denote them.
pub type Q = BigRational;

/// Largest decimal exponent accepted in a literal, so `1e999999` cannot exhaust memory.
pub const MAX_EXPONENT: i64 = 400;

/// Parses a literal accepted by the lexer (`-?d+(.d+)?([eE][+-]?d+)?`) exactly.
pub fn parse_decimal(text: &str) -> Result<Q, String> {
    let (mantissa, exp) = match text.find(['e', 'E']) {
        Some(k) => {
            let e: i64 = text[k + 1..].parse().map_err(|_| format!("bad exponent in `{text}`"))?;
            (&text[..k], e)
        }
        None => (text, 0),
    };
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let digits = format!("{int}{frac}");
    let num: BigInt = digits.parse().map_err(|_| format!("`{text}` is not a number"))?;
    let exp10 = exp - frac.len() as i64;
    if exp10.abs() > MAX_EXPONENT {
        return Err(format!("`{text}` has an exponent beyond +/-{MAX_EXPONENT}"));
    }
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
    fn show_prints_terminating_decimals() {
        assert_eq!(show(&parse_decimal("0.995").unwrap()), "0.995");
        assert_eq!(show(&parse_decimal("-0.05").unwrap()), "-0.05");
        assert_eq!(show(&parse_decimal("12").unwrap()), "12");
        assert_eq!(show(&Q::new(1.into(), 3.into())), "1/3");
    }
}
