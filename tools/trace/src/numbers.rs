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
        let r = if f >= 0.5 {
            i + 1
        } else if f <= -0.5 {
            i - 1
        } else {
            i
        };
        // `-0.3` rounds to `-0.0`, as `f64::round` has it.
        (r as f64).copysign(x)
    } else {
        x.round()
    }
}
