//! Log-spiral pulley and the cable spring law, seed 001 §3.1 eqs. (2)–(5), Table 2.
//!
//! One cable spring = a fiberglass plate with force `F_y(y)` (y = plate deflection, m) seen through
//! a pair of meshing logarithmic spirals `R1 = A e^{kφ}`, `R2 = C − A e^{kφ}`:
//!
//! * eq. (2): `φ(z) = z / r` — the cable (extension `z`) wraps a round pulley of radius `r`;
//! * eq. (3): `G'(z) = A e^{kz/r} / (C − A e^{kz/r})` — the velocity ratio `R1/R2` of the spirals;
//! * eq. (4): `G(z) = r (φ0 − (1/k) ln(C − A e^{kz/r}))` — its integral; Table 2 has
//!   `φ0 = −10.2078 = ln(C − A)/k` to the printed 6 digits, so `G(0) = −2.4 µm ≈ 0`;
//! * eq. (5): `F_z(z) = F_y(G(z)) · G'(z)` (virtual work), and `F_z(z) = 0` for `z ≤ 0` (slack cable).
//!
//! Derived here (not printed in the paper): `G''(z) = (k/r) G'(z) (1 + G'(z))`, so
//! `dF_z/dz = F_y'(G) G'² + F_y(G) G''`, and the stored energy `U(z) = ∫₀^z F_z dz = U_y(G(z))`
//! with `U_y(y) = ½ a1 y² + ¼ c3 y⁴`. The pulley is defined only for `A e^{kz/r} < C`, i.e.
//! `z < (r/k) ln(C/A) = 0.354 m` with Table 2 values ([`PulleyGeometry::max_cable_extension_m`]).
//!
//! Reading of the extraction: the §4.1 definitions of H, I, J, L write `r_1`/`r_2` inside the
//! exponent; that is a typo for Table 2's `r` (with `r_1 = 4.74 mm` the exponent `k x3/r_1` leaves the
//! pulley's domain at `x3 > 0.0082 m`). Both cables use the same spiral pair and the same `r`.
//!
//! The fiberglass rate `a1` is not printed anywhere in seeds 000/001. We use `a1 = 3000 N/m` on the
//! bench: with Table 2 it gives `F_eff ≈ 150 N` at `x3 = 0.12 m, Δx = 0.06 m` (seed 000 Fig. 6 tops
//! out near 150 N, §4.1 of seed 000 says loads "on the order of 180 N") and a leg resonance of
//! 1.5–2.7 Hz over the pretension range (the 1–6 Hz sweep of Fig. 13(b)). §4.3 runs with springs
//! "ten times stiffer": `a1 = 30 000 N/m` ([`RUNNING_FIBERGLASS_RATE_N_PER_M`]).

use serde::{Deserialize, Serialize};

/// Bench fiberglass spring rate `a1` (N/m); our assumption, see the module doc.
pub const BENCH_FIBERGLASS_RATE_N_PER_M: f64 = 3000.0;
/// Running fiberglass spring rate (§4.3: "ten times stiffer"), N/m.
pub const RUNNING_FIBERGLASS_RATE_N_PER_M: f64 = 30_000.0;

/// Logarithmic spiral pulley pair, seed 001 Table 2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PulleyGeometry {
    /// `C`, centre distance between the spiral axles, m (Table 2: 0.1).
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "> scale_a_m"))]
    pub center_distance_c_m: f64,
    /// `r`, radius of the round pulley the cable wraps, m (Table 2: 0.05).
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "the cable domain covers 2 × the largest pretension"))]
    pub round_radius_r_m: f64,
    /// `k`, "steepness" of the spiral, 1/rad (Table 2: 0.2446489).
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-unit" = "1/rad", "x-constraints" = "the cable domain covers 2 × the largest pretension"))]
    pub steepness_k: f64,
    /// `A`, scale of the spiral, m (Table 2: 0.017696).
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "< center_distance_c_m"))]
    pub scale_a_m: f64,
    /// `φ0`, pulley position at `z = 0`, rad (Table 2: −10.2078).
    #[schemars(extend("x-constraints" = "the eq. (11) stiffness increases over the pretension range"))]
    pub phi0_rad: f64,
}

