//! How the trace writes numbers: quantized to the unit a field names (millimetres,
//! milliradians), rounded without a libm call, and printed by a JSON formatter that writes
//! short decimals fast. Shared by the messages and the Foxglove scene.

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

/// serde_json's compact JSON, with a fast path for the numbers traces are full of: an f32
/// that is a whole number of thousandths (every position, heading and distance, see
/// [`quantize`]) is written from that integer, the same text the shortest-round-trip
/// algorithm gives (a test holds them equal) at a fraction of the cost. Anything else goes
/// to serde_json's own formatting.
#[derive(Debug, Clone, Copy, Default)]
pub struct TraceFormatter;

/// Thousandths below this (|v| < 1000) are written by the fast path: there an f32's
/// spacing is far below 0.001, so the decimal of the integer is the shortest that reads
/// back as the same f32.
const FAST_THOUSANDTHS: f64 = 1_000_000.0;

impl serde_json::ser::Formatter for TraceFormatter {
    #[inline]
    fn write_f32<W: ?Sized + std::io::Write>(&mut self, w: &mut W, v: f32) -> std::io::Result<()> {
        let k = round(v as f64 * 1000.0);
        // Zero keeps serde_json's spelling (`0.0`, `-0.0`).
        if v != 0.0 && k.abs() < FAST_THOUSANDTHS && (k / 1000.0) as f32 == v {
            write_short(w, thousandths(k as i64, &mut [0u8; 16]))
        } else {
            serde_json::ser::CompactFormatter.write_f32(w, v)
        }
    }

    #[inline]
    fn write_u32<W: ?Sized + std::io::Write>(&mut self, w: &mut W, v: u32) -> std::io::Result<()> {
        // Ids and counters are mostly small.
        match v {
            0..=9 => w.write_all(&[b'0' + v as u8]),
            10..=99 => w.write_all(&[b'0' + (v / 10) as u8, b'0' + (v % 10) as u8]),
            _ => serde_json::ser::CompactFormatter.write_u32(w, v),
        }
    }
}

/// Writes a piece of at most 16 bytes as a copy of constant length (inlined into the
/// sink's `write_all`), not as a call to `memmove` for a few bytes.
#[inline]
fn write_short<W: ?Sized + std::io::Write>(w: &mut W, b: &[u8]) -> std::io::Result<()> {
    macro_rules! by_len {
        ($($n:literal)*) => {
            match b.len() {
                $($n => w.write_all(&b[..$n]),)*
                _ => w.write_all(b),
            }
        };
    }
    by_len!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

/// `k / 1000` in decimal, as the shortest-round-trip formatters spell it: no trailing zeros
/// after the point, but at least one digit (`2.0`, `-0.25`, `6.673`). `|k|` must be below
/// [`FAST_THOUSANDTHS`], so the whole part has at most three digits.
#[inline]
fn thousandths(k: i64, buf: &mut [u8; 16]) -> &[u8] {
    let n = k.unsigned_abs() as u32;
    let (whole, frac) = (n / 1000, n % 1000);
    let mut len = 0;
    if k < 0 {
        buf[0] = b'-';
        len = 1;
    }
    let digit = |d: u32| b'0' + (d % 10) as u8;
    if whole >= 100 {
        buf[len] = digit(whole / 100);
        len += 1;
    }
    if whole >= 10 {
        buf[len] = digit(whole / 10);
        len += 1;
    }
    buf[len] = digit(whole);
    buf[len + 1] = b'.';
    buf[len + 2] = digit(frac / 100);
    buf[len + 3] = digit(frac / 10);
    buf[len + 4] = digit(frac);
    len += if frac % 100 == 0 {
        3
    } else if frac % 10 == 0 {
        4
    } else {
        5
    };
    &buf[..len]
}
