//! Numbers in CSV: [`Num`], the shortest text that reads back as the same `f64`.
//!
//! Rust's `{}` never uses an exponent (`5.354054758650693e-19` comes out as
//! `0.0000000000000000005354054758650693`), `{:e}` always does (`327.4655` as `3.274655e2`).
//! Both give the shortest digits that round-trip, so either reads back as the same number; [`Num`]
//! writes the shorter of the two, the plain form on a tie, and every integer-valued number
//! below 10¹⁶ in magnitude in plain digits (`800000`, not `8e5`: counts, lengths and forces stay
//! readable; from 10¹⁶ on an `f64` no longer holds every integer and `1e21` says what it is).
//! NaN and ±∞ are written as `{}` writes them (callers that must not write them check first).

use std::fmt;

/// Integer-valued numbers below this magnitude are written in plain digits.
const PLAIN_INTEGERS_BELOW: f64 = 1e16;

/// `f64` as CSV text: the shorter of plain and exponent notation (see the module).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if !x.is_finite() || (x.fract() == 0.0 && x.abs() < PLAIN_INTEGERS_BELOW) {
            return write!(f, "{x}");
        }
        let mut sci = Stack::default();
        if fmt::Write::write_fmt(&mut sci, format_args!("{x:e}")).is_err() {
            return write!(f, "{x}");
        }
        let s = sci.as_str();
        let Some((mantissa, exp)) = s.split_once('e') else {
            return write!(f, "{x}");
        };
        let Ok(exp) = exp.parse::<i64>() else {
            return write!(f, "{x}");
        };
        // The plain form of the same digits d₁.d₂…dₙ × 10^exp (the sign is in both).
        let n = mantissa.bytes().filter(u8::is_ascii_digit).count() as i64;
        let sign = i64::from(x < 0.0);
        let plain = sign
            + if exp < 0 {
                // 0.000ddd
                n + 1 - exp
            } else if n - 1 <= exp {
                // ddd000
                exp + 1
            } else {
                // dd.ddd
                n + 1
            };
        if (s.len() as i64) < plain {
            f.write_str(s)
        } else {
            write!(f, "{x}")
        }
    }
}

/// A formatting buffer on the stack (the longest `{:e}` of an `f64` is 24 bytes).
struct Stack {
    buf: [u8; 40],
    len: usize,
}

impl Default for Stack {
    fn default() -> Self {
        Self {
            buf: [0; 40],
            len: 0,
        }
    }
}

impl Stack {
    fn as_str(&self) -> &str {
        std::str::from_utf8(&self.buf[..self.len]).unwrap_or("")
    }
}

impl fmt::Write for Stack {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let end = self.len + s.len();
        let dst = self.buf.get_mut(self.len..end).ok_or(fmt::Error)?;
        dst.copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Num;
    use proptest::prelude::*;

    fn s(x: f64) -> String {
        Num(x).to_string()
    }

    #[test]
    fn an_exponent_only_where_it_is_shorter() {
        assert_eq!(s(5.354054758650693e-19), "5.354054758650693e-19");
        assert_eq!(s(-2.5e-7), "-2.5e-7");
        assert_eq!(s(1.5e300), "1.5e300");
        assert_eq!(s(5e-324), "5e-324");
        assert_eq!(s(f64::MAX), "1.7976931348623157e308");
        assert_eq!(s(0.001), "1e-3");
        assert_eq!(s(1e16), "1e16");
        assert_eq!(s(1e21), "1e21");
        assert_eq!(s(-3e17), "-3e17");
        // Ordinary numbers stay plain.
        assert_eq!(s(327.4655), "327.4655");
        assert_eq!(s(0.0), "0");
        assert_eq!(s(-0.0), "-0");
        assert_eq!(s(1.0), "1");
        assert_eq!(s(800000.0), "800000");
        assert_eq!(s(-7.03343), "-7.03343");
        assert_eq!(s(0.5), "0.5");
        // A tie (4 characters each) stays plain.
        assert_eq!(s(0.05), "0.05");
        assert_eq!(s(0.0125), "0.0125");
        assert_eq!(s(9007199254740993.0), "9007199254740992");
        assert_eq!(s(123456.789e3), "123456789");
        assert_eq!(s(f64::NAN), "NaN");
        assert_eq!(s(f64::INFINITY), "inf");
    }

    /// The shorter of `{}` and `{:e}`, `{}` on a tie, and `{}` for integers below 1e16.
    fn naive(x: f64) -> String {
        let (plain, sci) = (format!("{x}"), format!("{x:e}"));
        if x.fract() == 0.0 && x.abs() < 1e16 {
            return plain;
        }
        if sci.len() < plain.len() { sci } else { plain }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]
        #[test]
        fn reads_back_as_the_same_number(bits in any::<u64>()) {
            let x = f64::from_bits(bits);
            prop_assume!(x.is_finite());
            let text = s(x);
            let back: f64 = text.parse().map_err(|e| TestCaseError::fail(format!("{text}: {e}")))?;
            prop_assert_eq!(back.to_bits(), x.to_bits(), "{} → {}", x, text);
            prop_assert_eq!(text, naive(x));
        }

        #[test]
        fn ordinary_magnitudes_read_back_too(x in -1e7f64..1e7, scale in -30i32..30) {
            let x = x * 10f64.powi(scale);
            let text = s(x);
            prop_assert_eq!(text.parse::<f64>().ok().map(f64::to_bits), Some(x.to_bits()));
            prop_assert_eq!(text, naive(x));
        }
    }
}
