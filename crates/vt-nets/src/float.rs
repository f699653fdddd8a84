//! The element types the networks run in: `f32` for training and acting, `f64` for the
//! finite-difference gradient checks.

use std::fmt::{Debug, Display};

/// A floating-point element type usable by every network in this crate (`f32` or `f64`).
///
/// The kernels are plain Rust over slices, matrix products go to `matrixmultiply` through
/// `ndarray`, and tensors/tapes are dfdx's: hence the three families of bounds.
pub trait Float:
    dfdx::shapes::Dtype
    + ndarray::LinalgScalar
    + Debug
    + Display
    + Send
    + Sync
    + 'static
    + rand_distr::uniform::SampleUniform
    + std::ops::Neg<Output = Self>
{
    /// The safetensors dtype tag of this type.
    const SAFETENSORS_DTYPE: safetensors::Dtype;
    /// Size in bytes.
    const BYTES: usize;
    /// Lossy conversion from f64.
    fn of(v: f64) -> Self;
    /// Conversion to f64.
    fn f64(self) -> f64;
    /// e^x.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// e^x for x ≤ 0 (softmax after subtracting the row maximum). f32: a branch-free
    /// range-reduced polynomial (relative error ~1e-7, vectorises, no libm call); f64: `exp`.
    fn exp_nonpos(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Larger of two values.
    fn max(self, o: Self) -> Self;
    /// Smaller of two values.
    fn min(self, o: Self) -> Self;
    /// Little-endian bytes appended to `out`.
    fn put_le(self, out: &mut Vec<u8>);
    /// From little-endian bytes (`bytes.len() == BYTES`).
    fn from_le(bytes: &[u8]) -> Self;
}

macro_rules! impl_float {
    ($t:ty, $dt:expr, $expnp:expr) => {
        impl Float for $t {
            const SAFETENSORS_DTYPE: safetensors::Dtype = $dt;
            const BYTES: usize = std::mem::size_of::<$t>();
            #[inline(always)]
            fn of(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn exp(self) -> Self {
                <$t>::exp(self)
            }
            #[inline(always)]
            fn ln(self) -> Self {
                <$t>::ln(self)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn exp_nonpos(self) -> Self {
                $expnp(self)
            }
            #[inline(always)]
            fn tanh(self) -> Self {
                <$t>::tanh(self)
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                <$t>::max(self, o)
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                <$t>::min(self, o)
            }
            fn put_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn from_le(bytes: &[u8]) -> Self {
                let mut a = [0u8; std::mem::size_of::<$t>()];
                a.copy_from_slice(bytes);
                <$t>::from_le_bytes(a)
            }
        }
    };
}

impl_float!(f32, safetensors::Dtype::F32, exp_nonpos_f32);
impl_float!(f64, safetensors::Dtype::F64, f64::exp);

/// e^x for x ≤ 0 in f32: x = n·ln2 + r, |r| ≤ ln2/2, e^r by its degree-6 Taylor polynomial
/// (truncation error r⁷/7! ≈ 1.2e-7 relative), 2^n by building the exponent bits.
///
/// `n` is `y = x·log₂e − ½` truncated toward zero (y < 0, so its ceiling), found without a
/// float-to-int cast: Rust's `as i32` saturates, which costs a compare-and-blend per lane in
/// vectorised loops (~60 % of this function's instructions in a profile of acting). Adding
/// `1.5·2²³` rounds y to the nearest integer into the low mantissa bits, the comparison makes
/// that the ceiling, and the same addition on the ceiling yields n's bits directly.
#[inline(always)]
fn exp_nonpos_f32(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    /// 1.5·2²³: for |y| < 2²², `y + MAGIC` is y rounded to an integer, whose value sits in the
    /// low mantissa bits of `MAGIC`'s bit pattern (`MAGIC_BITS + n`).
    const MAGIC: f32 = 12_582_912.0;
    const MAGIC_BITS: i32 = 0x4B40_0000;
    let x = x.clamp(-87.0, 0.0);
    let y = x * LOG2E - 0.5;
    let near = (y + MAGIC) - MAGIC;
    let nf = if near < y { near + 1.0 } else { near };
    let n = ((nf + MAGIC).to_bits() as i32).wrapping_sub(MAGIC_BITS);
    let r = x - nf * LN2_HI - nf * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    p * f32::from_bits(((n + 127) as u32) << 23)
}

#[cfg(test)]
mod tests {
    /// The cast-free rounding gives the same bits as `(x·log₂e − ½) as i32` did, on a dense
    /// sweep of the clamp range and its edges.
    #[test]
    fn exp_nonpos_matches_the_truncating_cast() {
        fn by_cast(x: f32) -> f32 {
            let x = x.clamp(-87.0, 0.0);
            let n = (x * std::f32::consts::LOG2_E - 0.5) as i32;
            let nf = n as f32;
            let r = x - nf * 0.693_145_75 - nf * 1.428_606_8e-6;
            let p = 1.0
                + r * (1.0
                    + r * (0.5
                        + r * (1.0 / 6.0
                            + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
            p * f32::from_bits(((n + 127) as u32) << 23)
        }
        let mut xs: Vec<f32> = (0..=2_000_000).map(|i| -90.0 * i as f32 / 2e6).collect();
        // Ties of the rounding (y a half-integer) and the clamp's ends.
        for k in 0..130 {
            let y = -(k as f32) - 0.5;
            let x = (y + 0.5) / std::f32::consts::LOG2_E;
            xs.extend([
                x,
                f32::from_bits(x.to_bits() + 1),
                f32::from_bits(x.to_bits().saturating_sub(1)),
            ]);
        }
        xs.extend([0.0, -0.0, -87.0, -1e-30, f32::MIN, -f32::INFINITY]);
        for x in xs {
            let (a, b) = (super::exp_nonpos_f32(x), by_cast(x));
            assert_eq!(a.to_bits(), b.to_bits(), "x = {x:e}: {a:e} vs {b:e}");
        }
        assert!((super::exp_nonpos_f32(-1.0) - (-1.0f32).exp()).abs() < 1e-7);
    }
}
