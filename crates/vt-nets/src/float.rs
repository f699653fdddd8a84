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
#[inline(always)]
fn exp_nonpos_f32(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    let x = x.clamp(-87.0, 0.0);
    let n = (x * LOG2E - 0.5) as i32; // round to nearest for x ≤ 0
    let nf = n as f32;
    let r = x - nf * LN2_HI - nf * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    p * f32::from_bits(((n + 127) as u32) << 23)
}
