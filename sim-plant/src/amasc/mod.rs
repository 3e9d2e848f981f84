//! # AMASC — Actuator with Mechanically Adjustable Series Compliance (seeds 001 and 000)
//!
//! Pure physics of the AMASC knee of Hurst, Chestnutt & Rizzi (CMU-RI-TR-04-24): no DDS, no clock,
//! no I/O. Time is the `dt_s` argument of [`AmascPlant::step`] (fixed-step RK4, private to this module).
//!
//! ## What is modelled
//! * [`pulley`] — one cable spring: fiberglass plate `F_y(y) = a1 y (+ c3 y³)` seen through the
//!   log-spiral pulleys of Table 2 (`C = 0.1 m, r = 0.05 m, k = 0.2446489, A = 0.017696 m,
//!   φ0 = −10.2078`): `G(z)` eq. (4), `G'(z)` eq. (3), `F_z = F_y(G) G'` eq. (5), slack `F_z = 0` for
//!   `z ≤ 0`, analytic `dF_z/dz` and energy `U = ½ a1 G²`. [`SpringLaw::Quadratic`] is the §3.1
//!   example `F_z = K z²` (`F_eff = 4 K x3 Δx`).
//! * [`model`] — Fig. 4(a) with Table 1 notation and Table 3 values (`J1 = 0.00134 kg m²,
//!   B1 = 0.0517 N m s/rad, r1 = 0.00474 m, J2 = 0.085 kg m², B2 = 0.38 N m s/rad, r2 = 0.1 m`):
//!   `Δx = θ2 r2 − θ1 r1`, `F_eff = F_z(x3+Δx) − F_z(x3−Δx)` (eq. 1),
//!   `J1 θ1'' = τ1 − B1 θ1' + r1 F_eff`, `J2 θ2'' = τext − B2 θ2' − r2 F_eff`. Modes
//!   ([`PlantMode`]): `full` (motor torque), `bench` (motor angle imposed, Fig. 13(b)),
//!   `leg_imposed` (leg angle imposed, motor torque: the Fig. 14 impedance test), `linear`
//!   (Fig. 4(b), `F_eff = K_eff(x3) Δx` from the 3-term fit). Pretension `x3`: the §4.2
//!   constant-velocity trajectory, limited by `pretension_range_m` and `pretension_rate_limit_m_per_s`;
//!   the holding force `F_z(x3+Δx) + F_z(x3−Δx)` is the §3.2 feed-forward. Effects of a measured
//!   robot, off by default ([`AmascEffects`]): `pretension_friction.force_per_pretension_n_per_m`,
//!   `stiction.{static_n, coulomb_n, stribeck_velocity_m_per_s}`, `spring_nonlinearity.cubic_n_per_m3`
//!   (plus `smoothing_velocity_m_per_s`, the `tanh` regularisation of the friction laws).
//! * [`imposed`] — imposed motions for the bench experiments (sine, downward stepped sine with
//!   whole-cycle segments, Schroeder multisine), applied to the motor (`bench`) or the leg
//!   (`leg_imposed`) by the plant node.
//! * [`fit`] — §4.1: a simulated load-cell experiment (noise, optional hysteresis) and the three fits
//!   of Fig. 12 (3-term, 14-term polynomial, eq. (11) linear plate through the pulleys) with mean
//!   absolute errors; closed-form (3-term) and numerical (eq. 11) stiffness → pretension inversions.
//!
//! ## Numbers (tests in `sim-plant/tests/amasc_*.rs`)
//! * Bench springs (`a1 = 3000 N/m`): `K_eff(x3, 0)` = 768 / 1068 / 1487 / 2083 N/m at
//!   `x3` = 0.06 / 0.08 / 0.10 / 0.12 m; `F_eff(0.12, 0.06) ≈ 151 N`.
//! * Energy, Full mode, B1 = B2 = 0: relative drift 2.8e-11 over 10 s at dt = 1 ms (running springs
//!   10×: 2.8e-8); RK4 order visible (8 ms → 4 ms: drift ÷ 32).
//! * Bench resonance: simulated `|x2/x1|` peak within 0.02% of the damped linear prediction
//!   `ω_n sqrt(1 − 2ζ²)` with `ω_n = sqrt(K_eff r2²/J2)` (`M2 = J2/r2² = 8.5 kg`); 4.1 / 2.9 / 2.1%
//!   below `ω_n` at `x3` = 0.08 / 0.10 / 0.12 m (Table 3's B2 gives ζ = 0.20 / 0.17 / 0.14; at
//!   0.06 m ζ = 0.235 puts the peak 5.7% below `ω_n`).
//! * Fig. 12(d) on simulated data with noise σ = 0.5 N and hysteresis (10 seeds): mean |error|
//!   3-term ≈ 4.70 N > 14-term ≈ 4.60 N > eq. (11) ≈ 4.54 N; without hysteresis `a1` is recovered
//!   to < 0.1%. Noiseless: 3-term 1.78 N, 14-term 0.48 N, eq. (11) 1e-14 N.
//! * Pretension friction default `c = 75 N/m`: a quasi-static Bench cycle on a stiff load cell
//!   shows a loop width of 8.97 N at 0.06 m and 17.8 N at 0.12 m (`2 c x3` = 9 / 18 N; 18 N = 10%
//!   of 180 N, the paper's "nearly 10%").
//!
//! ## Readings of the paper (ambiguities)
//! * The fiberglass rate `a1` is not published: 3000 N/m bench (our choice, consistent with the
//!   ~150 N of seed 000 Fig. 6 and 1.5–2.5 Hz resonances inside the 1–6 Hz sweep), 30 000 N/m for
//!   running (§4.3 "ten times stiffer"): [`AmascParams::running`].
//! * §4.1's H, I, J, L write `r_1`/`r_2` in the exponent; read as Table 2's `r` (otherwise the
//!   pulley leaves its domain at `x3 > 8 mm`).
//! * `φ0 = −10.2078 = ln(C − A)/k` to 6 digits, so `G(0) = −2.4 µm`; the cable is treated as slack
//!   until `G > 0`.
//! * Table 3 swaps the `M` labels: `J1/r1² = 59.6 kg` (motor), `J2/r2² = 8.5 kg` (leg).
//! * "14-term polynomial": read as all `x3^i Δx^j` with `1 ≤ i + j ≤ 4`.
//! * Ranges (pretension 0–0.12 m, deflection ±0.06 m) are our reading of seed 000 Fig. 6 axes.
//! * The pretension rate limit (0.1 m/s default) is not published.
//! * Load-cell protocol: each set point is read once loading and once unloading (extremes on both
//!   sides of the reversal). Hysteresis is symmetric then, and the mean |error| of every fit is
//!   dominated by it (≈ c x3); the Fig. 12(d) ordering survives by ~0.06 N per step in the ranking.
//!
//! Must not: read a clock, touch DDS/files, or depend on `sim_plant::integrate` (own RK4).

pub mod fit;
pub mod imposed;
pub mod model;
pub mod pulley;

pub use fit::{FitError, FitReport, LoadCellExperiment, LoadCellSample, Poly14Fit, PulleyFit, ThreeTermFit};
pub use imposed::{ImposedKind, ImposedMotion, Segment};
pub use model::{
    AmascEffects, AmascError, AmascInput, AmascParams, AmascParamsError, AmascPlant, AmascState, PlantMode, PretensionFriction,
    SpringNonlinearity, Stiction,
};
pub use pulley::{CableSpring, PulleyGeometry, SpringLaw, BENCH_FIBERGLASS_RATE_N_PER_M, RUNNING_FIBERGLASS_RATE_N_PER_M};
