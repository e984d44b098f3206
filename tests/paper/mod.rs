//! The characteristic roots the paper publishes, written once for the tests of every crate
//! (`#[path = ".../tests/paper/mod.rs"] mod paper;`). Each is a (re [1/s], im [rad/s]) pair
//! of the rightmost roots at u = 0.1, kf = 0, tau = 50 ms.
#![allow(dead_code)]

/// kp = 50 1/m, kv = 10 s/m (Sect. 2.3): -1.4559 +- 4.5393j, a damped sway of 1.38 s.
pub const ROOT_KP50_KV10: (f64, f64) = (-1.4559, 4.5393);

/// kp = 1000 1/m, kv = 10 s/m, far beyond the Hopf curve: 6.8791 +- 12.3115j (Appendix C
/// prints DDE-BIFTOOL's 6.88 +- 12.31j).
pub const ROOT_KP1000_KV10: (f64, f64) = (6.8791, 12.3115);

/// The digits the roots are given to.
pub const DIGITS: f64 = 1e-4;