impl Default for PulleyGeometry {
    fn default() -> Self {
        Self::TABLE_2
    }
}

impl PulleyGeometry {
    /// Table 2 of seed 001, verbatim.
    pub const TABLE_2: Self =
        Self { center_distance_c_m: 0.1, round_radius_r_m: 0.05, steepness_k: 0.244_648_9, scale_a_m: 0.017_696, phi0_rad: -10.2078 };

    /// `A e^{kz/r}` = spiral radius `R1` at the contact point, m.
    #[inline]
    fn r1(&self, z_m: f64) -> f64 {
        self.scale_a_m * (self.steepness_k * z_m / self.round_radius_r_m).exp()
    }

    /// Largest cable extension the spirals can mesh at (`A e^{kz/r} = C`), m.
    pub fn max_cable_extension_m(&self) -> f64 {
        self.round_radius_r_m / self.steepness_k * (self.center_distance_c_m / self.scale_a_m).ln()
    }

    /// `G(z)`, eq. (4): fiberglass deflection for cable extension `z`, m. NaN beyond the domain.
    #[inline]
    pub fn g_m(&self, z_m: f64) -> f64 {
        self.round_radius_r_m * (self.phi0_rad - (self.center_distance_c_m - self.r1(z_m)).ln() / self.steepness_k)
    }

    /// `G'(z)`, eq. (3): velocity ratio dy/dz (dimensionless).
    #[inline]
    pub fn dg(&self, z_m: f64) -> f64 {
        let u = self.r1(z_m);
        u / (self.center_distance_c_m - u)
    }

    /// `G''(z) = (k/r) G' (1 + G')`, 1/m (derived from eq. (3)).
    #[inline]
    pub fn d2g_per_m(&self, z_m: f64) -> f64 {
        let g1 = self.dg(z_m);
        self.steepness_k / self.round_radius_r_m * g1 * (1.0 + g1)
    }

    /// `G(z)`, `G'(z)`, `G''(z)` with one `exp` and one `ln`.
    #[inline]
    pub fn g_all(&self, z_m: f64) -> (f64, f64, f64) {
        let u = self.r1(z_m);
        let rest = self.center_distance_c_m - u;
        let g = self.round_radius_r_m * (self.phi0_rad - rest.ln() / self.steepness_k);
        let g1 = u / rest;
        let g2 = self.steepness_k / self.round_radius_r_m * g1 * (1.0 + g1);
        (g, g1, g2)
    }

    /// True when every field is finite and positive (φ0 only finite) and `A < C`.
    pub fn is_valid(&self) -> bool {
        self.center_distance_c_m.is_finite()
            && self.round_radius_r_m.is_finite()
            && self.steepness_k.is_finite()
            && self.scale_a_m.is_finite()
            && self.phi0_rad.is_finite()
            && self.center_distance_c_m > 0.0
            && self.round_radius_r_m > 0.0
            && self.steepness_k > 0.0
            && self.scale_a_m > 0.0
            && self.scale_a_m < self.center_distance_c_m
    }
}

/// Force law of one cable, `F_z(z)`. Pluggable so the §3.1 quadratic example can be tested.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SpringLaw {
    /// The prototype: fiberglass `F_y(y) = a1 y (+ c3 y³)` through the Table 2 spirals, eq. (5).
    Pulley {
        /// Spiral pulley pair (Table 2).
        pulley: PulleyGeometry,
        /// `a1`, fiberglass plate rate, N/m (bench 3000, running 30 000; our assumption).
        fiberglass_rate_n_per_m: f64,
    },
    /// `F_z(z) = K z²` (§3.1 example, gives `F_eff = 4 K x3 Δx`).
    Quadratic {
        /// `K`, N/m².
        k_n_per_m2: f64,
    },
}

