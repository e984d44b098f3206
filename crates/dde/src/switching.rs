//! Method switching in [`Method::Auto`]: DOPRI5's stiffness indicator `h rho` votes for
//! the Rosenbrock method, the spectral radius of `W` for DOPRI5 (the module doc of the
//! crate says when and why), and which method, order and embedded order are in force.

use crate::{explicit, rosenbrock, Method, Solver};
use serde::{Deserialize, Serialize};

/// Auto mode: DOPRI5 hands over to the Rosenbrock method after this many consecutive steps
/// with `h rho` above [`STIFF_H_RHO`] (its step set by stability, not accuracy) ... At the
/// stability limit the controller makes `h rho` oscillate around the boundary, and a
/// threshold at 0.9 of it missed whole stiff stretches of a clonus cycle depending on the
/// last ulp of an input time (10 s clonus push: 5,443 or 6,882 steps; at 0.6: 3,746 or
/// 3,740). At the reference gains DOPRI5's steps have `h rho ~ 0.5-0.7`.
const STIFF_VOTES: u32 = 3;
const STIFF_H_RHO: f64 = 0.6 * explicit::STABILITY_BOUNDARY;
/// ... and the Rosenbrock method back to DOPRI5 after this many steps whose size DOPRI5
/// could take stably with a margin (`h rho(W) <` [`NONSTIFF_H_RHO`]).
const NONSTIFF_VOTES: u32 = 10;
const NONSTIFF_H_RHO: f64 = 0.3 * explicit::STABILITY_BOUNDARY;

/// Which method is in use in auto mode and the votes towards the other. Serialized in this
/// order, as three consecutive fields of the solver were before (the FMU state blob).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct MethodSwitch {
    /// In [`Method::Auto`]: the Rosenbrock method is in use (the problem was found stiff).
    pub stiff_mode: bool,
    /// Consecutive steps the current method found the other one preferable.
    pub switch_votes: u32,
    /// Spectral radius estimate of `W` (set with each Jacobian in auto mode).
    pub w_radius: f64,
}

impl<const N: usize> Solver<N> {
    /// Whether DOPRI5 takes the next step.
    pub(crate) fn explicit_active(&self) -> bool {
        match self.options.method {
            Method::Rosenbrock => false,
            Method::Explicit => true,
            Method::Auto => !self.switching.stiff_mode,
        }
    }

    pub(crate) fn order(&self) -> u32 {
        if self.explicit_active() { explicit::ORDER } else { rosenbrock::ORDER }
    }

    pub(crate) fn embedded_order(&self) -> u32 {
        if self.explicit_active() { explicit::ORDER_EMBEDDED } else { rosenbrock::ORDER_EMBEDDED }
    }

    /// After a DOPRI5 attempt in auto mode with stiffness indicator `h_rho`: counts the
    /// steps limited by stability and hands over to the Rosenbrock method after
    /// `STIFF_VOTES` in a row (a rejected attempt at the limit counts too). Returns whether
    /// it switched.
    pub(crate) fn vote_explicit(&mut self, h_rho: f64, rejected: bool) -> bool {
        if self.options.method != Method::Auto {
            return false;
        }
        if h_rho > STIFF_H_RHO {
            self.switching.switch_votes += 1;
        } else if !rejected {
            self.switching.switch_votes = 0;
        }
        if self.switching.switch_votes >= STIFF_VOTES {
            self.switching.stiff_mode = true;
            self.switching.switch_votes = 0;
            self.control.err_last = 1.0;
            self.control.rejected_last = false;
            self.drop_jacobian();
            return true;
        }
        false
    }

    /// After an accepted Rosenbrock step in auto mode: hands back to DOPRI5 once the
    /// proposed steps lie well inside its stability region for `NONSTIFF_VOTES` steps.
    pub(crate) fn vote_rosenbrock(&mut self) {
        if self.options.method != Method::Auto || !self.switching.stiff_mode {
            return;
        }
        let h = self.control.h_next.unwrap_or(self.control.h_last);
        if h * self.switching.w_radius < NONSTIFF_H_RHO {
            self.switching.switch_votes += 1;
        } else {
            self.switching.switch_votes = 0;
        }
        if self.switching.switch_votes >= NONSTIFF_VOTES {
            self.switching.stiff_mode = false;
            self.switching.switch_votes = 0;
            self.control.err_last = 1.0;
        }
    }
}
