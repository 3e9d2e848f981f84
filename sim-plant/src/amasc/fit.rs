//! Static compliance characterisation, seed 001 §4.1, Figs. 8–12.
//!
//! * [`LoadCellExperiment`]: the simulated bench test — at each pretension `x3` the set point is
//!   cycled `0 → +Δx_max → −Δx_max → 0` and the leg force `F_eff` is read with Gaussian noise and,
//!   optionally, the pretension friction of Fig. 11 (`±c x3`, sign = direction of travel).
//! * Three least-squares fits (nalgebra SVD, columns normalised):
//!   - [`ThreeTermFit`]: `F_eff = a0 Δx + a1 x3 Δx + a2 x3² Δx` (the §4.1 3-term polynomial), so
//!     `K_eff(x3) = a0 + a1 x3 + a2 x3²`, inverted in closed form by
//!     [`ThreeTermFit::pretension_for_stiffness`];
//!   - [`Poly14Fit`]: all monomials `x3^i Δx^j` with `1 ≤ i + j ≤ 4` — 14 terms. The paper gives only
//!     the count; the full quartic without its constant is our reading;
//!   - [`PulleyFit`]: eq. (11), `F_eff = Σ a_n (H Iⁿ − J Lⁿ)` with `H = G'(x3+Δx)`, `I = G(x3+Δx)`,
//!     `J = G'(x3−Δx)`, `L = G(x3−Δx)` (zero when that cable is slack), i.e. a polynomial `F_y` of the
//!     plate passed through the exact Table 2 pulleys. Degree 1 (`a0 + a1 y`) is the paper's "simple
//!     linear fit". Its stiffness at `Δx = 0` is `K(x3) = 2 F_z'(x3)`, increasing in `x3` for
//!     `a_n ≥ 0`, and is inverted numerically (bisection, then Newton) by
//!     [`PulleyFit::pretension_for_stiffness`].

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::pulley::{CableSpring, PulleyGeometry};

/// Errors of the characterisation operations.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    /// An experiment or fit parameter is out of its domain.
    #[error("{name} is invalid: {value}")]
    BadParameter {
        /// Field name.
        name: &'static str,
        /// Offending value.
        value: f64,
    },
    /// Fewer samples than unknowns.
    #[error("{samples} samples cannot determine {unknowns} coefficients")]
    TooFewSamples {
        /// Samples given.
        samples: usize,
        /// Coefficients sought.
        unknowns: usize,
    },
    /// The SVD solve failed (singular design matrix).
    #[error("least squares failed: {0}")]
    Solve(&'static str),
    /// The experiment drives a cable beyond the pulley domain.
    #[error("cable extension {z_m} m beyond the pulley limit {max_m} m")]
    CableOverTravel {
        /// Extension, m.
        z_m: f64,
        /// Limit, m.
        max_m: f64,
    },
    /// The requested stiffness is not reached inside the pretension range.
    #[error("stiffness {requested_n_per_m} N/m outside [{min_n_per_m}, {max_n_per_m}] N/m reachable in the pretension range")]
    StiffnessOutOfRange {
        /// `K*`, N/m.
        requested_n_per_m: f64,
        /// `K_eff` at the lower pretension bound, N/m.
        min_n_per_m: f64,
        /// `K_eff` at the upper pretension bound, N/m.
        max_n_per_m: f64,
    },
}

/// One load-cell reading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadCellSample {
    /// `x3`, m.
    pub pretension_m: f64,
    /// `Δx`, m.
    pub deflection_m: f64,
    /// Measured `F_eff`, N.
    pub force_n: f64,
    /// Direction of travel of `Δx` at this reading (+1 loading toward +Δx, −1 toward −Δx).
    pub direction: i8,
}

