//! Shared pieces of the fuzz targets: a byte reader that turns libFuzzer's input into
//! numbers (biased toward NaN, infinities, subnormals, zeros and extreme magnitudes), its
//! encoder (for the binary seed corpora), and the real device files, embedded.
//!
//! Every target's rule is the same: an error, never a crash. A panic, an abort, an
//! out-of-memory, a timeout or a failed `assert!` of a promised property is a finding.

// `!(x <= t)` is deliberate throughout: a NaN must fail every "small enough" test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::path::Path;
use std::sync::OnceLock;

use cdpr_device::device::Device;

/// The device files of `devices/`, embedded (name, text).
pub const DEVICE_FILES: [(&str, &str); 5] = [
    ("sophia4", include_str!("../../devices/sophia4.toml")),
    ("sophia3", include_str!("../../devices/sophia3.toml")),
    (
        "shao-config1",
        include_str!("../../devices/shao-config1.toml"),
    ),
    (
        "shao-config2",
        include_str!("../../devices/shao-config2.toml"),
    ),
    ("wrist-cdwp", include_str!("../../devices/wrist-cdwp.toml")),
];

/// The parsed device files, in [`DEVICE_FILES`] order (parsed once per process).
pub fn devices() -> &'static [Device] {
    static DEVICES: OnceLock<Vec<Device>> = OnceLock::new();
    DEVICES.get_or_init(|| {
        DEVICE_FILES
            .iter()
            .map(|(name, text)| match Device::parse(text, Path::new(name)) {
                Ok(d) => d,
                Err(e) => panic!("devices/{name}.toml does not parse: {e}"),
            })
            .collect()
    })
}

/// Values that break numerical code, chosen by a tag byte below [`SPECIAL_TAGS`].
pub const SPECIAL: [f64; 24] = [
    f64::NAN,
    -f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    f64::MIN_POSITIVE,
    -f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    1e-310,
    f64::MAX,
    f64::MIN,
    f64::EPSILON,
    1e-300,
    1e300,
    1.0,
    -1.0,
    1e9,
    -1e9,
    1e9 + 1.0,
    1e-9,
    0.5,
    2.0,
];

/// Tags `0..SPECIAL_TAGS` pick from [`SPECIAL`].
pub const SPECIAL_TAGS: u8 = 48;
/// Tags `SPECIAL_TAGS..RAW_TAG` read a moderate value `i16 · 10^e`, `e ∈ [−4, 4]`; tags
/// `RAW_TAG..=255` read the next 8 bytes as raw IEEE-754 bits (little-endian).
pub const RAW_TAG: u8 = 192;

/// Reads libFuzzer's bytes as a stream of numbers; past the end every read gives zeros.
pub struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader over `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data, pos: 0 }
    }

    /// Whether every byte has been read.
    pub fn is_empty(&self) -> bool {
        self.pos >= self.data.len()
    }

    /// The bytes not read yet.
    pub fn rest(&self) -> &'a [u8] {
        self.data.get(self.pos..).unwrap_or(&[])
    }

    /// One byte (0 past the end).
    pub fn byte(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos = self.pos.saturating_add(1);
        b
    }

    /// A bool from one byte (its lowest bit).
    pub fn bool(&mut self) -> bool {
        self.byte() & 1 == 1
    }

    /// 8 bytes, little-endian.
    pub fn u64(&mut self) -> u64 {
        let mut b = [0u8; 8];
        for v in b.iter_mut() {
            *v = self.byte();
        }
        u64::from_le_bytes(b)
    }

    /// 4 bytes, little-endian.
    pub fn u32(&mut self) -> u32 {
        let mut b = [0u8; 4];
        for v in b.iter_mut() {
            *v = self.byte();
        }
        u32::from_le_bytes(b)
    }

    /// 2 bytes, little-endian, signed.
    pub fn i16(&mut self) -> i16 {
        i16::from_le_bytes([self.byte(), self.byte()])
    }

    /// A number: special (NaN, ±∞, subnormal, ±0, extremes), moderate, or raw bits.
    pub fn f64(&mut self) -> f64 {
        let tag = self.byte();
        if tag < SPECIAL_TAGS {
            SPECIAL[usize::from(tag) % SPECIAL.len()]
        } else if tag < RAW_TAG {
            let e = i32::from((tag - SPECIAL_TAGS) / 16) - 4;
            f64::from(self.i16()) * 10f64.powi(e)
        } else {
            f64::from_bits(self.u64())
        }
    }

    /// `K` numbers.
    pub fn f64s<const K: usize>(&mut self) -> [f64; K] {
        std::array::from_fn(|_| self.f64())
    }
}

/// Writes inputs that [`Reader`] reads back exactly (for the seed corpora).
#[derive(Default)]
pub struct Writer {
    /// The bytes written so far.
    pub bytes: Vec<u8>,
}

impl Writer {
    /// One byte.
    pub fn byte(&mut self, b: u8) -> &mut Self {
        self.bytes.push(b);
        self
    }

    /// A bool.
    pub fn bool(&mut self, b: bool) -> &mut Self {
        self.byte(u8::from(b))
    }

    /// 8 bytes, little-endian.
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.bytes.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// 4 bytes, little-endian.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.bytes.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A number, as raw bits (exact).
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.byte(0xff).u64(v.to_bits())
    }

    /// Several numbers.
    pub fn f64s(&mut self, v: &[f64]) -> &mut Self {
        for x in v {
            self.f64(*x);
        }
        self
    }
}

/// Largest magnitude of a slice (0 for an empty one; NaN-blind).
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// The power of two nearest above `x` (so that `v / p` is exact and `≤ 1` for `|v| ≤ x`);
/// 1 for zero or a non-finite `x`.
pub fn pow2_above(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let mut p = 1.0_f64;
    while p < x {
        p *= 2.0;
    }
    while p * 0.5 >= x && p > f64::MIN_POSITIVE {
        p *= 0.5;
    }
    p
}

/// An upper estimate of κ(W)² (within a factor N², N the number of rows):
/// `tr(W Wᵀ) · tr((W Wᵀ)⁻¹)`, by Gauss–Jordan with partial pivoting; ∞ for a singular
/// `W Wᵀ`. Scale W first (see [`pow2_above`]) so that `W Wᵀ` cannot overflow.
pub fn kappa2(rows: &[Vec<f64>]) -> f64 {
    let n = rows.len();
    let dot = |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(x, y)| x * y).sum() };
    let g: Vec<Vec<f64>> = rows
        .iter()
        .map(|a| rows.iter().map(|b| dot(a, b)).collect())
        .collect();
    let mut a = g.clone();
    let mut inv: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    for k in 0..n {
        let p = (k..n).fold(k, |p, i| if a[i][k].abs() > a[p][k].abs() { i } else { p });
        a.swap(k, p);
        inv.swap(k, p);
        let d = a[k][k];
        if !(d.abs() > 0.0) {
            return f64::INFINITY;
        }
        for j in 0..n {
            a[k][j] /= d;
            inv[k][j] /= d;
        }
        for i in 0..n {
            if i != k {
                let f = a[i][k];
                for j in 0..n {
                    a[i][j] -= f * a[k][j];
                    inv[i][j] -= f * inv[k][j];
                }
            }
        }
    }
    let trace: f64 = (0..n).map(|i| g[i][i]).sum();
    let trace_inv: f64 = (0..n).map(|i| inv[i][i]).sum();
    let k = trace * trace_inv;
    if k.is_finite() && k > 0.0 {
        k
    } else {
        f64::INFINITY
    }
}
