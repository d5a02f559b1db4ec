//! `format!("{x:.6}")` without the standard library's exact float
//! formatting (Grisu with a Dragon fallback, most of an OBJ writer's time):
//! the same text for every `f64`, from one multiplication and integer
//! digits wherever the rounding is unambiguous, else from the standard
//! library itself.

use std::fmt::Write as _;

/// Appends `x` with six digits after the point, exactly as `{x:.6}` writes
/// it: the decimal nearest to `x`'s exact binary value, ties to even, a
/// `-` for every negative `x` (also for `-0.0` and for values that round
/// to zero), `NaN` and `inf` as the standard library writes them.
///
/// The fast path takes `y = |x| 10^6` rounded to the nearest f64, which
/// lies within `y 2^-53` of the exact product; where `y`'s fractional part
/// is farther than `y 2^-52` from one half, the exact product rounds to the
/// same integer as `y` does. Otherwise (ties, near-ties, `|x| >= 10^9`, not
/// finite), the standard library's formatting.
pub fn push_fixed6(out: &mut String, x: f64) {
    const SCALE: f64 = 1e6;
    let magnitude = x.abs();
    if magnitude < 1e9 {
        let y = magnitude * SCALE;
        // 0 <= y < 2^53: truncation is floor, and `y - whole` is exact.
        let whole = y as u64;
        let fraction = y - whole as f64;
        if (fraction - 0.5).abs() > y * (2.0 * f64::EPSILON) {
            let rounded = whole + u64::from(fraction > 0.5);
            if x.is_sign_negative() {
                out.push('-');
            }
            push_digits(out, rounded / 1_000_000, 1);
            out.push('.');
            push_digits(out, rounded % 1_000_000, 6);
            return;
        }
    }
    let _ = write!(out, "{x:.6}");
}

/// Appends `n` in decimal, padded with zeros to at least `width` digits.
fn push_digits(out: &mut String, mut n: u64, width: usize) {
    let mut digits = [0u8; 20];
    let mut len = 0;
    while n > 0 || len < width {
        digits[len] = b'0' + (n % 10) as u8;
        n /= 10;
        len += 1;
    }
    out.extend(digits[..len].iter().rev().map(|&d| d as char));
}

#[cfg(test)]
mod tests {
    use super::push_fixed6;

    fn fast(x: f64) -> String {
        let mut s = String::new();
        push_fixed6(&mut s, x);
        s
    }

    #[test]
    fn writes_what_the_standard_library_writes() {
        let mut special = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1e-7,
            -1e-7,
            -4e-7,
            5e-7,
            -5e-7,
            4.999_999_999e-7,
            0.0078125,
            -0.0078125,
            2.5e-6,
            0.123_456_5,
            999_999_999.999_999,
            1e9,
            -1e9,
            1e15,
            1e300,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        // Exact ties: (2k + 1) / (2 10^6) for the k where it is a binary
        // fraction, and values one ulp either side of them.
        for k in 0..200u64 {
            let tie = (k * 15625 + 7812) as f64 / 1e6 + 5e-7;
            special.extend([tie, -tie, tie.next_up(), tie.next_down()]);
            let exact = (2 * k + 1) as f64 * 2f64.powi(-7);
            special.extend([exact, exact.next_up(), exact.next_down(), -exact]);
        }
        for x in special {
            assert_eq!(fast(x), format!("{x:.6}"), "{x:e}");
        }
        // Random values across every magnitude the fast path takes.
        let mut next = crate::util::xorshift64(0x9e37_79b9_7f4a_7c15);
        for _ in 0..400_000 {
            let state = next();
            let mantissa = (state >> 11) as f64 / (1u64 << 53) as f64;
            let exponent = (state % 48) as i32 - 30;
            let sign = if state & 1 == 0 { 1.0 } else { -1.0 };
            let x = sign * mantissa * 2f64.powi(exponent);
            assert_eq!(fast(x), format!("{x:.6}"), "{x:e}");
        }
    }
}
