//! Dense history of accepted steps for the delayed argument.
//!
//! Each accepted step end is stored as `(t, x, x'_left, x'_right)`. Between two stored points the
//! solution is the cubic Hermite interpolant through `x` and the derivatives at both ends
//! (`x'_right` of the older point, `x'_left` of the newer one), plus the segment's quartic
//! correction where the method has one (DOPRI5). The two derivatives differ only
//! where the right-hand side jumps (an input or gain change marked with
//! `Solver::mark_discontinuity`): `x` is continuous there, `x'` is not, and each segment must use
//! the derivative from its own side. The cubic Hermite interpolant has a local error
//! `O(h^4)`, matching the order 3 of the Rosenbrock method, so delayed values do not limit
//! the global order.
//!
//! Each segment also keeps its dense output in powers of `s = (t - t_start) / h`
//! ([`SegmentPolynomial`]), built once when the segment is stored: a lookup is then a
//! Horner evaluation with a stored `1/h`, with no division. The solver looks values up far
//! more often than it stores them (every stage of every step at `t - tau`, and every
//! communication point passed), and the two divisions of the Hermite form were the larger
//! part of a lookup (BENCHMARKS.md, 'Figures behind code comments'). The polynomial is derived data: it is not serialized,
//! and is rebuilt from the stored points when a history is loaded.
//!
//! Before the start time the history is the constant initial function `x(t) = x0`
//! (docs/model.md §9), held separately so that pruning never loses it.
//!
//! Lookup is a binary search (`partition_point`) on the time stamps; old points are dropped
//! once they are older than `span` behind the newest one, so memory stays bounded however long
//! the simulation runs.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One accepted step end.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct HistoryPoint<const N: usize> {
    pub t: f64,
    pub x: SVector<f64, N>,
    /// `x'` as the step ending here saw it (left limit).
    pub dx_left: SVector<f64, N>,
    /// `x'` at the start of the step leaving this point (right limit). For the newest point
    /// it is provisional until the next step starts.
    pub dx_right: SVector<f64, N>,
    /// Quartic correction of the segment ending here: the dense output on it is the cubic
    /// Hermite interpolant plus `s^2 (1 - s)^2 quartic` (`s` the fraction of the segment).
    /// Zero for steps whose method has no better dense output than the Hermite cubic
    /// (DOPRI5 has: [`super::explicit`]).
    #[serde(default = "SVector::zeros")]
    pub quartic: SVector<f64, N>,
    /// The dense output on the segment ending here, derived from the fields above and the
    /// previous point ([`History`] keeps it up to date; unused for the oldest point).
    #[serde(skip)]
    pub segment: SegmentPolynomial<N>,
}

impl<const N: usize> HistoryPoint<N> {
    /// A step end whose segment polynomial is still to be built by the history.
    pub fn new(t: f64, x: SVector<f64, N>, dx_left: SVector<f64, N>, dx_right: SVector<f64, N>, quartic: SVector<f64, N>) -> Self {
        HistoryPoint { t, x, dx_left, dx_right, quartic, segment: SegmentPolynomial::default() }
    }
}

/// The dense output of one segment `[t_start, t_start + h]` in powers of
/// `s = (t - t_start) / h`: `x = c0 + s (c1 + s (c2 + s (c3 + s c4)))`, the cubic Hermite
/// interpolant plus `s^2 (1 - s)^2 q` written out. Exact at `s = 0` (`c0` is the start
/// value); at `s = 1` it gives the end value to rounding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SegmentPolynomial<const N: usize> {
    t_start: f64,
    inverse_step: f64,
    coefficients: [SVector<f64, N>; 5],
}

impl<const N: usize> Default for SegmentPolynomial<N> {
    fn default() -> Self {
        SegmentPolynomial { t_start: 0.0, inverse_step: 0.0, coefficients: [SVector::zeros(); 5] }
    }
}

impl<const N: usize> SegmentPolynomial<N> {
    /// The segment from `left` (its right derivative) to `right` (its left derivative and
    /// quartic correction).
    fn between(left: &HistoryPoint<N>, right: &HistoryPoint<N>) -> Self {
        Self::hermite(left.t, &left.x, &left.dx_right, right.t, &right.x, &right.dx_left, &right.quartic)
    }