/// The §4.1 experiment (defaults: our reading of seed 000 Fig. 6 — pretension up to 0.12 m,
/// deflection ±0.06 m, forces up to ~150 N).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadCellExperiment {
    /// Lowest pretension, m.
    pub pretension_min_m: f64,
    /// Highest pretension, m.
    pub pretension_max_m: f64,
    /// Number of pretension settings (≥ 2).
    pub pretension_steps: usize,
    /// Largest deflection `|Δx|` of the cycle, m.
    pub deflection_max_m: f64,
    /// Set-point increment along the cycle, m.
    pub deflection_step_m: f64,
    /// Load-cell noise standard deviation, N.
    pub noise_std_n: f64,
    /// Add the pretension friction `±c x3` (direction of travel).
    pub hysteresis: bool,
    /// `c`, N/m (default 75, as [`super::model::PretensionFriction`]).
    pub force_per_pretension_n_per_m: f64,
    /// RNG seed (ChaCha8).
    pub seed: u64,
}

impl Default for LoadCellExperiment {
    fn default() -> Self {
        Self {
            pretension_min_m: 0.0,
            pretension_max_m: 0.12,
            pretension_steps: 13,
            deflection_max_m: 0.06,
            deflection_step_m: 0.005,
            noise_std_n: 0.5,
            hysteresis: false,
            force_per_pretension_n_per_m: 75.0,
            seed: 1,
        }
    }
}

impl LoadCellExperiment {
    /// Run the experiment on `spring`.
    pub fn run(&self, spring: &CableSpring) -> Result<Vec<LoadCellSample>, FitError> {
        let checks = [
            ("pretension_min_m", self.pretension_min_m, self.pretension_min_m >= 0.0),
            ("pretension_max_m", self.pretension_max_m, self.pretension_max_m > self.pretension_min_m),
            ("pretension_steps", self.pretension_steps as f64, self.pretension_steps >= 2),
            ("deflection_max_m", self.deflection_max_m, self.deflection_max_m > 0.0),
            ("deflection_step_m", self.deflection_step_m, self.deflection_step_m > 0.0 && self.deflection_step_m <= self.deflection_max_m),
            ("noise_std_n", self.noise_std_n, self.noise_std_n >= 0.0),
            ("force_per_pretension_n_per_m", self.force_per_pretension_n_per_m, self.force_per_pretension_n_per_m >= 0.0),
        ];
        for (name, value, ok) in checks {
            if !(ok && value.is_finite()) {
                return Err(FitError::BadParameter { name, value });
            }
        }
        let z_m = self.pretension_max_m + self.deflection_max_m;
        let max_m = spring.max_cable_extension_m();
        if z_m >= max_m {
            return Err(FitError::CableOverTravel { z_m, max_m });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let n = (self.deflection_max_m / self.deflection_step_m).round() as i64;
        // Cycle in integer steps 0 → +n → −n → 0 with the direction of travel. The extremes are read
        // on both branches (before and after the reversal, where friction flips while Δx stands
        // still), so every set point has one loading and one unloading reading: 4n + 2 per pretension.
        let mut cycle: Vec<(i64, i8)> = Vec::with_capacity(4 * n as usize + 2);
        cycle.extend((0..=n).map(|i| (i, 1)));
        cycle.extend((-n..=n).rev().map(|i| (i, -1)));
        cycle.extend((-n..0).map(|i| (i, 1)));
        let mut out = Vec::with_capacity(self.pretension_steps * cycle.len());
        for p in 0..self.pretension_steps {
            let x3 =
                self.pretension_min_m + (self.pretension_max_m - self.pretension_min_m) * p as f64 / (self.pretension_steps - 1) as f64;
            for &(i, dir) in &cycle {
                let dx = self.deflection_max_m * i as f64 / n as f64;
                let mut f = spring.f_eff_n(x3, dx) + self.noise_std_n * gaussian(&mut rng);
                if self.hysteresis {
                    f += f64::from(dir) * self.force_per_pretension_n_per_m * x3;
                }
                out.push(LoadCellSample { pretension_m: x3, deflection_m: dx, force_n: f, direction: dir });
            }
        }
        Ok(out)
    }
}

/// Standard normal draw by Box–Muller (the workspace has `rand` without `rand_distr`; 3 lines).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.gen::<f64>(); // (0, 1]
    let u2: f64 = rng.gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Solve `min ‖A c − b‖` by SVD with unit-norm columns (the monomials span 4 decades).
fn least_squares(mut a: DMatrix<f64>, b: &DVector<f64>) -> Result<DVector<f64>, FitError> {
    if a.nrows() < a.ncols() {
        return Err(FitError::TooFewSamples { samples: a.nrows(), unknowns: a.ncols() });
    }
    let mut scale = Vec::with_capacity(a.ncols());
    for mut col in a.column_iter_mut() {
        let n = col.norm();
        let s = if n > 0.0 { 1.0 / n } else { 1.0 };
        col *= s;
        scale.push(s);
    }
    let svd = a.svd(true, true);
    let mut c = svd.solve(b, 1e-12).map_err(FitError::Solve)?;
    for (ci, s) in c.iter_mut().zip(scale) {
        *ci *= s;
    }
    Ok(c)
}

fn mean_abs_error(data: &[LoadCellSample], f: impl Fn(f64, f64) -> f64) -> f64 {
    if data.is_empty() {
        return 0.0;
    }
    data.iter().map(|s| (s.force_n - f(s.pretension_m, s.deflection_m)).abs()).sum::<f64>() / data.len() as f64
}

/// 3-term fit, linear in deflection: `F_eff = (a0 + a1 x3 + a2 x3²) Δx` (§4.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ThreeTermFit {
    /// `a0`, N/m.
    #[schemars(extend("x-constraints" = "K_eff = a0 + a1 x3 + a2 x3² > 0 and increasing over the pretension range"))]
    pub a0_n_per_m: f64,
    /// `a1`, N/m².
    #[schemars(extend("x-constraints" = "K_eff = a0 + a1 x3 + a2 x3² > 0 and increasing over the pretension range"))]
    pub a1_n_per_m2: f64,
    /// `a2`, N/m³.
    #[schemars(extend("x-constraints" = "K_eff = a0 + a1 x3 + a2 x3² > 0 and increasing over the pretension range"))]
    pub a2_n_per_m3: f64,
}

