//! `exp`, `exp_m1` and `sin` for the right-hand side, written to be inlined.
//!
//! # exp
//! The table-driven algorithm of Arm's optimized-routines (Szabolcs Nagy, `math/exp.c`,
//! MIT / Apache-2.0).
//!
//! The model evaluates eight exponentials per right-hand side (force-length, SE springs,
//! the four smoothed switches); through libm's `exp` (a call, its errno wrapper and the
//! FMA kernel) they were a large share of the instructions of the 60 s benchmark.
//! Inlined, one costs much less and the eight interleave (BENCHMARKS.md, 'Figures behind
//! code comments').
//!
//! # Algorithm
//! `exp(x) = 2^(k/N) exp(r)`, `N = 128`, `k = round(x N / ln 2)`, `r = x - k ln2 / N`
//! (`|r| <= ln 2 / 256`, the product `k ln2/N` in two parts so `r` is exact to ~2^-100);
//! `2^(k/N) = 2^(k div N) 2^(j/N)`, `j = k mod N`, from a table of `2^(j/N)` as the
//! nearest double (its bits stored less `j << 45`, so that adding `k << 45` puts
//! `k div N` into the exponent) and the relative rounding error of that double
//! (`tail`); `exp(r) - 1 ~ r + r^2/2 + r^3/6 + r^4/24 + r^5/120` (Taylor: the truncation
//! is below `r^6/720 ~ 5e-19`, far under an ulp, so no minimax fit is needed).
//! Accuracy: within 1 ulp of the correctly rounded value (tested against libm below and
//! in `crates/model/tests/model.rs`).
//!
//! Outside `[-708, 709]` (where the result leaves the normal range) and for NaN it defers
//! to libm, whose handling of overflow, underflow and subnormal results is exact.
//!
//! The table was generated with Python's `decimal` at 60 digits:
//! `v = exp(j/128 ln 2); d = float(v); tail = float((v - d)/d);
//! bits(d) - (j << 45)`.

//! # sin
//! The model's one `sin` is of the ankle angle, a few hundredths of a radian while the body
//! stands: for `|x| <= 0.5` the Taylor polynomial to `x^15` (truncation below `x^17/17!`,
//! 2e-20 relative at 0.5, far under an ulp), in `x^2` by Estrin's scheme; libm elsewhere.

const TABLE_BITS: u32 = 7;
const N: usize = 1 << TABLE_BITS;
const INV_LN2_N: f64 = f64::from_bits(0x40671547652b82fe); // N / ln 2
const NEG_LN2_HI_N: f64 = -f64::from_bits(0x3f762e42fefa0000); // ln 2 / N, high bits
const NEG_LN2_LO_N: f64 = -f64::from_bits(0x3d0cf79abc9e3b3a); // ln 2 / N, the rest
/// `1.5 * 2^52`: adding it rounds to an integer, left in the low bits of the result.
const SHIFT: f64 = f64::from_bits(0x4338000000000000);
const SAFE_LOW: f64 = -708.0;
const SAFE_HIGH: f64 = 709.0;

