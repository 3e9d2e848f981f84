//! Online variable-stiffness control of the seed 004 virtual spring leg: the torque balance
//! algorithm (TBA, §3.2, eqs. 4–6) and the surface fitting algorithm (SFA, §3.3, eq. 8),
//! each turning a desired K_virtual and a measured state into the actuator set point x_d*
//! for the hydraulic position servo. Geometry and physics: `sim_plant::virtual_leg`.
//!
//! TBA (inputs K_virtual, knee angle α from the encoder):
//! ```text
//! T_sea(x_d, α) ≈ (αᵀP^A x_d + αᵀP^B) / (x_d + αᵀP^C),  α = [α², α, 1]ᵀ         (4)
//! T_des(α, K)   ≈ Σ_{i=0..3} (K P^D_a,i + P^D_b,i) α^i                          (5)
//! T_sea = T_des ⇒ x_d* = (T_des αᵀP^C − αᵀP^B) / (αᵀP^A − T_des)                 (6)
//! ```
//! (eq. 6 is printed garbled in the paper; this is the solution of (4) = (5) for x_d.)
//! Eq. (4) is fitted by linear least squares on its linearised form
//! `αᵀP^A x_d + αᵀP^B − T αᵀP^C = T x_d` over the curve family of Fig. 4 (α = 10°…60° in 5°
//! steps); eq. (5) by linear least squares over K = 5…20 kN/m. The VSEU is modelled with its
//! asymmetric springs, so the fit uses only the compression side (x_l ≤ x_l0, where the leg
//! carries the body); the kink at x_l0 is not rational-shaped.
//!
//! SFA (inputs K_virtual, VSEU length x_l from the potentiometer):
//! ```text
//! x_d(K, x_l) ≈ x_lᵀ P K,  x_l = (1, x̃_l, x̃_l², x̃_l³)ᵀ, K = (1, K̃, K̃², K̃³)ᵀ        (8)
//! ```
//! fitted by linear least squares to the set Ω of eq. (7) sampled over the reachable
//! (x_d, x_l) with 0 < K ≤ 60 kN/m (Fig. 8). x̃_l, K̃ are the inputs scaled to [−1, 1] so
//! the 16×16 normal equations stay well conditioned (the paper fits raw units in MATLAB).
//!
//! Both laws are pure and stateless: `x_d_star(..)` is the whole step.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use sim_plant::virtual_leg::{KneeGeometry, VirtualLegError, VirtualLegPlant, VirtualLegState, Vseu};
use thiserror::Error;

/// Why a fit or a step was refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum VirtualStiffnessError {
    /// The least-squares problem had too few samples or was singular.
    #[error("fit of {what} failed: {samples} samples")]
    FitFailed { what: &'static str, samples: usize },
    /// A geometry evaluation failed.
    #[error("geometry: {0}")]
    Geometry(#[from] VirtualLegError),
    /// An input is NaN/inf or outside the fitted range.
    #[error("{name} = {value} is not finite or not > 0")]
    InvalidInput { name: &'static str, value: f64 },
    /// Eq. (6) has no finite solution (αᵀP^A = T_des).
    #[error("TBA has no solution at K = {k_n_per_m} N/m, α = {alpha_rad} rad")]
    NoSolution { k_n_per_m: f64, alpha_rad: f64 },
}

fn lstsq(rows: &[Vec<f64>], rhs: &[f64], what: &'static str) -> Result<Vec<f64>, VirtualStiffnessError> {
    let n = rows.first().map_or(0, Vec::len);
    if rows.len() < n || n == 0 {
        return Err(VirtualStiffnessError::FitFailed { what, samples: rows.len() });
    }
    let a = DMatrix::from_fn(rows.len(), n, |i, j| rows[i][j]);
    let b = DVector::from_column_slice(rhs);
    let sol = a.svd(true, true).solve(&b, 1e-12).map_err(|_| VirtualStiffnessError::FitFailed { what, samples: rows.len() })?;
    if sol.iter().all(|v| v.is_finite()) {
        Ok(sol.iter().copied().collect())
    } else {
        Err(VirtualStiffnessError::FitFailed { what, samples: rows.len() })
    }
}

fn check_in(name: &'static str, value: f64) -> Result<(), VirtualStiffnessError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(VirtualStiffnessError::InvalidInput { name, value })
    }
}

/// The fitted TBA model (eqs. 4–5); α in rad, x_d in m, torques in N m, K in N/m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TorqueBalance {
    /// P^A = [P2, P1, P0].
    pub p_a: [f64; 3],
    /// P^B.
    pub p_b: [f64; 3],
    /// P^C.
    pub p_c: [f64; 3],
    /// P^D_a, coefficients of α⁰…α³ multiplying K.
    pub p_d_a: [f64; 4],
    /// P^D_b, coefficients of α⁰…α³.
    pub p_d_b: [f64; 4],
    /// Actuator stroke, m (x_d* is clamped to [0, stroke]).
    pub stroke_m: f64,
}