    /// The cubic Hermite interpolant through `(ta, xa, dxa)` and `(tb, xb, dxb)` plus
    /// `s^2 (1 - s)^2 q`.
    #[inline]
    pub(crate) fn hermite(
        ta: f64,
        xa: &SVector<f64, N>,
        dxa: &SVector<f64, N>,
        tb: f64,
        xb: &SVector<f64, N>,
        dxb: &SVector<f64, N>,
        q: &SVector<f64, N>,
    ) -> Self {
        let h = tb - ta;
        let (xa, xb, q) = (*xa, *xb, *q);
        let (slope_a, slope_b) = (dxa * h, dxb * h);
        let rise = xb - xa;
        // Hermite basis in powers of s: h00 = 1 - 3s^2 + 2s^3, h10 = s - 2s^2 + s^3,
        // h01 = 3s^2 - 2s^3, h11 = s^3 - s^2; s^2 (1 - s)^2 = s^2 - 2s^3 + s^4.
        let c2 = rise * 3.0 - slope_a * 2.0 - slope_b + q;
        let c3 = rise * -2.0 + slope_a + slope_b - q * 2.0;
        SegmentPolynomial { t_start: ta, inverse_step: 1.0 / h, coefficients: [xa, slope_a, c2, c3, q] }
    }

    #[inline(always)]
    pub(crate) fn value(&self, t: f64) -> SVector<f64, N> {
        let s = (t - self.t_start) * self.inverse_step;
        let [c0, c1, c2, c3, c4] = &self.coefficients;
        // Estrin's scheme: (c0 + c1 s) + s^2 ((c2 + c3 s) + c4 s^2), four dependent
        // operations instead of Horner's eight (a lookup is latency-bound: BENCHMARKS.md).
        let s2 = s * s;
        let mut x = *c4;
        for (((v, &b3), &b2), (&b1, &b0)) in x.iter_mut().zip(c3.iter()).zip(c2.iter()).zip(c1.iter().zip(c0.iter())) {
            *v = (b0 + b1 * s) + s2 * ((b2 + b3 * s) + *v * s2);
        }
        x
    }

    /// Component `index` of [`Self::value`] (the same operations, so the same rounding).
    #[inline]
    fn component(&self, t: f64, index: usize) -> f64 {
        let s = (t - self.t_start) * self.inverse_step;
        let [c0, c1, c2, c3, c4] = &self.coefficients;
        let s2 = s * s;
        (c0[index] + c1[index] * s) + s2 * ((c2[index] + c3[index] * s) + c4[index] * s2)
    }

    fn derivative(&self, t: f64) -> SVector<f64, N> {
        let s = (t - self.t_start) * self.inverse_step;
        let [_, c1, c2, c3, c4] = &self.coefficients;
        ((((c4 * (4.0 * s)) + c3 * 3.0) * s + c2 * 2.0) * s + c1) * self.inverse_step
    }
}

/// Where a requested time lies relative to the stored history.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Lookup<const N: usize> {
    Value(SVector<f64, N>),
    /// Older than the oldest point kept (pruned away).
    TooOld { oldest: f64 },
    /// Newer than the newest accepted point.
    TooNew { newest: f64 },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "StoredHistory<N>")]
pub(crate) struct History<const N: usize> {
    t0: f64,
    x0: SVector<f64, N>,
    points: VecDeque<HistoryPoint<N>>,
    /// How far back from the newest point values must stay available, [s].
    span: f64,
    /// Where the last lookup found its segment; not part of the state.
    #[serde(skip)]
    hint: SegmentHint,
}

/// Index of the point just after the segment of the last lookup. The delayed times of one
/// step (`t_n + c_i h - tau`, `h <= tau`) and of consecutive steps lie in the same or the
/// next segment, so most lookups check one or two segments instead of a binary search over
/// the whole span (the search was a large share of a step with the default 1 s span:
/// BENCHMARKS.md, 'Figures behind code comments').
/// An atomic (relaxed: plain loads and stores) so that the history stays `Sync` while
/// `value` takes `&self`; any value is safe, a wrong one only costs the binary search.
#[derive(Debug, Default)]
struct SegmentHint(AtomicUsize);

