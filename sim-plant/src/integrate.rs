//! Fixed-step explicit integrators over stack vectors.
//!
//! Classical fourth-order Runge–Kutta (RK4): for `x' = f(t, x)`,
//! `k1 = f(t, x)`, `k2 = f(t + h/2, x + h/2 k1)`, `k3 = f(t + h/2, x + h/2 k2)`,
//! `k4 = f(t + h, x + h k3)`, `x(t + h) = x + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
//! Global error O(h⁴). `SVector` lives on the stack, so a step allocates nothing.
//! Hand-written because it is twelve lines and the plant needs a fixed arithmetic
//! order (the multi-process replay is compared to this to 1e-9); ODE crates pull in
//! adaptive machinery we do not want in a lockstep loop.

use nalgebra::SVector;

/// One classical RK4 step of size `h_s` from `(t_s, x)`; returns `x(t_s + h_s)`.
///
/// `f(t, x)` returns the derivative `dx/dt`. The arithmetic order is fixed so that two
/// callers with the same inputs get bit-identical results.
#[inline]
pub fn rk4_step<const N: usize, F>(mut f: F, t_s: f64, x: &SVector<f64, N>, h_s: f64) -> SVector<f64, N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let half = 0.5 * h_s;
    let k1 = f(t_s, x);
    let k2 = f(t_s + half, &(x + k1 * half));
    let k3 = f(t_s + half, &(x + k2 * half));
    let k4 = f(t_s + h_s, &(x + k3 * h_s));
    x + (k1 + (k2 + k3) * 2.0 + k4) * (h_s / 6.0)
}

/// Integrate `n_steps` RK4 steps of size `h_s` from `(t0_s, x0)`; returns the final state.
pub fn rk4_integrate<const N: usize, F>(mut f: F, t0_s: f64, x0: &SVector<f64, N>, h_s: f64, n_steps: usize) -> SVector<f64, N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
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
    }

    #[test]
    fn rk4_is_exact_for_cubic_in_time() {
        // x' = 3t² → x = t³; RK4 integrates polynomials of degree ≤ 3 in t exactly.
        let x = rk4_integrate(|t, _: &Vector1<f64>| Vector1::new(3.0 * t * t), 0.0, &Vector1::new(0.0), 0.25, 8);
        assert!((x[0] - 8.0).abs() < 1e-12, "x(2) = {}", x[0]);
    }
}