impl Default for SpringLaw {
    fn default() -> Self {
        Self::Pulley { pulley: PulleyGeometry::TABLE_2, fiberglass_rate_n_per_m: BENCH_FIBERGLASS_RATE_N_PER_M }
    }
}

/// Evaluator of one cable spring `F_z`, and of the opposed pair `F_eff` (eq. 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableSpring {
    /// Force law.
    pub law: SpringLaw,
    /// `c3`, cubic term added to the fiberglass `F_y` (N/m³); 0 = the paper's linear plate.
    /// Ignored by [`SpringLaw::Quadratic`], which has no separate plate.
    pub cubic_n_per_m3: f64,
}

impl CableSpring {
    /// Linear fiberglass plate through the pulleys (`c3 = 0`).
    pub fn new(law: SpringLaw) -> Self {
        Self { law, cubic_n_per_m3: 0.0 }
    }

    /// Largest cable extension `z` where the law is defined, m (∞ for the quadratic law).
    pub fn max_cable_extension_m(&self) -> f64 {
        match self.law {
            SpringLaw::Pulley { pulley, .. } => pulley.max_cable_extension_m(),
            SpringLaw::Quadratic { .. } => f64::INFINITY,
        }
    }

    /// `(F_z, dF_z/dz, U)` at cable extension `z`: N, N/m, J. All zero when slack (`z ≤ 0` or `G ≤ 0`).
    #[inline]
    pub fn eval(&self, z_m: f64) -> (f64, f64, f64) {
        if z_m <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        match self.law {
            SpringLaw::Pulley { pulley, fiberglass_rate_n_per_m: a1 } => {
                let (g, g1, g2) = pulley.g_all(z_m);
                // φ0 is printed to 6 digits, so G crosses 0 a few µm after z = 0: slack until then.
                if g <= 0.0 {
                    return (0.0, 0.0, 0.0);
                }
                let c3 = self.cubic_n_per_m3;
                let fy = a1 * g + c3 * g * g * g;
                let dfy = a1 + 3.0 * c3 * g * g;
                let u = 0.5 * a1 * g * g + 0.25 * c3 * g * g * g * g;
                (fy * g1, dfy * g1 * g1 + fy * g2, u)
            }
            SpringLaw::Quadratic { k_n_per_m2: k } => (k * z_m * z_m, 2.0 * k * z_m, k * z_m * z_m * z_m / 3.0),
        }
    }

    /// `F_z(z)`, eq. (5), N.
    #[inline]
    pub fn force_n(&self, z_m: f64) -> f64 {
        self.eval(z_m).0
    }

    /// `dF_z/dz`, N/m (analytic).
    #[inline]
    pub fn stiffness_n_per_m(&self, z_m: f64) -> f64 {
        self.eval(z_m).1
    }

    /// `U(z) = ∫₀^z F_z dz`, J.
    #[inline]
    pub fn energy_j(&self, z_m: f64) -> f64 {
        self.eval(z_m).2
    }

    /// `F_eff(x3, Δx) = F_z(x3 + Δx) − F_z(x3 − Δx)`, eq. (1), N.
    #[inline]
    pub fn f_eff_n(&self, x3_m: f64, dx_m: f64) -> f64 {
        self.force_n(x3_m + dx_m) - self.force_n(x3_m - dx_m)
    }

    /// `K_eff = ∂F_eff/∂Δx = F_z'(x3 + Δx) + F_z'(x3 − Δx)`, N/m.
    #[inline]
    pub fn k_eff_n_per_m(&self, x3_m: f64, dx_m: f64) -> f64 {
        self.stiffness_n_per_m(x3_m + dx_m) + self.stiffness_n_per_m(x3_m - dx_m)
    }