impl Default for ThreeTermFit {
    /// Fit of the noiseless bench spring (`a1 = 3000 N/m`) on the default experiment grid.
    fn default() -> Self {
        Self::BENCH
    }
}

impl ThreeTermFit {
    /// Noiseless fit of the default bench spring on the default grid (regenerated by a unit test).
    pub const BENCH: Self = Self { a0_n_per_m: 261.709, a1_n_per_m2: 2418.15, a2_n_per_m3: 120_537.6 };

    /// Least-squares fit to load-cell data.
    pub fn fit(data: &[LoadCellSample]) -> Result<Self, FitError> {
        let a = DMatrix::from_fn(data.len(), 3, |r, c| {
            let s = data[r];
            s.deflection_m * s.pretension_m.powi(c as i32)
        });
        let b = DVector::from_iterator(data.len(), data.iter().map(|s| s.force_n));
        let c = least_squares(a, &b)?;
        Ok(Self { a0_n_per_m: c[0], a1_n_per_m2: c[1], a2_n_per_m3: c[2] })
    }

    /// `K_eff(x3) = a0 + a1 x3 + a2 x3²`, N/m.
    #[inline]
    pub fn k_eff_n_per_m(&self, x3_m: f64) -> f64 {
        self.a0_n_per_m + x3_m * (self.a1_n_per_m2 + x3_m * self.a2_n_per_m3)
    }

    /// `F_eff = K_eff(x3) Δx`, N.
    #[inline]
    pub fn force_n(&self, x3_m: f64, dx_m: f64) -> f64 {
        self.k_eff_n_per_m(x3_m) * dx_m
    }

    /// Mean absolute error on `data`, N.
    pub fn mean_abs_error_n(&self, data: &[LoadCellSample]) -> f64 {
        mean_abs_error(data, |x3, dx| self.force_n(x3, dx))
    }