impl Clone for SegmentHint {
    fn clone(&self) -> Self {
        SegmentHint(AtomicUsize::new(self.0.load(Ordering::Relaxed)))
    }
}

impl PartialEq for SegmentHint {
    /// A cache: never part of what makes two histories equal.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// A history as serialized: the same fields, segment polynomials not yet built.
#[derive(Deserialize)]
struct StoredHistory<const N: usize> {
    t0: f64,
    x0: SVector<f64, N>,
    points: VecDeque<HistoryPoint<N>>,
    span: f64,
}

impl<const N: usize> From<StoredHistory<N>> for History<N> {
    fn from(stored: StoredHistory<N>) -> Self {
        let StoredHistory { t0, x0, mut points, span } = stored;
        for i in 1..points.len() {
            points[i].segment = SegmentPolynomial::between(&points[i - 1], &points[i]);
        }
        History { t0, x0, points, span, hint: SegmentHint::default() }
    }
}

impl<const N: usize> History<N> {
    /// History holding only the initial point; `x'` there is set by the first step.
    pub fn new(t0: f64, x0: SVector<f64, N>, span: f64) -> Self {
        let zero = SVector::<f64, N>::zeros();
        let mut points = VecDeque::with_capacity(64);
        // The initial function is constant, so x'(t0-) = 0.
        points.push_back(HistoryPoint::new(t0, x0, zero, zero, zero));
        History { t0, x0, points, span, hint: SegmentHint::default() }
    }

    pub fn newest(&self) -> &HistoryPoint<N> {
        self.points.back().expect("history always holds the current point")
    }