    /// Force the pretension actuator holds, `∂U/∂x3 = F_z(x3 + Δx) + F_z(x3 − Δx)`, N
    /// (the §3.2 spring-cancellation feed-forward).
    #[inline]
    pub fn holding_force_n(&self, x3_m: f64, dx_m: f64) -> f64 {
        self.force_n(x3_m + dx_m) + self.force_n(x3_m - dx_m)
    }

    /// Potential of both springs, `U(x3 + Δx) + U(x3 − Δx)`, J.
    #[inline]
    pub fn pair_energy_j(&self, x3_m: f64, dx_m: f64) -> f64 {
        self.energy_j(x3_m + dx_m) + self.energy_j(x3_m - dx_m)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn bench() -> CableSpring {
        CableSpring::new(SpringLaw::default())
    }

    #[test]
    fn table2_phi0_makes_g_vanish_at_zero() {
        let p = PulleyGeometry::TABLE_2;
        let g0 = p.g_m(0.0);
        assert!(g0.abs() < 5e-6, "G(0) = {g0} m");
        let phi0_exact = (p.center_distance_c_m - p.scale_a_m).ln() / p.steepness_k;
        assert!((phi0_exact - p.phi0_rad).abs() < 1e-4, "ln(C-A)/k = {phi0_exact}");
        assert!((p.dg(0.0) - 0.017_696 / 0.082_304).abs() < 1e-12);
        let zmax = p.max_cable_extension_m();
        assert!((zmax - 0.3539).abs() < 1e-3, "z_max = {zmax}");
    }

    #[test]
    fn g_derivatives_match_finite_differences() {
        let p = PulleyGeometry::TABLE_2;
        for &z in &[0.01, 0.05, 0.1, 0.18, 0.3] {
            let h = 1e-6;
            let fd1 = (p.g_m(z + h) - p.g_m(z - h)) / (2.0 * h);
            let fd2 = (p.dg(z + h) - p.dg(z - h)) / (2.0 * h);
            assert!((fd1 - p.dg(z)).abs() < 1e-7 * (1.0 + fd1.abs()), "G' at {z}: {fd1} vs {}", p.dg(z));
            assert!((fd2 - p.d2g_per_m(z)).abs() < 1e-6 * (1.0 + fd2.abs()), "G'' at {z}");
        }
    }

    #[test]
    fn force_stiffness_energy_are_consistent() {
        for spring in [bench(), CableSpring { cubic_n_per_m3: 2.0e5, ..bench() }] {
            for &z in &[0.005, 0.03, 0.08, 0.15, 0.25] {
                let h = 1e-6;
                let (f, k, _) = spring.eval(z);
                let fd_k = (spring.force_n(z + h) - spring.force_n(z - h)) / (2.0 * h);
                let fd_f = (spring.energy_j(z + h) - spring.energy_j(z - h)) / (2.0 * h);
                assert!((fd_k - k).abs() < 1e-6 * (1.0 + k.abs()), "dF/dz at {z}: {fd_k} vs {k}");
                assert!((fd_f - f).abs() < 1e-6 * (1.0 + f.abs()), "dU/dz at {z}: {fd_f} vs {f}");
            }
        }
    }

    #[test]
    fn bench_spring_numbers() {
        // Hand numbers (module doc): F_eff(0.12, 0.06) ≈ 151 N, K_eff(0.06, 0) ≈ 768 N/m.
        let s = bench();
        let f = s.f_eff_n(0.12, 0.06);
        assert!((f - 151.0).abs() < 2.0, "F_eff = {f}");
        let k = s.k_eff_n_per_m(0.06, 0.0);
        assert!((k - 768.0).abs() < 5.0, "K_eff = {k}");
        assert_eq!(s.force_n(-0.01), 0.0);
        assert_eq!(s.force_n(0.0), 0.0);
    }
}
