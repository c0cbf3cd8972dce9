//! The few float functions `core` lacks (`sqrt`, `floor`, `sin`, `cos`),
//! written out so the crate needs nothing beyond `alloc`.

/// Largest integer not greater than `x` (for |x| < 2^62).
pub fn floor(x: f32) -> f32 {
    let t = x as i64 as f32;
    if t > x { t - 1.0 } else { t }
}

/// Nearest integer, halves rounded up.
pub fn round(x: f32) -> f32 {
    floor(x + 0.5)
}

/// Square root; 0 for non-positive input. Three Newton steps from the
/// exponent-halving first guess give full f32 precision.
pub fn sqrt(x: f32) -> f32 {
    if x <= 0.0 || x.is_nan() {
        return 0.0;
    }
    if x.is_infinite() {
        return x;
    }
    let mut y = f32::from_bits((x.to_bits() >> 1) + 0x1fbd_1df5);
    for _ in 0..3 {
        y = 0.5 * (y + x / y);
    }
    y
}

/// Sine and cosine of `a` radians (absolute error below 1e-7).
pub fn sin_cos(a: f32) -> (f32, f32) {
    const TAU: f64 = core::f64::consts::TAU;
    const PI: f64 = core::f64::consts::PI;
    let mut x = a as f64;
    // Reduce to [-pi, pi].
    let k = (x / TAU + 0.5) as i64 as f64 - if x < -PI { 1.0 } else { 0.0 };
    x -= k * TAU;
    if x > PI {
        x -= TAU;
    } else if x < -PI {
        x += TAU;
    }
    // Taylor series to x^19: error < pi^21/21! < 3e-9 on [-pi, pi].
    let x2 = x * x;
    let (mut s, mut c) = (0.0f64, 0.0f64);
    let (mut ts, mut tc) = (x, 1.0f64);
    for n in 0..11 {
        s += ts;
        c += tc;
        let n = n as f64;
        ts *= -x2 / ((2.0 * n + 2.0) * (2.0 * n + 3.0));
        tc *= -x2 / ((2.0 * n + 1.0) * (2.0 * n + 2.0));
    }
    (s as f32, c as f32)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    #[test]
    fn matches_std() {
        for i in -2000..2000 {
            let x = i as f32 * 0.0137;
            let (s, c) = sin_cos(x);
            assert!((s - x.sin()).abs() < 1e-6, "sin {x}");
            assert!((c - x.cos()).abs() < 1e-6, "cos {x}");
            assert_eq!(floor(x), x.floor(), "floor {x}");
            let y = x.abs() * 37.0;
            assert!(
                (sqrt(y) - y.sqrt()).abs() <= 1e-6 * y.sqrt().max(1.0),
                "sqrt {y}"
            );
        }
        assert_eq!(sqrt(-1.0), 0.0);
        assert_eq!(round(2.5), 3.0);
        assert_eq!(round(-2.4), -2.0);
    }
}