    pub fn oldest_time(&self) -> f64 {
        self.points.front().expect("history always holds the current point").t
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Sets the right derivative of the newest point (the derivative the next step starts with).
    pub fn set_newest_right_derivative(&mut self, dx: SVector<f64, N>) {
        self.points.back_mut().expect("history always holds the current point").dx_right = dx;
    }

    /// The polynomial of the segment ending at the newest point, from the points.
    fn rebuild_newest_segment(&mut self) {
        let n = self.points.len();
        if n >= 2 {
            self.points[n - 1].segment = SegmentPolynomial::between(&self.points[n - 2], &self.points[n - 1]);
        }
    }

    /// Appends an accepted step end and drops points no longer needed.
    #[inline]
    pub fn push(&mut self, point: HistoryPoint<N>) {
        debug_assert!(point.t > self.newest().t);
        let segment = SegmentPolynomial::between(self.newest(), &point);
        self.points.push_back(HistoryPoint { segment, ..point });
        // Keep the segment that contains `t_new - span`: the oldest kept point must be at or
        // before it, so drop the front while the second point is still at or before it.
        let keep_from = self.newest().t - self.span;
        let mut dropped = 0;
        while self.points.len() >= 2 && self.points[1].t <= keep_from {
            self.points.pop_front();
            dropped += 1;
        }
        let hint = self.hint.0.get_mut();
        *hint = hint.saturating_sub(dropped);
    }

    /// The solution at `t`: the initial function before `t0`, the Hermite interpolant inside.
    ///
    /// Inlined up to the two segments most lookups fall in: the newest one (a communication
    /// point the last step passed) and the one the last search found (the delayed argument
    /// `t - tau` moves forward with the steps). Everything else is [`Self::value_searched`].
    #[inline(always)]
    pub fn value(&self, t: f64) -> Lookup<N> {
        let n = self.points.len();
        let newest = self.newest();
        // The newest polynomial starts at the point before the newest, which exists when n >= 2.
        if t < newest.t && t >= newest.segment.t_start && n >= 2 {
            return Lookup::Value(newest.segment.value(t));
        }
        // The hinted segment ends at points[hint] and starts at points[hint - 1] (the oldest
        // point's polynomial is unused, hence hint >= 1).
        let hint = self.hint.0.load(Ordering::Relaxed);
        if hint >= 1 && hint < n {
            let end = &self.points[hint];
            if t >= end.segment.t_start && t < end.t {
                return Lookup::Value(end.segment.value(t));
            }
            // Once a step the delayed argument moves on into the next segment.
            if t >= end.t && hint + 1 < n {
                let next = &self.points[hint + 1];
                if t < next.t {
                    self.hint.0.store(hint + 1, Ordering::Relaxed);
                    return Lookup::Value(next.segment.value(t));
                }
            }
        }
        self.value_searched(t)
    }

    /// [`Self::value`] outside the newest and the hinted segment.
    #[inline(never)]
    fn value_searched(&self, t: f64) -> Lookup<N> {
        let newest = self.newest();
        if t <= self.t0 {
            return Lookup::Value(self.x0);
        }
        if t >= newest.t {
            return if t == newest.t { Lookup::Value(newest.x) } else { Lookup::TooNew { newest: newest.t } };
        }
        // First point strictly after t; t0 < t < newest.t, so 1 <= upper <= len - 1 unless
        // the segment containing t was pruned.
        let upper = self.segment_after(t);
        if upper == 0 {
            return Lookup::TooOld { oldest: self.oldest_time() };
        }
        Lookup::Value(self.points[upper].segment.value(t))
    }

    /// Whether `t` lies inside the newest segment (at or after its start, before the newest
    /// point): a time a reader may record now and evaluate later, as long as the history is
    /// not cut back.
    #[inline]
    pub fn newest_segment_holds(&self, t: f64) -> bool {
        let newest = self.newest();
        self.points.len() >= 2 && t >= newest.segment.t_start && t < newest.t
    }

    /// Whether every stored number is finite: a restored history must be (fuzzing
    /// fmi2DeSerializeFMUstate: a NaN right derivative of the newest point, in no segment
    /// yet, went into the segment of the next step).
    pub fn is_finite(&self) -> bool {
        let finite = |v: &SVector<f64, N>| v.iter().all(|x| x.is_finite());
        finite(&self.x0)
            && self.t0.is_finite()
            && self.points.iter().all(|p| p.t.is_finite() && finite(&p.x) && finite(&p.dx_left) && finite(&p.dx_right) && finite(&p.quartic))
    }

    /// Component `index` of [`Self::value`] at `t`, equal to it bit for bit; inside the
    /// newest segment (a communication point the last step passed) only that component is
    /// evaluated. `None` outside the stored history; `index < N`.
    #[inline]
    pub fn component(&self, t: f64, index: usize) -> Option<f64> {
        let newest = self.newest();
        if t < newest.t && t >= newest.segment.t_start && self.points.len() >= 2 {
            return Some(newest.segment.component(t, index));
        }
        self.component_elsewhere(t, index)
    }

    /// [`Self::component`] outside the newest segment: out of line, so that the common case
    /// inlines into its caller (fmi2GetReal).
    #[inline(never)]
    fn component_elsewhere(&self, t: f64, index: usize) -> Option<f64> {
        match self.value(t) {
            Lookup::Value(v) => Some(v[index]),
            Lookup::TooOld { .. } | Lookup::TooNew { .. } => None,
        }
    }
}

impl<const N: usize> History<N> {
    /// Drops the history after `t` (`t0 <= t`, within the stored span) and makes `t` the
    /// newest point, with the Hermite value and derivative of the segment that contained it
    /// (the derivative as both left and provisional right derivative). Returns the value at
    /// `t`, or `None` if `t` is outside the stored history.
    pub fn truncate_to(&mut self, t: f64) -> Option<SVector<f64, N>> {
        let newest = self.newest().t;
        if t >= newest {
            return (t == newest).then(|| self.newest().x);
        }
        let upper = self.points.partition_point(|p| p.t <= t);
        if upper == 0 {
            return None;
        }
        let left = &self.points[upper - 1];
        let point = if left.t == t {
            None
        } else {
            let right = &self.points[upper];
            let x = right.segment.value(t);
            let dx = right.segment.derivative(t);
            // The quartic restricted to [left.t, t] is again Hermite + s'^2 (1 - s')^2 q'
            // with the same leading coefficient: q' = q (h'/h)^4.
            let r = (t - left.t) / (right.t - left.t);
            let quartic = right.quartic * (r * r * r * r);
            Some(HistoryPoint::new(t, x, dx, dx, quartic))
        };
        self.points.truncate(upper);
        if let Some(point) = point {
            self.points.push_back(point);
            self.rebuild_newest_segment();
        }
        self.hint.0.store(0, Ordering::Relaxed);
        Some(self.newest().x)
    }