    /// Closed-form inverse: the `x3` in `[min_m, max_m]` with `K_eff(x3) = K*`, i.e. the root of
    /// `a2 x3² + a1 x3 + (a0 − K*) = 0` (numerically stable form). Needs `K_eff` monotonic on the range.
    pub fn pretension_for_stiffness(&self, k_star_n_per_m: f64, range_m: [f64; 2]) -> Result<f64, FitError> {
        let [lo, hi] = range_m;
        let (k_lo, k_hi) = (self.k_eff_n_per_m(lo), self.k_eff_n_per_m(hi));
        let out =
            FitError::StiffnessOutOfRange { requested_n_per_m: k_star_n_per_m, min_n_per_m: k_lo.min(k_hi), max_n_per_m: k_lo.max(k_hi) };
        if !k_star_n_per_m.is_finite() || k_star_n_per_m < k_lo.min(k_hi) || k_star_n_per_m > k_lo.max(k_hi) {
            return Err(out);
        }
        let (a, b, c) = (self.a2_n_per_m3, self.a1_n_per_m2, self.a0_n_per_m - k_star_n_per_m);
        let roots = if a.abs() < 1e-300 {
            if b == 0.0 {
                return Err(out);
            }
            [-c / b, f64::NAN]
        } else {
            let disc = b * b - 4.0 * a * c;
            if disc < 0.0 {
                return Err(out);
            }
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            [q / a, if q != 0.0 { c / q } else { 0.0 }]
        };
        let tol = 1e-12 * (1.0 + hi.abs());
        roots.into_iter().filter(|x| x.is_finite() && *x >= lo - tol && *x <= hi + tol).map(|x| x.clamp(lo, hi)).next().ok_or(out)
    }
}

/// 14-term polynomial `Σ c_ij x3^i Δx^j`, `1 ≤ i + j ≤ 4` (our reading of "14-term").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Poly14Fit {
    /// Coefficients in the order of [`Poly14Fit::EXPONENTS`], SI.
    pub coefficients: Vec<f64>,
}

impl Poly14Fit {
    /// `(i, j)` exponents of `x3^i Δx^j`.
    pub const EXPONENTS: [(i32, i32); 14] =
        [(1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3), (4, 0), (3, 1), (2, 2), (1, 3), (0, 4)];

    /// Least-squares fit to load-cell data.
    pub fn fit(data: &[LoadCellSample]) -> Result<Self, FitError> {
        let a = DMatrix::from_fn(data.len(), 14, |r, c| {
            let (i, j) = Self::EXPONENTS[c];
            data[r].pretension_m.powi(i) * data[r].deflection_m.powi(j)
        });
        let b = DVector::from_iterator(data.len(), data.iter().map(|s| s.force_n));
        Ok(Self { coefficients: least_squares(a, &b)?.iter().copied().collect() })
    }

    /// `F_eff`, N.
    pub fn force_n(&self, x3_m: f64, dx_m: f64) -> f64 {
        Self::EXPONENTS.iter().zip(&self.coefficients).map(|(&(i, j), c)| c * x3_m.powi(i) * dx_m.powi(j)).sum()
    }

    /// Mean absolute error on `data`, N.
    pub fn mean_abs_error_n(&self, data: &[LoadCellSample]) -> f64 {
        mean_abs_error(data, |x3, dx| self.force_n(x3, dx))
    }
}

/// Eq. (11) fit: plate polynomial `F_y(y) = Σ a_n yⁿ` through the exact pulleys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PulleyFit {
    /// Pulley geometry used for `G`, `G'` (Table 2).
    pub pulley: PulleyGeometry,
    /// `a0 … a_n` of `F_y`, in N/mⁿ.
    pub coefficients: Vec<f64>,
}

impl PulleyFit {
    /// Eq. (11) basis `H Iⁿ − J Lⁿ` for n = 0..=degree (slack cable ⇒ its term is 0).
    fn basis(pulley: &PulleyGeometry, x3_m: f64, dx_m: f64, out: &mut [f64]) {
        let cable = |z: f64| -> (f64, f64) {
            if z <= 0.0 {
                return (0.0, 0.0);
            }
            let (g, g1, _) = pulley.g_all(z);
            if g <= 0.0 {
                (0.0, 0.0)
            } else {
                (g1, g)
            }
        };
        let (h, i) = cable(x3_m + dx_m);
        let (j, l) = cable(x3_m - dx_m);
        let (mut hp, mut jp) = (h, j);
        for o in out.iter_mut() {
            *o = hp - jp;
            hp *= i;
            jp *= l;
        }
    }

