//! Derivative breaking points of a constant-delay DDE.
//!
//! A jump in `x'` at a time `s` (the start time, where the constant initial function meets the
//! solution, or an input/gain change marked by the caller) reappears one order smoother at
//! `s + tau`, `s + 2 tau`, ... because the delayed argument carries it forward: at `s + k tau`
//! the jump is in `x^(k+1)`. A step across a jump in `x^(m)` has local error `O(h^m)`, which
//! is harmless once `m >= p + 1` for a method of order `p` (one step's error of the method's
//! own local order). So the integrator steps exactly onto `s + k tau` for `k = 0..=4`: what
//! DOPRI5 (p = 5) needs, and more than ROS34PW2 (p = 3) does. Only `k = 0` (a source) restarts
//! the method (new `f`, new Jacobian); the other breaking points are landed on and stepped
//! from without a restart.
//!
//! (The stance model: a torque switch at `s` jumps `omega'`; at `s + tau` the delayed
//! `omega` has a kink, so the excitation does and `a''` jumps; and so on. In the benchmark's
//! pseudo-random torque, held for exactly `tau`, every `s + k tau` is a later switch anyway.) The breaking points are generated from the small sorted list of sources
//! with the delay of the step being taken, so a system whose delay changes between calls is
//! still handled.

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// How many multiples of the delay past a source are breaking points: `explicit::ORDER - 1`
/// (the jump at `s + k tau` is in `x^(k+1)`; see the module comment).
pub(crate) const ORDERS_TRACKED: u32 = super::explicit::ORDER - 1;

/// Upper bound on remembered sources; at that size the oldest is dropped (memory stays
/// bounded if a caller marks a discontinuity at every communication point).
const MAX_SOURCES: usize = 256;

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct Breakpoints {
    /// Times of derivative jumps, ascending.
    sources: VecDeque<f64>,
    /// The last answer of [`Self::next_after`]: valid for later times before it, the same
    /// delay and the same sources (every step asks; the search is over every source and
    /// multiple of the delay, a few percent of a step: BENCHMARKS.md, 'Figures behind code
    /// comments').
    #[serde(skip)]
    last_answer: Option<CachedNext>,
}

#[derive(Clone, Copy, Debug)]
struct CachedNext {
    /// `t + tol` of the question.
    after: f64,
    tau: f64,
    next: Option<Next>,
}

/// Equal sources make equal breaking points (the cache is not part of the value).
impl PartialEq for Breakpoints {
    fn eq(&self, other: &Self) -> bool {
        self.sources == other.sources
    }
}

/// The next breaking point ahead and whether it is a source itself (`k = 0`), where the
/// right-hand side jumps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Next {
    pub time: f64,
    pub is_source: bool,
}

impl Breakpoints {
    pub fn add(&mut self, s: f64) {
        let at = self.sources.partition_point(|&v| v < s);
        if self.sources.get(at) == Some(&s) {
            return;
        }
        self.sources.insert(at, s);
        if self.sources.len() > MAX_SOURCES {
            self.sources.pop_front();
        }
        self.last_answer = None;
    }

    /// The first breaking point `s + k tau` strictly after `t + tol`.
    pub fn next_after(&mut self, t: f64, tau: f64, tol: f64) -> Option<Next> {
        // No breaking point lies in (c.after, next): asked again from any point in
        // [c.after, next) the answer is the same.
        let after = t + tol;
        if let Some(c) = self.last_answer {
            if c.tau == tau && after >= c.after && c.next.map_or(true, |n| n.time > after) {
                return c.next;
            }
        }
        let next = self.search_after(t, tau, tol);
        self.last_answer = Some(CachedNext { after, tau, next });
        next
    }

    fn search_after(&self, t: f64, tau: f64, tol: f64) -> Option<Next> {
        let k_max = if tau > 0.0 { ORDERS_TRACKED } else { 0 };
        let mut best: Option<Next> = None;
        for &s in &self.sources {
            for k in 0..=k_max {
                let b = s + k as f64 * tau;
                if b > t + tol {
                    if best.map_or(true, |n| b < n.time) {
                        best = Some(Next { time: b, is_source: k == 0 });
                    }
                    break; // larger k only later for this source
                }
            }
        }
        best
    }

    /// Forgets sources whose last breaking point lies behind `t`.
    pub fn prune(&mut self, t: f64, tau: f64) {
        let reach = ORDERS_TRACKED as f64 * tau;
        while let Some(&s) = self.sources.front() {
            if s + reach < t {
                self.sources.pop_front();
            } else {
                break;
            }
        }
    }

    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.sources.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_breaking_point_over_several_sources() {
        let mut b = Breakpoints::default();
        b.add(0.0);
        b.add(0.13);
        let tau = 0.1;
        let mut t = 0.0;
        let mut seen = Vec::new();
        while let Some(n) = b.next_after(t, tau, 1e-15) {
            seen.push(n.time);
            t = n.time;
        }
        let expected = [0.1, 0.13, 0.2, 0.23, 0.3, 0.33, 0.4, 0.43, 0.53];
        assert_eq!(seen.len(), expected.len(), "{seen:?}");
        for (s, e) in seen.iter().zip(expected) {
            assert!((s - e).abs() < 1e-15, "{seen:?}");
        }
        // The cached answers are those of a fresh search, also after going back in time and
        // after a new source.
        let mut fresh = b.clone();
        for (t, add) in [(0.05, None), (0.11, None), (0.12, None), (0.02, None), (0.125, Some(0.15)), (0.14, None), (0.16, None)] {
            if let Some(s) = add {
                b.add(s);
                fresh.add(s);
            }
            fresh.last_answer = None;
            assert_eq!(b.next_after(t, tau, 1e-15), fresh.next_after(t, tau, 1e-15), "t = {t}");
        }
        b.prune(0.45, tau);
        assert_eq!(b.len(), 2);
        b.prune(0.6, tau);
        assert_eq!(b.len(), 0);
    }
}