    /// The index of the first point strictly after `t` (`t` below the newest point's time):
    /// the hinted segment or the one after it, else a binary search.
    #[inline(always)]
    fn segment_after(&self, t: f64) -> usize {
        let n = self.points.len();
        // The newest segment: dense output at a communication point just passed.
        if n >= 2 && self.points[n - 2].t <= t {
            return n - 1;
        }
        let guess = self.hint.0.load(Ordering::Relaxed);
        let upper = if guess >= 1 && guess < n && self.points[guess - 1].t <= t {
            if t < self.points[guess].t {
                guess
            } else if guess + 1 < n && t < self.points[guess + 1].t {
                guess + 1
            } else {
                self.points.partition_point(|p| p.t <= t)
            }
        } else {
            self.points.partition_point(|p| p.t <= t)
        };
        self.hint.0.store(upper, Ordering::Relaxed);
        upper
    }
}

impl<const N: usize> History<N> {
    /// The time derivative of the solution at `t` as [`Self::value`] interpolates it: zero
    /// before `t0` (constant initial function), the derivative of the dense output inside,
    /// the left derivative at a stored point (that of the segment ending there).
    pub fn derivative(&self, t: f64) -> Lookup<N> {
        if t <= self.t0 {
            return Lookup::Value(SVector::zeros());
        }
        let newest = self.newest();
        if t >= newest.t {
            return if t == newest.t { Lookup::Value(newest.dx_left) } else { Lookup::TooNew { newest: newest.t } };
        }
        // The segment ending at `t` if `t` is a stored point (its left derivative), else the
        // one containing it: the same search as `value`, one segment back on a stored point.
        let after = self.segment_after(t);
        let upper = if after >= 1 && self.points[after - 1].t == t { after - 1 } else { after };
        if upper == 0 {
            let oldest = &self.points[0];
            return if oldest.t == t { Lookup::Value(oldest.dx_left) } else { Lookup::TooOld { oldest: oldest.t } };
        }
        Lookup::Value(self.points[upper].segment.derivative(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cubic Hermite interpolant on `[ta, tb]` through `(xa, dxa)` and `(xb, dxb)`, at `t`.
    fn hermite<const N: usize>(
        ta: f64,
        xa: &SVector<f64, N>,
        dxa: &SVector<f64, N>,
        tb: f64,
        xb: &SVector<f64, N>,
        dxb: &SVector<f64, N>,
        t: f64,
    ) -> SVector<f64, N> {
        let h = tb - ta;
        let s = (t - ta) / h;
        let s2 = s * s;
        let s3 = s2 * s;
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        xa * h00 + dxa * (h10 * h) + xb * h01 + dxb * (h11 * h)
    }

    /// Time derivative of [`hermite`] at `t`.
    fn hermite_derivative<const N: usize>(
        ta: f64,
        xa: &SVector<f64, N>,
        dxa: &SVector<f64, N>,
        tb: f64,
        xb: &SVector<f64, N>,
        dxb: &SVector<f64, N>,
        t: f64,
    ) -> SVector<f64, N> {
        let h = tb - ta;
        let s = (t - ta) / h;
        let s2 = s * s;
        let d00 = (6.0 * s2 - 6.0 * s) / h;
        let d10 = 3.0 * s2 - 4.0 * s + 1.0;
        let d01 = (-6.0 * s2 + 6.0 * s) / h;
        let d11 = 3.0 * s2 - 2.0 * s;
        xa * d00 + dxa * d10 + xb * d01 + dxb * d11
    }

    fn point(t: f64, x: f64, dx: f64) -> HistoryPoint<1> {
        let v = |a: f64| SVector::<f64, 1>::new(a);
        HistoryPoint::new(t, v(x), v(dx), v(dx), v(0.0))
    }

    fn value(h: &History<1>, t: f64) -> f64 {
        match h.value(t) {
            Lookup::Value(v) => v[0],
            other => panic!("no value at {t}: {other:?}"),
        }
    }

    #[test]
    fn hermite_reproduces_cubics_and_constant_initial_function() {
        // x = t^3 - t on points 0, 0.5, 1.25, 2 with exact derivatives 3t^2 - 1.
        let x = |t: f64| t * t * t - t;
        let dx = |t: f64| 3.0 * t * t - 1.0;
        let mut h = History::new(0.0, SVector::<f64, 1>::new(x(0.0)), 10.0);
        h.set_newest_right_derivative(SVector::<f64, 1>::new(dx(0.0)));
        for t in [0.5, 1.25, 2.0] {
            h.push(point(t, x(t), dx(t)));
        }
        for i in 0..=40 {
            let t = 0.05 * i as f64;
            assert!((value(&h, t) - x(t)).abs() < 1e-14, "t = {t}");
        }
        assert_eq!(value(&h, -3.0), x(0.0));
        assert_eq!(h.value(2.0 + 1e-9), Lookup::TooNew { newest: 2.0 });
    }

    #[test]
    fn one_component_is_the_full_value_bit_for_bit_everywhere() {
        // Three components of different polynomials, quartic corrections on, over the initial
        // function, every segment (the newest one's own path too), the points and outside.
        let x = |t: f64| SVector::<f64, 3>::new(t * t * t - t, (0.3 * t).sin(), 2.0 - t * t);
        let dx = |t: f64| SVector::<f64, 3>::new(3.0 * t * t - 1.0, 0.3 * (0.3 * t).cos(), -2.0 * t);
        let mut h = History::new(0.0, x(0.0), 1.0);
        h.set_newest_right_derivative(dx(0.0));
        for (k, t) in [0.3, 0.7, 1.2, 1.6, 2.5].into_iter().enumerate() {
            h.push(HistoryPoint::new(t, x(t), dx(t), dx(t), SVector::<f64, 3>::repeat(0.01 * (k as f64 + 1.0))));
        }
        for i in -5..=270 {
            let t = 0.01 * i as f64 + 1e-4;
            for index in 0..3 {
                let expected = match h.value(t) {
                    Lookup::Value(v) => Some(v[index]),
                    _ => None,
                };
                let got = h.component(t, index);
                assert_eq!(got.map(f64::to_bits), expected.map(f64::to_bits), "t = {t}, component {index}");
            }
        }
        // Pruned (span 1 s before 2.5) and beyond the newest point: no value.
        assert_eq!(h.component(0.5, 1), None);
        assert_eq!(h.component(2.6, 0), None);
        assert_eq!(h.component(2.5, 2), Some(x(2.5)[2]));
    }

    #[test]
    fn truncation_ends_the_history_at_the_dense_output() {
        // A cubic is reproduced exactly: the truncated point carries its value and slope.
        let x = |t: f64| 2.0 * t * t * t - t * t + 0.5;
        let dx = |t: f64| 6.0 * t * t - 2.0 * t;
        let mut h = History::new(0.0, SVector::<f64, 1>::new(x(0.0)), 10.0);
        h.set_newest_right_derivative(SVector::<f64, 1>::new(dx(0.0)));
        for t in [0.4, 0.9, 1.5] {
            h.push(point(t, x(t), dx(t)));
        }
        let cut = 0.7;
        let v = h.truncate_to(cut).expect("inside the history")[0];
        assert!((v - x(cut)).abs() < 1e-14);
        assert_eq!(h.len(), 3);
        let newest = h.newest();
        assert_eq!(newest.t, cut);
        assert!((newest.dx_left[0] - dx(cut)).abs() < 1e-13);
        assert!((value(&h, 0.55) - x(0.55)).abs() < 1e-14);
        assert_eq!(h.value(0.8), Lookup::TooNew { newest: cut });
        // On a stored point nothing is interpolated; before the span there is nothing.
        assert_eq!(h.truncate_to(0.4).map(|v| v[0]), Some(x(0.4)));
        assert_eq!(h.len(), 2);
        assert_eq!(h.truncate_to(-1.0), None);
    }

    #[test]
    fn pruning_keeps_the_span_and_bounds_memory() {
        let mut h = History::new(0.0, SVector::<f64, 1>::new(1.0), 0.1);
        for k in 1..=100_000 {
            let t = k as f64 * 1e-3;
            h.push(point(t, t.sin(), t.cos()));
        }
        assert!(h.len() <= 102, "{} points kept", h.len());
        let newest = h.newest().t;
        assert!(h.oldest_time() <= newest - 0.1);
        assert!((value(&h, newest - 0.1) - (newest - 0.1).sin()).abs() < 1e-12);
        assert!(matches!(h.value(newest - 0.2), Lookup::TooOld { .. }));
    }

    #[test]
    fn segment_polynomial_is_the_hermite_interpolant_plus_the_quartic() {
        // Arbitrary ends, slopes and quartic per component, on a short and a long segment:
        // the power form agrees with the Hermite basis form to rounding, value and slope.
        let v3 = |a: f64, b: f64, c: f64| SVector::<f64, 3>::new(a, b, c);
        for (ta, tb) in [(0.3, 0.3 + 2.5e-4), (-1.0, 0.75)] {
            let h = tb - ta;
            let left = HistoryPoint::new(ta, v3(0.2, -1.5, 3.0), v3(9.0, 0.4, -2.0), v3(7.0, 0.5, -2.5), v3(0.0, 0.0, 0.0));
            let right = HistoryPoint::new(tb, v3(0.2 + 3.0 * h, -1.4, 2.0), v3(1.0, -0.3, 4.0), v3(1.0, -0.3, 4.0), v3(0.05, -2.0, 0.7));
            let segment = SegmentPolynomial::between(&left, &right);
            for i in 0..=20 {
                let t = ta + h * i as f64 / 20.0;
                let s = (t - ta) / h;
                let w = s * (1.0 - s);
                let expected = hermite(ta, &left.x, &left.dx_right, tb, &right.x, &right.dx_left, t) + right.quartic * (w * w);
                let expected_slope = hermite_derivative(ta, &left.x, &left.dx_right, tb, &right.x, &right.dx_left, t)
                    + right.quartic * (2.0 * w * (1.0 - 2.0 * s) / h);
                let (value, slope) = (segment.value(t), segment.derivative(t));
                for k in 0..3 {
                    assert!((value[k] - expected[k]).abs() <= 1e-14 * (1.0 + expected[k].abs()), "value {k} at s = {s}");
                    // Differentiating an interpolant divides the rounding of the values by h.
                    let rounding = 1e-14 * (1.0 + expected_slope[k].abs() + 3.0 / h);
                    assert!((slope[k] - expected_slope[k]).abs() <= rounding, "slope {k} at s = {s}: {} vs {}", slope[k], expected_slope[k]);
                }
            }
            // The start value exactly; the end value and both end slopes (the derivative from
            // each point's own side) to rounding.
            assert_eq!(segment.value(ta), left.x);
            assert!((segment.value(tb) - right.x).amax() < 1e-14);
            assert!((segment.derivative(ta) - left.dx_right).amax() < 1e-14 * (10.0 + 3.0 / h));
            assert!((segment.derivative(tb) - right.dx_left).amax() < 1e-14 * (10.0 + 3.0 / h));
        }
    }

    #[test]
    fn a_loaded_history_rebuilds_its_segments() {
        let x = |t: f64| (3.0 * t).sin();
        let dx = |t: f64| 3.0 * (3.0 * t).cos();
        let mut h = History::new(0.0, SVector::<f64, 1>::new(x(0.0)), 10.0);
        h.set_newest_right_derivative(SVector::<f64, 1>::new(dx(0.0)));
        for t in [0.1, 0.25, 0.3, 0.5] {
            let v = |a: f64| SVector::<f64, 1>::new(a);
            h.push(HistoryPoint::new(t, v(x(t)), v(dx(t)), v(dx(t)), v(t * 1e-3)));
        }
        let json = serde_json::to_string(&h).expect("serializes");
        assert!(!json.contains("segment"), "derived data stays out of the stored form: {json}");
        let loaded: History<1> = serde_json::from_str(&json).expect("loads");
        assert_eq!(loaded, h);
        for i in 0..=50 {
            let t = 0.01 * i as f64;
            assert_eq!(value(&loaded, t), value(&h, t), "t = {t}");
        }
    }

    /// The value at `t` by a linear scan for the segment, with no hint: what every lookup
    /// must return bit for bit whatever the hint holds.
    fn scanned_value(h: &History<1>, t: f64) -> Lookup<1> {
        let newest = h.newest();
        if t <= h.t0 {
            return Lookup::Value(h.x0);
        }
        if t >= newest.t {
            return if t == newest.t { Lookup::Value(newest.x) } else { Lookup::TooNew { newest: newest.t } };
        }
        match h.points.iter().position(|p| p.t > t) {
            Some(0) | None => Lookup::TooOld { oldest: h.oldest_time() },
            Some(upper) => Lookup::Value(h.points[upper].segment.value(t)),
        }
    }

    #[test]
    fn hinted_lookups_agree_with_a_scan_forward_backward_and_after_truncation() {
        // Uneven steps (a pseudo-random sequence), a span that prunes, a quartic per segment.
        let x = |t: f64| (2.0 * t).sin() + 0.3 * t;
        let dx = |t: f64| 2.0 * (2.0 * t).cos() + 0.3;
        let v = |a: f64| SVector::<f64, 1>::new(a);
        let mut h = History::new(0.25, v(x(0.25)), 0.3);
        h.set_newest_right_derivative(v(dx(0.25)));
        let mut state = 12345u64;
        let mut uniform = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut t = 0.25;
        let check = |h: &History<1>, t: f64| {
            assert_eq!(h.value(t), scanned_value(h, t), "t = {t}");
        };
        for step in 0..400 {
            t += 0.002 + 0.02 * uniform();
            h.push(HistoryPoint::new(t, v(x(t)), v(dx(t)), v(dx(t)), v(1e-4 * uniform())));
            // The lookups a step makes (forward, a delay behind), one at a random time in the
            // kept span (hint far off), stored points exactly, and outside on both sides.
            let tau = 0.1;
            for c in [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0] {
                check(&h, t - tau + c * 0.01);
            }
            check(&h, h.oldest_time() + (t - h.oldest_time()) * uniform());
            check(&h, h.points[h.len() / 2].t);
            check(&h, h.oldest_time() - 1e-3);
            check(&h, t + 1e-3);
            check(&h, 0.25);
            check(&h, -1.0);
            // Now and then back in time: truncated (rollback), then lookups before and after
            // the cut, backwards from the newest.
            if step % 37 == 36 {
                let cut = t - 0.05 * uniform();
                h.truncate_to(cut).expect("inside the history");
                t = cut;
                for k in 0..20 {
                    check(&h, t - 0.01 * k as f64);
                }
            }
        }
        // And a loaded history (its hint starts afresh).
        let loaded: History<1> = serde_json::from_str(&serde_json::to_string(&h).expect("serializes")).expect("loads");
        for k in 0..50 {
            let s = loaded.oldest_time() + (t - loaded.oldest_time()) * k as f64 / 49.0;
            assert_eq!(loaded.value(s), scanned_value(&h, s), "loaded, t = {s}");
        }
    }

    #[test]
    fn the_derivative_at_a_stored_point_is_its_left_one() {
        // x' jumps at t = 1 (an input change): 1 before, -2 after, x continuous.
        let v = |a: f64| SVector::<f64, 1>::new(a);
        let mut h = History::new(0.0, v(0.0), 10.0);
        h.set_newest_right_derivative(v(1.0));
        h.push(HistoryPoint::new(0.5, v(0.5), v(1.0), v(1.0), v(0.0)));
        h.push(HistoryPoint::new(1.0, v(1.0), v(1.0), v(-2.0), v(0.0)));
        h.push(HistoryPoint::new(1.5, v(0.0), v(-2.0), v(-2.0), v(0.0)));
        let slope = |t: f64| match h.derivative(t) {
            Lookup::Value(d) => d[0],
            other => panic!("no derivative at {t}: {other:?}"),
        };
        for _ in 0..2 {
            // Twice: the second time the search starts from the hint the first one left.
            assert!((slope(1.0) - 1.0).abs() < 1e-12, "left derivative at the jump");
            assert!((slope(1.0 + 1e-9) + 2.0).abs() < 1e-6, "right after the jump");
            assert!((slope(0.75) - 1.0).abs() < 1e-12);
            assert!((slope(0.5) - 1.0).abs() < 1e-12);
            assert_eq!(slope(0.0), 0.0, "the constant initial function's");
        }
        assert_eq!(h.derivative(2.0), Lookup::TooNew { newest: 1.5 });
    }
}
