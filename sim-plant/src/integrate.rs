//! The one fixed-step explicit integrator of the workspace, over stack vectors.
//!
//! Classical fourth-order Runge–Kutta (RK4): for `x' = f(t, x)`,
//! `k1 = f(t, x)`, `k2 = f(t + h/2, x + h/2 k1)`, `k3 = f(t + h/2, x + h/2 k2)`,
//! `k4 = f(t + h, x + h k3)`, `x(t + h) = x + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
//! Global error O(h⁴). The state is any [`OdeState`]: a `[f64; N]` (hopper, AMASC, the CPG's
//! phases) or an nalgebra `SVector` (SEA, virtual leg, identification); both live on the stack, so a
//! step allocates nothing. Hand-written because it is a dozen lines and the plants need a fixed
//! arithmetic order (lockstep bags are compared bit for bit, the multi-process replay to 1e-9); ODE
//! crates pull in adaptive machinery we do not want in a lockstep loop.

use nalgebra::SVector;

/// A state vector RK4 can step. The two operations fix the arithmetic, so two callers with the same
/// inputs get bit-identical results.
pub trait OdeState: Copy {
    /// `self + h k`.
    fn axpy(&self, h: f64, k: &Self) -> Self;
    /// `self + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
    fn rk4_update(&self, h: f64, k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self;
}

/// Per element, left to right: `x + h/6 · (((k1 + 2 k2) + 2 k3) + k4)`.
impl<const N: usize> OdeState for [f64; N] {
    #[inline]
    fn axpy(&self, h: f64, k: &Self) -> Self {
        let mut out = *self;
        for i in 0..N {
            out[i] += h * k[i];
        }
        out
    }
    #[inline]
    fn rk4_update(&self, h: f64, k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self {
        let mut out = *self;
        for i in 0..N {
            out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out
    }
}

/// nalgebra's vector arithmetic, summing the middle stages first: `x + ((k1 + 2 (k2 + k3)) + k4) · h/6`.
/// The weights are the classical ones; the grouping differs from the arrays' only in rounding and is
/// kept so the SEA and virtual-leg runs (and their recorded bags) stay bit for bit what they were.
impl<const N: usize> OdeState for SVector<f64, N> {
    #[inline]
    fn axpy(&self, h: f64, k: &Self) -> Self {
        self + k * h
    }
    #[inline]
    fn rk4_update(&self, h: f64, k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self {
        self + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
    }
}

/// One classical RK4 step of size `h_s` from `(t_s, x)`; returns `x(t_s + h_s)`.
///
/// `f(t, x)` returns the derivative `dx/dt`; it is called at `t_s`, `t_s + h_s/2` (twice) and
/// `t_s + h_s`, in that order.
#[inline]
pub fn rk4_step<S, F>(mut f: F, t_s: f64, x: &S, h_s: f64) -> S
where
    S: OdeState,
    F: FnMut(f64, &S) -> S,
{
    let half = 0.5 * h_s;
    let k1 = f(t_s, x);
    let k2 = f(t_s + half, &x.axpy(half, &k1));
    let k3 = f(t_s + half, &x.axpy(half, &k2));
    let k4 = f(t_s + h_s, &x.axpy(h_s, &k3));
    x.rk4_update(h_s, &k1, &k2, &k3, &k4)
}

/// Integrate `n_steps` RK4 steps of size `h_s` from `(t0_s, x0)`; returns the final state.
pub fn rk4_integrate<S, F>(mut f: F, t0_s: f64, x0: &S, h_s: f64, n_steps: usize) -> S
where
    S: OdeState,
    F: FnMut(f64, &S) -> S,
{
    let mut x = *x0;
    for k in 0..n_steps {
        // t from k·h, not accumulated, so long runs do not drift.
        x = rk4_step(&mut f, t0_s + k as f64 * h_s, &x, h_s);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    #[test]
    fn rk4_exponential_decay_matches_closed_form() {
        // x' = -x, x(0) = 1 → x(1) = e^-1.
        let x = rk4_integrate(|_, x: &Vector1<f64>| -x, 0.0, &Vector1::new(1.0), 0.01, 100);
        assert!((x[0] - (-1.0f64).exp()).abs() < 1e-9, "x(1) = {}", x[0]);
        let x = rk4_integrate(|_, x: &[f64; 1]| [-x[0]], 0.0, &[1.0], 0.01, 100);
        assert!((x[0] - (-1.0f64).exp()).abs() < 1e-9, "x(1) = {}", x[0]);
    }

    #[test]
    fn rk4_is_exact_for_cubic_in_time() {
        // x' = 3t² → x = t³; RK4 integrates polynomials of degree ≤ 3 in t exactly.
        let x = rk4_integrate(|t, _: &Vector1<f64>| Vector1::new(3.0 * t * t), 0.0, &Vector1::new(0.0), 0.25, 8);
        assert!((x[0] - 8.0).abs() < 1e-12, "x(2) = {}", x[0]);
        let x = rk4_integrate(|t, _: &[f64; 1]| [3.0 * t * t], 0.0, &[0.0], 0.25, 8);
        assert!((x[0] - 8.0).abs() < 1e-12, "x(2) = {}", x[0]);
    }

    /// The harmonic oscillator x'' = −x over one step h: RK4's amplification matrix is the Taylor
    /// series of e^{Ah} to 4th order, so from (1, 0) one step gives
    /// (1 − h²/2 + h⁴/24, −h + h³/6), for either state type.
    #[test]
    fn one_step_is_the_fourth_order_taylor_map() {
        let h: f64 = 0.1;
        let want = [1.0 - h * h / 2.0 + h.powi(4) / 24.0, -h + h.powi(3) / 6.0];
        let a = rk4_step(|_, x: &[f64; 2]| [x[1], -x[0]], 0.0, &[1.0, 0.0], h);
        let v = rk4_step(|_, x: &nalgebra::Vector2<f64>| nalgebra::Vector2::new(x[1], -x[0]), 0.0, &nalgebra::Vector2::new(1.0, 0.0), h);
        for i in 0..2 {
            assert!((a[i] - want[i]).abs() < 1e-16, "{i}: {} vs {}", a[i], want[i]);
            assert!((v[i] - want[i]).abs() < 1e-16, "{i}: {} vs {}", v[i], want[i]);
        }
    }

    #[test]
    fn stages_are_called_at_t_t_half_t_half_and_t_plus_h() {
        let mut ts = Vec::new();
        rk4_step(
            |t, x: &[f64; 1]| {
                ts.push(t);
                *x
            },
            1.0,
            &[0.0],
            0.5,
        );
        assert_eq!(ts, [1.0, 1.25, 1.25, 1.5]);
    }
}