fn avec(a: f64) -> [f64; 3] {
    [a * a, a, 1.0]
}
fn dot3(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl TorqueBalance {
    /// Fit eqs. (4) and (5) to the geometry (the offline step of §3.2).
    pub fn fit(g: &KneeGeometry, v: &Vseu) -> Result<Self, VirtualStiffnessError> {
        let (mut rows, mut rhs) = (Vec::new(), Vec::new());
        for ai in 0..=10 {
            let a = (10.0 + 5.0 * ai as f64).to_radians();
            for xi in 0..=60 {
                let xd = g.actuator_stroke_m * xi as f64 / 60.0;
                let Ok(xl) = g.vseu_length_m(a, xd) else {
                    continue;
                };
                if !(xl >= v.min_length_m && xl <= v.rest_length_m) {
                    continue;
                }
                let t = g.sea_torque_n_m(v, a, xd)?;
                let av = avec(a);
                rows.push(vec![av[0] * xd, av[1] * xd, av[2] * xd, av[0], av[1], av[2], -t * av[0], -t * av[1], -t * av[2]]);
                rhs.push(t * xd);
            }
        }
        let s = lstsq(&rows, &rhs, "eq. (4) T_sea(x_d, α)")?;
        let (mut rows_d, mut rhs_d) = (Vec::new(), Vec::new());
        for ki in 0..=15 {
            let k = 5e3 + 1e3 * ki as f64;
            for ai in 0..=50 {
                let a = (10.0 + ai as f64).to_radians();
                let t = g.desired_torque_n_m(a, k);
                let p: Vec<f64> = (0..4).map(|i| a.powi(i)).collect();
                let mut row: Vec<f64> = p.iter().map(|x| k * x).collect();
                row.extend(p);
                rows_d.push(row);
                rhs_d.push(t);
            }
        }
        let d = lstsq(&rows_d, &rhs_d, "eq. (5) T_des(α, K)")?;
        Ok(TorqueBalance {
            p_a: [s[0], s[1], s[2]],
            p_b: [s[3], s[4], s[5]],
            p_c: [s[6], s[7], s[8]],
            p_d_a: [d[0], d[1], d[2], d[3]],
            p_d_b: [d[4], d[5], d[6], d[7]],
            stroke_m: g.actuator_stroke_m,
        })
    }

    /// Eq. (4), N m.
    pub fn sea_torque_n_m(&self, x_d_m: f64, alpha_rad: f64) -> f64 {
        let av = avec(alpha_rad);
        (dot3(&av, &self.p_a) * x_d_m + dot3(&av, &self.p_b)) / (x_d_m + dot3(&av, &self.p_c))
    }

    /// Eq. (5), N m.
    pub fn desired_torque_n_m(&self, alpha_rad: f64, k_n_per_m: f64) -> f64 {
        (0..4).map(|i| (k_n_per_m * self.p_d_a[i] + self.p_d_b[i]) * alpha_rad.powi(i as i32)).sum()
    }

    /// Eq. (6): x_d* for desired stiffness `k_n_per_m` at measured knee angle `alpha_rad`,
    /// clamped to the stroke.
    pub fn x_d_star_m(&self, k_n_per_m: f64, alpha_rad: f64) -> Result<f64, VirtualStiffnessError> {
        check_in("k_n_per_m", k_n_per_m)?;
        check_in("alpha_rad", alpha_rad)?;
        let av = avec(alpha_rad);
        let t = self.desired_torque_n_m(alpha_rad, k_n_per_m);
        let den = dot3(&av, &self.p_a) - t;
        let x = (t * dot3(&av, &self.p_c) - dot3(&av, &self.p_b)) / den;
        if !x.is_finite() {
            return Err(VirtualStiffnessError::NoSolution { k_n_per_m, alpha_rad });
        }
        Ok(x.clamp(0.0, self.stroke_m))
    }
}

/// Input scaling of the SFA polynomial: x̃ = (x − center) / half_range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scale {
    /// Center.
    pub center: f64,
    /// Half range.
    pub half_range: f64,
}