/// `(bits of tail, bits of 2^(j/N) - (j << 45))` for `j = 0..N`.
const TABLE: [(u64, u64); N] = [
    (0x0000000000000000, 0x3ff0000000000000),
    (0x3c9b3b4f1a88bf6e, 0x3feff63da9fb3335),
    (0xbc7160139cd8dc5d, 0x3fefec9a3e778061),
    (0xbc905e7a108766d1, 0x3fefe315e86e7f85),
    (0x3c8cd2523567f613, 0x3fefd9b0d3158574),
    (0xbc8bce8023f98efa, 0x3fefd06b29ddf6de),
    (0x3c60f74e61e6c861, 0x3fefc74518759bc8),
    (0x3c90a3e45b33d399, 0x3fefbe3ecac6f383),
    (0x3c979aa65d837b6d, 0x3fefb5586cf9890f),
    (0x3c8eb51a92fdeffc, 0x3fefac922b7247f7),
    (0x3c3ebe3d702f9cd1, 0x3fefa3ec32d3d1a2),
    (0xbc6a033489906e0b, 0x3fef9b66affed31b),
    (0xbc9556522a2fbd0e, 0x3fef9301d0125b51),
    (0xbc5080ef8c4eea55, 0x3fef8abdc06c31cc),
    (0xbc91c923b9d5f416, 0x3fef829aaea92de0),
    (0x3c80d3e3e95c55af, 0x3fef7a98c8a58e51),
    (0xbc801b15eaa59348, 0x3fef72b83c7d517b),
    (0xbc8f1ff055de323d, 0x3fef6af9388c8dea),
    (0x3c8b898c3f1353bf, 0x3fef635beb6fcb75),
    (0xbc96d99c7611eb26, 0x3fef5be084045cd4),
    (0x3c9aecf73e3a2f60, 0x3fef54873168b9aa),
    (0xbc8fe782cb86389d, 0x3fef4d5022fcd91d),
    (0x3c8a6f4144a6c38d, 0x3fef463b88628cd6),
    (0x3c807a05b0e4047d, 0x3fef3f49917ddc96),
    (0x3c968efde3a8a894, 0x3fef387a6e756238),
    (0x3c875e18f274487d, 0x3fef31ce4fb2a63f),
    (0x3c80472b981fe7f2, 0x3fef2b4565e27cdd),
    (0xbc96b87b3f71085e, 0x3fef24dfe1f56381),
    (0x3c82f7e16d09ab31, 0x3fef1e9df51fdee1),
    (0xbc3d219b1a6fbffa, 0x3fef187fd0dad990),
    (0x3c8b3782720c0ab4, 0x3fef1285a6e4030b),
    (0x3c6e149289cecb8f, 0x3fef0cafa93e2f56),
    (0x3c834d754db0abb6, 0x3fef06fe0a31b715),
    (0x3c864201e2ac744c, 0x3fef0170fc4cd831),
    (0x3c8fdd395dd3f84a, 0x3feefc08b26416ff),
    (0xbc86a3803b8e5b04, 0x3feef6c55f929ff1),
    (0xbc924aedcc4b5068, 0x3feef1a7373aa9cb),
    (0xbc9907f81b512d8e, 0x3feeecae6d05d866),
    (0xbc71d1e83e9436d2, 0x3feee7db34e59ff7),
    (0xbc991919b3ce1b15, 0x3feee32dc313a8e5),
    (0x3c859f48a72a4c6d, 0x3feedea64c123422),
    (0xbc9312607a28698a, 0x3feeda4504ac801c),
    (0xbc58a78f4817895b, 0x3feed60a21f72e2a),
    (0xbc7c2c9b67499a1b, 0x3feed1f5d950a897),
    (0x3c4363ed60c2ac11, 0x3feece086061892d),
    (0x3c9666093b0664ef, 0x3feeca41ed1d0057),
    (0x3c6ecce1daa10379, 0x3feec6a2b5c13cd0),
    (0x3c93ff8e3f0f1230, 0x3feec32af0d7d3de),
    (0x3c7690cebb7aafb0, 0x3feebfdad5362a27),
    (0x3c931dbdeb54e077, 0x3feebcb299fddd0d),
    (0xbc8f94340071a38e, 0x3feeb9b2769d2ca7),
    (0xbc87deccdc93a349, 0x3feeb6daa2cf6642),
    (0xbc78dec6bd0f385f, 0x3feeb42b569d4f82),
    (0xbc861246ec7b5cf6, 0x3feeb1a4ca5d920f),
    (0x3c93350518fdd78e, 0x3feeaf4736b527da),
    (0x3c7b98b72f8a9b05, 0x3feead12d497c7fd),
    (0x3c9063e1e21c5409, 0x3feeab07dd485429),
    (0x3c34c7855019c6ea, 0x3feea9268a5946b7),
    (0x3c9432e62b64c035, 0x3feea76f15ad2148),
    (0xbc8ce44a6199769f, 0x3feea5e1b976dc09),
    (0xbc8c33c53bef4da8, 0x3feea47eb03a5585),
    (0xbc845378892be9ae, 0x3feea34634ccc320),
    (0xbc93cedd78565858, 0x3feea23882552225),
    (0x3c5710aa807e1964, 0x3feea155d44ca973),
    (0xbc93b3efbf5e2228, 0x3feea09e667f3bcd),
    (0xbc6a12ad8734b982, 0x3feea012750bdabf),
    (0xbc6367efb86da9ee, 0x3fee9fb23c651a2f),
    (0xbc80dc3d54e08851, 0x3fee9f7df9519484),
    (0xbc781f647e5a3ecf, 0x3fee9f75e8ec5f74),
    (0xbc86ee4ac08b7db0, 0x3fee9f9a48a58174),
    (0xbc8619321e55e68a, 0x3fee9feb564267c9),
    (0x3c909ccb5e09d4d3, 0x3feea0694fde5d3f),
    (0xbc7b32dcb94da51d, 0x3feea11473eb0187),
    (0x3c94ecfd5467c06b, 0x3feea1ed0130c132),
    (0x3c65ebe1abd66c55, 0x3feea2f336cf4e62),
    (0xbc88a1c52fb3cf42, 0x3feea427543e1a12),
    (0xbc9369b6f13b3734, 0x3feea589994cce13),
    (0xbc805e843a19ff1e, 0x3feea71a4623c7ad),
    (0xbc94d450d872576e, 0x3feea8d99b4492ed),
    (0x3c90ad675b0e8a00, 0x3feeaac7d98a6699),
    (0x3c8db72fc1f0eab4, 0x3feeace5422aa0db),
    (0xbc65b6609cc5e7ff, 0x3feeaf3216b5448c),
    (0x3c7bf68359f35f44, 0x3feeb1ae99157736),
    (0xbc93091fa71e3d83, 0x3feeb45b0b91ffc6),
    (0xbc5da9b88b6c1e29, 0x3feeb737b0cdc5e5),
    (0xbc6c23f97c90b959, 0x3feeba44cbc8520f),
    (0xbc92434322f4f9aa, 0x3feebd829fde4e50),
    (0xbc85ca6cd7668e4b, 0x3feec0f170ca07ba),
    (0x3c71affc2b91ce27, 0x3feec49182a3f090),
    (0x3c6dd235e10a73bb, 0x3feec86319e32323),
    (0xbc87c50422622263, 0x3feecc667b5de565),
    (0x3c8b1c86e3e231d5, 0x3feed09bec4a2d33),
    (0xbc91bbd1d3bcbb15, 0x3feed503b23e255d),
    (0x3c90cc319cee31d2, 0x3feed99e1330b358),
    (0x3c8469846e735ab3, 0x3feede6b5579fdbf),
    (0xbc82dfcd978e9db4, 0x3feee36bbfd3f37a),
    (0x3c8c1a7792cb3387, 0x3feee89f995ad3ad),
    (0xbc907b8f4ad1d9fa, 0x3feeee07298db666),
    (0xbc55c3d956dcaeba, 0x3feef3a2b84f15fb),
    (0xbc90a40e3da6f640, 0x3feef9728de5593a),
    (0xbc68d6f438ad9334, 0x3feeff76f2fb5e47),
    (0xbc91eee26b588a35, 0x3fef05b030a1064a),
    (0x3c74ffd70a5fddcd, 0x3fef0c1e904bc1d2),
    (0xbc91bdfbfa9298ac, 0x3fef12c25bd71e09),
    (0x3c736eae30af0cb3, 0x3fef199bdd85529c),
    (0x3c8ee3325c9ffd94, 0x3fef20ab5fffd07a),
    (0x3c84e08fd10959ac, 0x3fef27f12e57d14b),
    (0x3c63cdaf384e1a67, 0x3fef2f6d9406e7b5),
    (0x3c676b2c6c921968, 0x3fef3720dcef9069),
    (0xbc808a1883ccb5d2, 0x3fef3f0b555dc3fa),
    (0xbc8fad5d3ffffa6f, 0x3fef472d4a07897c),
    (0xbc900dae3875a949, 0x3fef4f87080d89f2),
    (0x3c74a385a63d07a7, 0x3fef5818dcfba487),
    (0xbc82919e2040220f, 0x3fef60e316c98398),
    (0x3c8e5a50d5c192ac, 0x3fef69e603db3285),
    (0x3c843a59ac016b4b, 0x3fef7321f301b460),
    (0xbc82d52107b43e1f, 0x3fef7c97337b9b5f),
    (0xbc892ab93b470dc9, 0x3fef864614f5a129),
    (0x3c74b604603a88d3, 0x3fef902ee78b3ff6),
    (0x3c83c5ec519d7271, 0x3fef9a51fbc74c83),
    (0xbc8ff7128fd391f0, 0x3fefa4afa2a490da),
    (0xbc8dae98e223747d, 0x3fefaf482d8e67f1),
    (0x3c8ec3bc41aa2008, 0x3fefba1bee615a27),
    (0x3c842b94c3a9eb32, 0x3fefc52b376bba97),
    (0x3c8a64a931d185ee, 0x3fefd0765b6e4540),
    (0xbc8e37bae43be3ed, 0x3fefdbfdad9cbe14),
    (0x3c77893b4d91cd9d, 0x3fefe7c1819e90d8),
    (0x3c5305c14160cc89, 0x3feff3c22b8f71f1),
];

