//! How the trace rounds numbers: quantized to the unit a field names (millimetres,
//! milliradians), rounded without a libm call. Shared by the messages and the Foxglove
//! scene.

/// `v` rounded to `1/scale` (positions to the millimetre, angles to the milliradian): the
/// trace keeps what analysis and drawing need, and zstd packs the short numbers well.
pub fn quantize(v: f64, scale: f64) -> f32 {
    (round(v * scale) / scale) as f32
}

/// `x.round()` (half away from zero) without the libm call `f64::round` compiles to on
/// baseline x86-64: the recorder rounds a few hundred numbers a tick.
#[inline]
pub fn round(x: f64) -> f64 {
    // Beyond 2^52 every f64 is an integer already (and NaN, infinities fall through).
    if x.abs() < 4_503_599_627_370_496.0 {
        let i = x as i64;
        let f = x - i as f64;
        // Without branches, as in `round_i32`.
        let r = i + i64::from(f >= 0.5) - i64::from(f <= -0.5);
        // `-0.3` rounds to `-0.0`, as `f64::round` has it.
        (r as f64).copysign(x)
    } else {
        x.round()
    }
}

/// `round(x) as i32` (half away from zero, saturating, NaN to 0) in one float-to-integer
/// conversion instead of two: the recorder rounds four numbers per robot per tick this way.
#[inline]
pub fn round_i32(x: f64) -> i32 {
    let t = x as i32;
    let f = x - f64::from(t);
    // Without branches: half the numbers round up, at random, which a branch mispredicts.
    t.saturating_add(i32::from(f >= 0.5) - i32::from(f <= -0.5))
}

#[cfg(test)]
mod tests {
    use super::{round, round_i32};

    #[test]
    fn round_i32_is_round_then_a_saturating_cast_at_the_edges() {
        let edges = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -2.5,
            0.499_999_999_999_999_94,
            -0.499_999_999_999_999_94,
            2_147_483_646.5,
            2_147_483_647.3,
            2_147_483_647.5,
            -2_147_483_648.5,
            -2_147_483_647.5,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
        ];
        for x in edges {
            assert_eq!(round_i32(x), round(x) as i32, "{x}");
        }
    }

    /// The same bits as `f64::round` (so `-0.3` gives `-0.0`), or both NaN.
    fn same_as_std(x: f64) -> bool {
        let (a, b) = (round(x), x.round());
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    #[test]
    fn round_is_std_round_at_the_edges() {
        for x in [
            0.5,
            -0.5,
            2.5,
            -2.5,
            -0.3,
            0.499_999_999_999_999_94,
            4.5e15,
            -4.5e15,
            f64::NAN,
        ] {
            assert!(same_as_std(x), "{x}");
        }
    }

    proptest::proptest! {
        #[test]
        fn round_is_std_round(x in proptest::num::f64::ANY) {
            proptest::prop_assert!(same_as_std(x), "{}", x);
        }

        #[test]
        fn round_i32_is_round_then_a_saturating_cast(x in proptest::num::f64::ANY) {
            proptest::prop_assert_eq!(round_i32(x), round(x) as i32);
        }

        #[test]
        fn round_i32_agrees_on_thousandths_of_metres(m in -100.0f64..100.0) {
            let x = m * 1000.0;
            proptest::prop_assert_eq!(round_i32(x), round(x) as i32);
        }
    }
}
