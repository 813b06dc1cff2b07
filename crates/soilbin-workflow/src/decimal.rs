//! An f64's text exactly as std's `Display` writes it (`format!("{v}")`: the shortest digits
//! that read back to the same value, in plain decimal notation, never an exponent), several
//! times faster: the digits come from zmij (Schubfach, already beneath `serde_json`; it gives
//! Ryu's digits, twice as fast), which finds the same shortest, closest digits as std's Grisu
//! with its Dragon fallback, except on an exact tie (the value lies exactly halfway between two
//! shortest candidates, as -159033563928567.125 does): Ryu and zmij round such a tie to even,
//! std away from zero, so a tie is written by std itself. Only the layout is ours. PRED.csv's
//! numbers go through it, so its bytes are those std would write.

/// Append `v`'s `Display` text to `out`.
pub(crate) fn push_f64(out: &mut Vec<u8>, v: f64) {
    write_f64(out, v);
}

/// [`push_f64`]; true when std wrote it (an exact tie).
fn write_f64(out: &mut Vec<u8>, v: f64) -> bool {
    if !v.is_finite() {
        out.extend_from_slice(if v.is_nan() {
            b"NaN"
        } else if v > 0.0 {
            b"inf"
        } else {
            b"-inf"
        });
        return false;
    }
    let mut buffer = zmij::Buffer::new();
    let text = buffer.format_finite(v).as_bytes();
    // The common case: zmij wrote plain decimals (`ddd.ddd`, `0.000ddd`, `ddd.0`), which are
    // std's but for the `.0`, and the value cannot be a tie (see `tie_possible`).
    // (An exponent, `e-7` or `e308`, is among the last five bytes.)
    let exponent_form = text.iter().rev().take(5).any(|&b| b == b'e');
    if !exponent_form && !tie_possible(v) {
        out.extend_from_slice(text.strip_suffix(b".0").unwrap_or(text));
        return false;
    }
    let (negative, text) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    // zmij writes `d.ddd`, `0.000ddd`, `ddd.0`, `de±x` or `d.ddde±x`: its significant digits and where
    // the decimal point falls among them (`point` digits before it).
    let (mantissa, exponent) = match text.iter().position(|&b| b == b'e') {
        Some(e) => (&text[..e], parse_exponent(&text[e + 1..])),
        None => (text, 0),
    };
    let mut digits = [0u8; 24];
    let mut len = 0;
    let mut point = None;
    for &b in mantissa {
        if b == b'.' {
            point = Some(len);
        } else if len < digits.len() {
            digits[len] = b;
            len += 1;
        }
    }
    let mut point = i64::try_from(point.unwrap_or(len)).unwrap_or(0) + exponent;
    // Leading zeros (of `0.000ddd`) move the point; trailing zeros (of `ddd.0`) are not
    // significant.
    let mut first = 0;
    while first < len && digits[first] == b'0' {
        first += 1;
        point -= 1;
    }
    while len > first && digits[len - 1] == b'0' {
        len -= 1;
    }
    let digits = &digits[first..len];
    let n = i64::try_from(digits.len()).unwrap_or(i64::MAX);
    if !digits.is_empty() && is_tie(v, digits, point - n) {
        use std::io::Write as _;
        let _ = write!(out, "{v}");
        return true;
    }
    if negative {
        out.push(b'-');
    }
    if digits.is_empty() {
        out.push(b'0');
        return false;
    }
    if point <= 0 {
        out.extend_from_slice(b"0.");
        out.extend(std::iter::repeat_n(b'0', zeros(-point)));
        out.extend_from_slice(digits);
    } else if point < n {
        let (whole, fraction) = digits.split_at(zeros(point));
        out.extend_from_slice(whole);
        out.push(b'.');
        out.extend_from_slice(fraction);
    } else {
        out.extend_from_slice(digits);
        out.extend(std::iter::repeat_n(b'0', zeros(point - n)));
    }
    false
}

/// |v| = o·2^p with o odd and an integer p: (o, p); None for zero.
fn odd_and_power(v: f64) -> Option<(u64, i64)> {
    let bits = v.to_bits();
    let field = i64::try_from((bits >> 52) & 0x7ff).unwrap_or(0);
    let fraction = bits & ((1u64 << 52) - 1);
    let (m, p) = if field == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), field - 1075)
    };
    (m != 0).then(|| (m >> m.trailing_zeros(), p + i64::from(m.trailing_zeros())))
}