/// `e^x = s (1 + p)`: the scale `s = 2^(k/N)` and `p = tail + e^r - 1` of the reduction
/// (module comment), for `x` in `[SAFE_LOW, SAFE_HIGH]`. [`exp`] and [`exp_m1`] differ only
/// in how they combine the two.
#[inline(always)]
fn reduced(x: f64) -> (f64, f64) {
    let kd_shifted = x * INV_LN2_N + SHIFT;
    let ki = kd_shifted.to_bits();
    let kd = kd_shifted - SHIFT;
    let r = x + kd * NEG_LN2_HI_N + kd * NEG_LN2_LO_N;
    let (tail_bits, scale_bits) = TABLE[(ki as usize) & (N - 1)];
    let scale = f64::from_bits(scale_bits.wrapping_add(ki << (52 - TABLE_BITS)));
    let tail = f64::from_bits(tail_bits);
    let r2 = r * r;
    // tail + (exp(r) - 1), Estrin-like: the three groups are independent.
    let p = tail + r + r2 * (0.5 + r * (1.0 / 6.0)) + (r2 * r2) * (1.0 / 24.0 + r * (1.0 / 120.0));
    (scale, p)
}

/// `e^x`, within 1 ulp; NaN for NaN, 0 and +inf at the ends like libm.
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    if !(x >= SAFE_LOW && x <= SAFE_HIGH) {
        return exp_outside(x);
    }
    let (scale, p) = reduced(x);
    scale + scale * p
}