impl Scale {
    fn apply(&self, x: f64) -> f64 {
        (x - self.center) / self.half_range
    }
}

/// The fitted SFA surface (eq. 8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SurfaceFit {
    /// P_ij: x_d = Σ_i Σ_j P[i][j] x̃_l^i K̃^j, m.
    pub p: [[f64; 4]; 4],
    /// x_l scaling.
    pub x_l_scale: Scale,
    /// K scaling.
    pub k_scale: Scale,
    /// Actuator stroke, m.
    pub stroke_m: f64,
    /// Samples of Ω used.
    pub samples: usize,
}

/// Largest K_virtual of the Ω samples in the paper's Fig. 8 (0–60 kN/m), N/m.
pub const SFA_PAPER_MAX_K_N_PER_M: f64 = 60e3;

/// Largest K_virtual of the Ω samples used by the default fit, N/m: 30 kN/m. Fitting the
/// bicubic over the paper's 0–60 kN/m spends it on the steep high-K part of the surface
/// (K → ∞ as l → l_0) and leaves −12 % error at 5 kN/m on this geometry; see the test
/// `sfa_fit_range_trades_low_k_for_high_k_accuracy` for both numbers.
pub const SFA_MAX_K_N_PER_M: f64 = 30e3;

impl SurfaceFit {
    /// [`Self::fit_up_to`] with [`SFA_MAX_K_N_PER_M`].
    pub fn fit(g: &KneeGeometry, v: &Vseu) -> Result<Self, VirtualStiffnessError> {
        Self::fit_up_to(g, v, SFA_MAX_K_N_PER_M)
    }