/// Whether v could be a tie at all: a tie (below) needs p = q - 1 and, for q < 0,
/// o·5^(-q) = 2D + 1 < 2·10^17 + 1 < 5^25, so q ≥ -24 and p ≥ -25. A measured or computed
/// value has its 53 bits of mantissa in use and a p far below that.
fn tie_possible(v: f64) -> bool {
    odd_and_power(v).is_some_and(|(_, p)| p >= -25)
}

/// Whether |v| is exactly (D + 1/2)·10^q, D being the decimal `digits`: halfway between them
/// and the next candidate of as many digits, where zmij and std round differently. With
/// |v| = o·2^p (o odd) and D + 1/2 = (2D + 1)/2, that is o·5^max(0, -q) = (2D + 1)·5^max(0, q)
/// and p = q - 1, in exact integers (a product too big for u128 cannot equal the other side,
/// which is below 2^58 · 5^q with 5^q ≤ o < 2^53).
fn is_tie(v: f64, digits: &[u8], q: i64) -> bool {
    let Some((m, p)) = odd_and_power(v) else {
        return false;
    };
    if p != q - 1 {
        return false;
    }
    let d = digits
        .iter()
        .fold(0u128, |d, &b| d * 10 + u128::from(b.wrapping_sub(b'0')));
    let power = |k: i64| -> Option<u128> { 5u128.checked_pow(u32::try_from(k).ok()?) };
    let left = power((-q).max(0)).and_then(|f| u128::from(m).checked_mul(f));
    let right = power(q.max(0)).and_then(|f| (2 * d + 1).checked_mul(f));
    matches!((left, right), (Some(l), Some(r)) if l == r)
}

/// A count that is never negative as a usize.
fn zeros(n: i64) -> usize {
    usize::try_from(n).unwrap_or(0)
}

/// zmij's exponent text (`-7`, `+22`, `+308`).
fn parse_exponent(text: &[u8]) -> i64 {
    let (sign, digits) = match text.split_first() {
        Some((b'-', rest)) => (-1, rest),
        Some((b'+', rest)) => (1, rest),
        _ => (1, text),
    };
    sign * digits
        .iter()
        .fold(0i64, |e, &d| e * 10 + i64::from(d.wrapping_sub(b'0')))
}

#[cfg(test)]
mod tests {
    use super::*;
    use soilbin_model::rng::SplitMix64;

    /// Against std's own `Display` (the independent value): special values, every power of ten
    /// either side of each layout's boundary, values of the size PRED.csv holds, and f64s of
    /// random bit patterns over the whole range.
    #[test]
    fn matches_std_display() {
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.5,
            12.5,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.1 + 0.2,
            1.0 / 3.0,
            9_007_199_254_740_993.0,
        ];
        // Powers of two and their small odd multiples: 2^-25 = 2.98023223876953125e-8 is a tie
        // at the edge of `tie_possible`.
        for k in -1074..=1023 {
            for o in [1.0, 3.0, 5.0, 7.0] {
                values.push(o * 2f64.powi(k));
            }
        }
        for e in -330..=310 {
            let p = 10f64.powi(e);
            values.extend([
                p,
                -p,
                1.5 * p,
                p.next_up(),
                p.next_down(),
                123_456_789.0 * p,
            ]);
        }
        let mut rng = SplitMix64::new(0x5eed);
        // Exact ties: integers and few-bit fractions near and past 2^53, where the shortest
        // digits can sit exactly halfway (-159033563928567.125).
        for _ in 0..100_000 {
            let m = (rng.next_u64() >> 11) as f64;
            let scale = 2f64.powi((rng.next_u64() % 24) as i32 - 12);
            values.push(m * scale);
            values.push(-(m * scale).next_up());
        }
        for _ in 0..200_000 {
            values.push(f64::from_bits(rng.next_u64()));
            // Sinkage in m, forces in N, angles in rad: a few significant digits, then noise.
            let u = rng.next_u64() as f64 / u64::MAX as f64;
            values.push((u * 200.0 - 100.0) * 10f64.powi((rng.next_u64() % 12) as i32 - 8));
        }
        let mut ties = 0;
        for v in values {
            let mut out = Vec::new();
            ties += usize::from(write_f64(&mut out, v));
            assert_eq!(
                String::from_utf8(out).unwrap(),
                format!("{v}"),
                "bits {:#x}",
                v.to_bits()
            );
        }
        // The ties' own path is taken, often: without it they would fail above.
        assert!(ties > 1000, "{ties} ties");
    }
}