    /// Least-squares fit of `a0 … a_degree` (degree 1 = the paper's linear plate).
    pub fn fit(data: &[LoadCellSample], pulley: PulleyGeometry, degree: usize) -> Result<Self, FitError> {
        if degree > 5 {
            return Err(FitError::BadParameter { name: "degree", value: degree as f64 });
        }
        let n = degree + 1;
        let mut a = DMatrix::zeros(data.len(), n);
        let mut row = vec![0.0; n];
        for (r, s) in data.iter().enumerate() {
            Self::basis(&pulley, s.pretension_m, s.deflection_m, &mut row);
            for (c, v) in row.iter().enumerate() {
                a[(r, c)] = *v;
            }
        }
        let b = DVector::from_iterator(data.len(), data.iter().map(|s| s.force_n));
        Ok(Self { pulley, coefficients: least_squares(a, &b)?.iter().copied().collect() })
    }

    /// `F_eff` by eq. (11), N.
    #[inline]
    pub fn force_n(&self, x3_m: f64, dx_m: f64) -> f64 {
        let mut row = [0.0; 6];
        let n = self.coefficients.len().min(6);
        Self::basis(&self.pulley, x3_m, dx_m, &mut row[..n]);
        row[..n].iter().zip(&self.coefficients).map(|(b, a)| a * b).sum()
    }

    /// Mean absolute error on `data`, N.
    pub fn mean_abs_error_n(&self, data: &[LoadCellSample]) -> f64 {
        mean_abs_error(data, |x3, dx| self.force_n(x3, dx))
    }

    /// `(F_z, dF_z/dz)` of one cable under the fitted plate, N and N/m.
    fn cable(&self, z_m: f64) -> (f64, f64) {
        if z_m <= 0.0 {
            return (0.0, 0.0);
        }
        let (g, g1, g2) = self.pulley.g_all(z_m);
        if g <= 0.0 {
            return (0.0, 0.0);
        }
        // F_y and F_y' by Horner.
        let (mut fy, mut dfy) = (0.0, 0.0);
        for a in self.coefficients.iter().rev() {
            dfy = dfy * g + fy;
            fy = fy * g + a;
        }
        (fy * g1, dfy * g1 * g1 + fy * g2)
    }

    /// `K(x3) = ∂F_eff/∂Δx` at `Δx = 0` `= 2 F_z'(x3)`, N/m.
    pub fn k_eff_n_per_m(&self, x3_m: f64) -> f64 {
        2.0 * self.cable(x3_m).1
    }