/// [`exp`] for an argument the caller keeps in `[-708, 709]` (or NaN, which gives NaN): the
/// same bits without the range test. The smoothed switches clip their argument to +-80, and
/// their four exponentials are half of those of a right-hand side.
#[inline(always)]
pub fn exp_in_range(x: f64) -> f64 {
    debug_assert!(x.is_nan() || (SAFE_LOW..=SAFE_HIGH).contains(&x), "exp_in_range({x})");
    let (scale, p) = reduced(x);
    scale + scale * p
}

#[cold]
#[inline(never)]
fn exp_outside(x: f64) -> f64 {
    x.exp()
}

/// `e^x - 1` without the cancellation of `exp(x) - 1` near 0, within 2 ulp of libm's
/// `exp_m1` (NaN, the ends and `|x| > 708` from libm). The same reduction as [`exp`]:
/// `e^x - 1 = (s - 1) + s p` with `s = 2^(k/N)` and `p = tail + e^r - 1`; for
/// `|x| < 0.69` the scale lies in `[1/2, 2]`, where `s - 1` is exact (Sterbenz), and
/// further out nothing cancels.
#[inline(always)]
pub fn exp_m1(x: f64) -> f64 {
    if !(x >= SAFE_LOW && x <= SAFE_HIGH) {
        return exp_m1_outside(x);
    }
    if x == 0.0 {
        return x; // keeps the sign of zero
    }
    let (scale, p) = reduced(x);
    (scale - 1.0) + scale * p
}

#[cold]
#[inline(never)]
fn exp_m1_outside(x: f64) -> f64 {
    x.exp_m1()
}

/// Where the polynomial `sin` is used, `|x| <=` this \[rad\].
const SIN_POLYNOMIAL_RANGE: f64 = 0.5;

/// `sin x`, within 1 ulp; libm's outside `|x| <= 0.5` (and for NaN and infinities).
#[inline(always)]
pub fn sin(x: f64) -> f64 {
    if !(x.abs() <= SIN_POLYNOMIAL_RANGE) {
        return sin_outside(x);
    }
    // sin x = x + x^3 p(x^2), p(y) = -1/3! + y/5! - y^2/7! + ... - y^6/15!.
    const C: [f64; 7] = [
        -1.0 / 6.0,
        1.0 / 120.0,
        -1.0 / 5040.0,
        1.0 / 362_880.0,
        -1.0 / 39_916_800.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 1_307_674_368_000.0,
    ];
    if x == 0.0 {
        return x; // keeps the sign of zero
    }
    let y = x * x;
    let y2 = y * y;
    let y4 = y2 * y2;
    let p = (C[0] + C[1] * y) + y2 * (C[2] + C[3] * y) + y4 * ((C[4] + C[5] * y) + y2 * C[6]);
    x + (x * y) * p
}