    /// Sample Ω over x_d ∈ stroke, x_l ∈ [x_l,min, x_l0] with 0 < K ≤ `k_max_n_per_m` and
    /// fit eq. (8).
    pub fn fit_up_to(g: &KneeGeometry, v: &Vseu, k_max_n_per_m: f64) -> Result<Self, VirtualStiffnessError> {
        check_in("k_max_n_per_m", k_max_n_per_m)?;
        let x_l_scale = Scale { center: 0.5 * (v.min_length_m + v.rest_length_m), half_range: 0.5 * (v.rest_length_m - v.min_length_m) };
        let k_scale = Scale { center: 0.5 * k_max_n_per_m, half_range: 0.5 * k_max_n_per_m };
        let (mut rows, mut rhs) = (Vec::new(), Vec::new());
        for xi in 0..=60 {
            let xd = g.actuator_stroke_m * xi as f64 / 60.0;
            for li in 0..=70 {
                let xl = v.min_length_m + (v.rest_length_m - v.min_length_m) * li as f64 / 70.0;
                let Ok(a) = g.knee_angle_rad(xl, xd) else {
                    continue;
                };
                if !(a > 5f64.to_radians() && a < 80f64.to_radians()) {
                    continue;
                }
                if g.leg_length_m(a) >= g.rest_leg_length_m() {
                    continue;
                }
                let Ok(k) = g.k_virtual_n_per_m(v, xd, xl) else {
                    continue;
                };
                if !(k > 0.0 && k <= k_max_n_per_m) {
                    continue;
                }
                let (lx, kk) = (x_l_scale.apply(xl), k_scale.apply(k));
                let mut row = Vec::with_capacity(16);
                for i in 0..4 {
                    for j in 0..4 {
                        row.push(lx.powi(i) * kk.powi(j));
                    }
                }
                rows.push(row);
                rhs.push(xd);
            }
        }
        let s = lstsq(&rows, &rhs, "eq. (8) x_d(K, x_l)")?;
        let mut p = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                p[i][j] = s[4 * i + j];
            }
        }
        Ok(SurfaceFit { p, x_l_scale, k_scale, stroke_m: g.actuator_stroke_m, samples: rows.len() })
    }

    /// Eq. (8) unclamped, m.
    pub fn surface_m(&self, k_n_per_m: f64, x_l_m: f64) -> f64 {
        let (lx, kk) = (self.x_l_scale.apply(x_l_m), self.k_scale.apply(k_n_per_m));
        let mut x = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                x += self.p[i][j] * lx.powi(i as i32) * kk.powi(j as i32);
            }
        }
        x
    }

    /// x_d* for desired stiffness at measured VSEU length, clamped to the stroke.
    pub fn x_d_star_m(&self, k_n_per_m: f64, x_l_m: f64) -> Result<f64, VirtualStiffnessError> {
        check_in("k_n_per_m", k_n_per_m)?;
        check_in("x_l_m", x_l_m)?;
        Ok(self.surface_m(k_n_per_m, x_l_m).clamp(0.0, self.stroke_m))
    }
}

/// Which stiffness law drives the actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StiffnessLaw<'a> {
    /// TBA (reads the knee angle).
    TorqueBalance(&'a TorqueBalance),
    /// SFA (reads the VSEU length).
    SurfaceFit(&'a SurfaceFit),
}

impl StiffnessLaw<'_> {
    /// x_d* from the measured state.
    pub fn x_d_star_m(&self, k_n_per_m: f64, s: &VirtualLegState) -> Result<f64, VirtualStiffnessError> {
        match self {
            StiffnessLaw::TorqueBalance(t) => t.x_d_star_m(k_n_per_m, s.knee_angle_rad),
            StiffnessLaw::SurfaceFit(f) => f.x_d_star_m(k_n_per_m, s.vseu_length_m),
        }
    }
}

/// One control tick of [`simulate_virtual_leg`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VirtualLegSample {
    /// t_k, s.
    pub t_s: f64,
    /// Desired K_virtual, N/m.
    pub k_desired_n_per_m: f64,
    /// State at t_k (K_virtual measured per eq. 2 from foot force and leg length).
    pub state: VirtualLegState,
    /// x_d* sent to the servo, m.
    pub x_d_star_m: f64,
}

/// Run the standing body and a stiffness law in lockstep: at t_k = k·dt read the state,
/// x_d* = law(K_des(t_k), state), then `substeps` RK4 steps of the plant with x_d* held.
pub fn simulate_virtual_leg(
    plant: &mut VirtualLegPlant,
    law: StiffnessLaw<'_>,
    k_desired: &dyn Fn(f64) -> f64,
    t_end_s: f64,
    control_dt_s: f64,
    substeps: usize,
) -> Result<Vec<VirtualLegSample>, VirtualStiffnessError> {
    check_in("control_dt_s", control_dt_s)?;
    let n = (t_end_s / control_dt_s).round() as usize;
    let h = control_dt_s / substeps.max(1) as f64;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * control_dt_s;
        let s = plant.state()?;
        let kd = k_desired(t);
        let xd = law.x_d_star_m(kd, &s)?;
        for _ in 0..substeps.max(1) {
            plant.step(xd, h)?;
        }
        out.push(VirtualLegSample { t_s: t, k_desired_n_per_m: kd, state: s, x_d_star_m: xd });
    }
    Ok(out)
}