    /// Numerical inverse of [`PulleyFit::k_eff_n_per_m`] on `[min_m, max_m]`: 60 bisections at most
    /// (stopping at 1e-6 m), then Newton steps on `K(x3) − K*` with the derivative by central
    /// difference, kept inside the bracket. Needs `K` monotonic on the range (true for `a_n ≥ 0`).
    pub fn pretension_for_stiffness(&self, k_star_n_per_m: f64, range_m: [f64; 2]) -> Result<f64, FitError> {
        let [mut lo, mut hi] = range_m;
        let (k_lo, k_hi) = (self.k_eff_n_per_m(lo), self.k_eff_n_per_m(hi));
        if !k_star_n_per_m.is_finite() || k_star_n_per_m < k_lo.min(k_hi) || k_star_n_per_m > k_lo.max(k_hi) {
            return Err(FitError::StiffnessOutOfRange {
                requested_n_per_m: k_star_n_per_m,
                min_n_per_m: k_lo.min(k_hi),
                max_n_per_m: k_lo.max(k_hi),
            });
        }
        let rising = k_hi >= k_lo;
        for _ in 0..60 {
            if hi - lo < 1e-6 {
                break;
            }
            let mid = 0.5 * (lo + hi);
            if (self.k_eff_n_per_m(mid) < k_star_n_per_m) == rising {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let mut x = 0.5 * (lo + hi);
        for _ in 0..4 {
            let h = 1e-7;
            let slope = (self.k_eff_n_per_m(x + h) - self.k_eff_n_per_m(x - h)) / (2.0 * h);
            if slope == 0.0 || !slope.is_finite() {
                break;
            }
            x = (x - (self.k_eff_n_per_m(x) - k_star_n_per_m) / slope).clamp(lo, hi);
        }
        Ok(x)
    }
}

/// The three fits of Fig. 12 and their mean absolute errors on the data they were fitted to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Fig. 12(a).
    pub three_term: ThreeTermFit,
    /// Fig. 12(b).
    pub poly14: Poly14Fit,
    /// Fig. 12(c), degree 1 plate.
    pub pulley: PulleyFit,
    /// Mean |error| of the 3-term fit, N.
    pub mae_three_term_n: f64,
    /// Mean |error| of the 14-term fit, N.
    pub mae_poly14_n: f64,
    /// Mean |error| of the eq. (11) fit, N.
    pub mae_pulley_n: f64,
}

impl FitReport {
    /// Fit all three (pulley fit: linear plate `a0 + a1 y`) and score them — Fig. 12(d).
    pub fn compute(data: &[LoadCellSample], pulley: PulleyGeometry) -> Result<Self, FitError> {
        let three_term = ThreeTermFit::fit(data)?;
        let poly14 = Poly14Fit::fit(data)?;
        let pulley = PulleyFit::fit(data, pulley, 1)?;
        Ok(Self {
            mae_three_term_n: three_term.mean_abs_error_n(data),
            mae_poly14_n: poly14.mean_abs_error_n(data),
            mae_pulley_n: pulley.mean_abs_error_n(data),
            three_term,
            poly14,
            pulley,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::super::pulley::SpringLaw;
    use super::*;

    fn bench() -> CableSpring {
        CableSpring::new(SpringLaw::default())
    }

    #[test]
    fn bench_three_term_constant_matches_a_fresh_fit() {
        let data = LoadCellExperiment { noise_std_n: 0.0, ..LoadCellExperiment::default() }.run(&bench()).unwrap();
        let fit = ThreeTermFit::fit(&data).unwrap();
        let b = ThreeTermFit::BENCH;
        for x3 in [0.02, 0.06, 0.12] {
            let (k, kb) = (fit.k_eff_n_per_m(x3), b.k_eff_n_per_m(x3));
            assert!((k - kb).abs() < 1e-3 * k.abs(), "x3 {x3}: fresh {k} vs BENCH {kb}");
        }
    }

    #[test]
    fn three_term_inversion_roundtrips() {
        let fit = ThreeTermFit::BENCH;
        for x3 in [0.02, 0.05, 0.09, 0.12] {
            let k = fit.k_eff_n_per_m(x3);
            let back = fit.pretension_for_stiffness(k, [0.0, 0.12]).unwrap();
            assert!((back - x3).abs() < 1e-9, "{x3} -> {k} -> {back}");
        }
        assert!(matches!(
            fit.pretension_for_stiffness(1e6, [0.0, 0.12]),
            Err(FitError::StiffnessOutOfRange { requested_n_per_m, .. }) if requested_n_per_m == 1e6
        ));
    }

    #[test]
    fn pulley_fit_inversion_roundtrips_against_plant_stiffness() {
        let spring = bench();
        let fit = PulleyFit { pulley: PulleyGeometry::TABLE_2, coefficients: vec![0.0, 3000.0] };
        for x3 in [0.01, 0.04, 0.08, 0.115] {
            let k = spring.k_eff_n_per_m(x3, 0.0);
            assert!((fit.k_eff_n_per_m(x3) - k).abs() < 1e-9 * k);
            let back = fit.pretension_for_stiffness(k, [0.0, 0.12]).unwrap();
            assert!((back - x3).abs() < 1e-9, "{x3} -> {k} -> {back}");
        }
    }
}