#[cold]
#[inline(never)]
fn sin_outside(x: f64) -> f64 {
    x.sin()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in ulps between `a` and the reference `b` (both finite, same sign).
    fn ulps(a: f64, b: f64) -> f64 {
        ((a - b) / (b.abs() * f64::EPSILON)).abs()
    }

    /// The largest `error(x)` and its `x` over `count` points `x = point(i, u)`, `u` uniform in
    /// [0, 1) from a xorshift stream started at `seed`.
    fn worst_error(seed: u64, count: usize, point: impl Fn(usize, f64) -> f64, error: impl Fn(f64) -> f64) -> (f64, f64) {
        let mut worst: (f64, f64) = (0.0, 0.0);
        let mut state = seed;
        for i in 0..count {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            let x = point(i, u);
            let e = error(x);
            if e > worst.0 {
                worst = (e, x);
            }
        }
        worst
    }

    #[test]
    fn within_one_ulp_of_libm_over_the_whole_normal_range() {
        // libm's exp is itself within ~0.5 ulp, so 1.5 ulp between the two bounds ours by 1.
        // Half over the whole range, half over the model's (|x| < 40).
        let worst = worst_error(
            0x2545f4914f6cdd1d,
            2_000_000,
            |i, u| if i % 2 == 0 { SAFE_LOW + u * (SAFE_HIGH - SAFE_LOW) } else { -40.0 + 80.0 * u },
            |x| ulps(exp(x), x.exp()),
        );
        assert!(worst.0 <= 1.5, "{} ulp at x = {:e}", worst.0, worst.1);
    }

    #[test]
    fn exp_in_range_is_exp_without_the_test() {
        for i in 0..=20_000 {
            let x = SAFE_LOW + (SAFE_HIGH - SAFE_LOW) * i as f64 / 20_000.0;
            assert_eq!(exp_in_range(x).to_bits(), exp(x).to_bits(), "x = {x}");
        }
        for x in [-80.0, -1e-300, -0.0, 0.0, 1e-300, 80.0] {
            assert_eq!(exp_in_range(x).to_bits(), exp(x).to_bits(), "x = {x}");
        }
        assert!(exp_in_range(f64::NAN).is_nan());
    }

    #[test]
    fn exp_m1_within_two_ulp_of_libm_also_near_zero() {
        let worst = worst_error(
            0x853c49e6748fea9b,
            2_000_000,
            |i, u| match i % 4 {
                0 => -1.0 + 2.0 * u,
                1 => (u - 0.5) * 1e-6,
                2 => (u - 0.5) * 1e-12,
                _ => SAFE_LOW + u * (SAFE_HIGH - SAFE_LOW),
            },
            |x| {
                let (a, b) = (exp_m1(x), x.exp_m1());
                if b == -1.0 || b == 0.0 { (a - b).abs() / f64::EPSILON } else { ulps(a, b) }
            },
        );
        assert!(worst.0 <= 2.0, "{} ulp at x = {:e}", worst.0, worst.1);
        assert_eq!(exp_m1(-0.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(exp_m1(1e-300), 1e-300);
        assert!(exp_m1(f64::NAN).is_nan());
        assert_eq!(exp_m1(f64::NEG_INFINITY), -1.0);
        assert_eq!(exp_m1(800.0), f64::INFINITY);
    }

    #[test]
    fn sin_within_one_ulp_of_libm() {
        // Over the polynomial's range, across its edge, and tiny angles.
        let worst = worst_error(
            0x9e3779b97f4a7c15,
            1_000_000,
            |i, u| match i % 3 {
                0 => -0.5 + u,
                1 => -2.0 + 4.0 * u,
                _ => (u - 0.5) * 1e-6,
            },
            |x| {
                let (a, b) = (sin(x), x.sin());
                if b == 0.0 { (a - b).abs() } else { ulps(a, b) }
            },
        );
        assert!(worst.0 <= 1.0, "{} ulp at x = {:e}", worst.0, worst.1);
        assert_eq!(sin(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(sin(-0.0).to_bits(), (-0.0f64).to_bits());
        assert!(sin(f64::NAN).is_nan() && sin(f64::INFINITY).is_nan());
        assert_eq!(sin(1e-300), 1e-300);
    }

    #[test]
    fn exact_points_and_the_ends() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert!(ulps(exp(1.0), std::f64::consts::E) <= 1.0);
        assert!(ulps(exp(std::f64::consts::LN_2), 2.0) <= 1.0);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(-800.0), 0.0);
        // Just inside and just outside the fast range agree with libm's handling.
        for x in [SAFE_LOW, SAFE_HIGH, -708.5, 709.5, -745.0, 709.78] {
            let (a, b) = (exp(x), x.exp());
            assert!(a == b || ulps(a, b) <= 1.5, "x = {x}: {a:e} vs {b:e}");
        }
        // Every table entry: x = j ln2 / 128 hits the table with r ~ 0.
        for j in 0..N {
            let x = j as f64 * std::f64::consts::LN_2 / N as f64;
            assert!(ulps(exp(x), x.exp()) <= 1.5, "j = {j}");
            assert!(ulps(exp(-x), (-x).exp()) <= 1.5, "j = -{j}");
        }
    }
}
