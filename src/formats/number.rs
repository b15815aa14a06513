//! Numbers into text for the big writers (an hour's clip is 60 million numbers): a value at a
//! fixed precision is an integer with a decimal point put in, so printing it is integer
//! formatting into a byte buffer — no shortest-float search, no `fmt` machinery. The text
//! reads back as the nearest f64 to the rounded value, exactly what rounding with
//! `(x·10ⁿ).round() / 10ⁿ` and printing that gives.

/// Appends `x` rounded to `decimals` (at most 9) digits after the point. With `trim`, trailing
/// zeros (and a bare point) are left out, as JSON numbers are usually written; without it the
/// digits are all there (BVH's `%.6f`). Zero is never written with a sign. `x` must be finite
/// and below 9·10⁹ in size (the writers check; everything septet writes is far smaller).
pub fn push_fixed(buf: &mut Vec<u8>, x: f64, decimals: u32, trim: bool) {
    debug_assert!(decimals <= 9 && x.is_finite());
    match scaled(x, decimals) {
        Some(n) => push_scaled(buf, n, decimals, trim),
        // Out of the fast path's range: the slow, always-right way.
        None => buf.extend_from_slice(format!("{:.*}", decimals as usize, x).as_bytes()),
    }
}

/// `x·10^decimals` rounded half away from zero (as `f64::round`), if it fits the fast path.
/// Written without `round()`, which the x86-64 baseline turns into a libm call.
#[inline]
pub fn scaled(x: f64, decimals: u32) -> Option<i64> {
    let v = x * POW10[decimals as usize] as f64;
    (v.abs() < 9.0e18).then(|| (v + 0.5f64.copysign(v)) as i64)
}

/// `n / 10^decimals` as the f64 a reader of the text gets.
#[inline]
pub fn unscaled(n: i64, decimals: u32) -> f64 {
    n as f64 / POW10[decimals as usize] as f64
}

/// Appends the integer `n` read as `n / 10^decimals` (see `push_fixed`).
pub fn push_scaled(buf: &mut Vec<u8>, n: i64, decimals: u32, trim: bool) {
    let scale = POW10[decimals as usize];
    if n < 0 {
        buf.push(b'-');
    }
    let m = n.unsigned_abs();
    push_uint(buf, m / scale);
    let mut frac = m % scale;
    if decimals == 0 || (trim && frac == 0) {
        return;
    }
    let mut digits = decimals as usize;
    if trim {
        while frac.is_multiple_of(10) {
            frac /= 10;
            digits -= 1;
        }
    }
    buf.push(b'.');
    let mut tmp = [b'0'; 10];
    let mut k = digits;
    while k >= 2 {
        let pair = (frac % 100) as usize * 2;
        tmp[k - 2..k].copy_from_slice(&PAIRS[pair..pair + 2]);
        frac /= 100;
        k -= 2;
    }
    if k == 1 {
        tmp[0] = b'0' + (frac % 10) as u8;
    }
    push_prefix(buf, &tmp, digits);
}

/// Appends `tmp[..len]`. The whole array is copied and the rest cut off again: a copy of a
/// length known when compiling is a few moves, where one of `len` bytes is a call to `memcpy`
/// (4 % of an hour's solve, measured with `perf`).
#[inline]
fn push_prefix<const N: usize>(buf: &mut Vec<u8>, tmp: &[u8; N], len: usize) {
    let end = buf.len() + len;
    buf.extend_from_slice(tmp);
    buf.truncate(end);
}

/// "00" "01" … "99".
const PAIRS: &[u8; 200] = b"0001020304050607080910111213141516171819\
2021222324252627282930313233343536373839\
4041424344454647484950515253545556575859\
6061626364656667686970717273747576777879\
8081828384858687888990919293949596979899";

const POW10: [u64; 10] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
];

/// Appends an unsigned integer in decimal.
pub fn push_uint(buf: &mut Vec<u8>, mut v: u64) {
    if v < 10 {
        buf.push(b'0' + v as u8);
        return;
    }
    let len = v.ilog10() as usize + 1;
    let mut tmp = [0u8; 20];
    let mut k = len;
    while v >= 100 {
        let pair = (v % 100) as usize * 2;
        tmp[k - 2..k].copy_from_slice(&PAIRS[pair..pair + 2]);
        v /= 100;
        k -= 2;
    }
    if v >= 10 {
        let pair = v as usize * 2;
        tmp[k - 2..k].copy_from_slice(&PAIRS[pair..pair + 2]);
    } else {
        tmp[k - 1] = b'0' + v as u8;
    }
    push_prefix(buf, &tmp, len);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixed(x: f64, d: u32, trim: bool) -> String {
        let mut b = Vec::new();
        push_fixed(&mut b, x, d, trim);
        String::from_utf8(b).unwrap()
    }

    #[test]
    fn writes_what_rounding_and_printing_would() {
        let mut r = crate::math::Rng::new(7);
        for _ in 0..200_000 {
            let x = (r.uniform() - 0.5) * 10f64.powi((r.uniform() * 8.0) as i32 - 3);
            for d in [6u32, 7, 9] {
                let k = 10f64.powi(d as i32);
                let rounded = (x * k).round() / k;
                let slow = if rounded == 0.0 {
                    "0".to_string()
                } else {
                    format!("{rounded}")
                };
                let fast = fixed(x, d, true);
                assert_eq!(fast, slow, "{x} to {d} digits");
                assert_eq!(fast.parse::<f64>().unwrap(), rounded);
                // All digits: within half a unit of the last digit of x (printf rounds the exact
                // decimal value; this rounds x·10ⁿ, which can differ in the last digit).
                let all = fixed(x, d, false);
                assert_eq!(
                    all.split('.').nth(1).map(str::len),
                    Some(d as usize),
                    "{all}"
                );
                assert!(
                    (all.parse::<f64>().unwrap() - x).abs()
                        <= 0.5 / k * (1.0 + 1e-6) + x.abs() * 1e-15,
                    "{x}: {all}"
                );
            }
        }
        assert_eq!(fixed(-0.0, 9, true), "0");
        assert_eq!(fixed(-1e-12, 6, false), "0.000000");
        assert_eq!(fixed(1.5, 0, true), "2");
        assert_eq!(fixed(3600.008333333, 9, true), "3600.008333333");
        assert_eq!(fixed(2e10, 9, true), "20000000000.000000000");
        for v in [0u64, 9, 10, 99, 100, 12345, u64::MAX] {
            let mut b = Vec::new();
            push_uint(&mut b, v);
            assert_eq!(String::from_utf8(b).unwrap(), v.to_string());
        }
    }
}
