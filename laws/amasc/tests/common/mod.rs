//! Closed-loop rig: `SetpointController` at 1 kHz on `AmascPlant` (Full mode) at 5 kHz RK4.
//!
//! `AmascPlant` has no imposed-leg mode, so a sine on the leg is imposed by a leg drive in this
//! harness: computed torque `τext = J2 θ2ref'' + B2 θ2ref' + r2 F_eff(state)` (the true plant
//! spring) plus a stiff PD (ω = 2π·200 Hz, ζ = 1) on `θ2`, recomputed every 0.2 ms plant step.
//! The impedance is computed from the *measured* `x2` and `F_eff`, so any residual leg-tracking
//! error does not bias the ratio.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use amasc_control::{AmascMeasurement, ImpedanceCommand, KEffModel, SetpointController, SetpointOutput, SetpointParams};
use sim_plant::amasc::{AmascInput, AmascParams, AmascPlant, AmascState, LoadCellExperiment, PulleyFit, PulleyGeometry, ThreeTermFit};

pub const DT_CTRL_S: f64 = 1e-3;
pub const SUBSTEPS: usize = 5;
pub const DT_PLANT_S: f64 = DT_CTRL_S / SUBSTEPS as f64;
pub const RANGE_M: [f64; 2] = [0.04, 0.12];

/// 3-term fit from a simulated small-deflection load-cell run (x3 0.04–0.12 m, Δx ±0.01 m,
/// noise 0.5 N): a small-signal calibration of the plant's spring.
pub fn calibrated_three_term() -> ThreeTermFit {
    let spring = AmascParams::default().cable_spring();
    let data = LoadCellExperiment {
        pretension_min_m: RANGE_M[0],
        pretension_max_m: RANGE_M[1],
        pretension_steps: 9,
        deflection_max_m: 0.01,
        deflection_step_m: 0.001,
        noise_std_n: 0.5,
        seed: 7,
        ..LoadCellExperiment::default()
    }
    .run(&spring)
    .unwrap();
    ThreeTermFit::fit(&data).unwrap()
}

/// Eq. (11) linear-plate fit from the default load-cell run (Δx ±0.06 m, noise 0.5 N).
pub fn calibrated_pulley() -> PulleyFit {
    let spring = AmascParams::default().cable_spring();
    let data = LoadCellExperiment { seed: 11, ..LoadCellExperiment::default() }.run(&spring).unwrap();
    PulleyFit::fit(&data, PulleyGeometry::TABLE_2, 1).unwrap()
}

pub fn params(model: KEffModel) -> SetpointParams {
    let p = SetpointParams {
        k_eff_model: model,
        k_eff_fit: calibrated_three_term(),
        spring_fit: calibrated_pulley(),
        pretension_range_m: RANGE_M,
        ..SetpointParams::default()
    };
    p.validate().unwrap();
    p
}

/// Small-signal stiffness of the plant's true springs, `2 F_z'(x3)`, N/m.
pub fn physical_k(x3_m: f64) -> f64 {
    AmascParams::default().cable_spring().k_eff_n_per_m(x3_m, 0.0)
}

#[derive(Debug, Clone, Copy)]
pub enum Leg {
    Free,
    /// `x2 = amp sin(2π f t)`.
    Sine {
        amp_m: f64,
        freq_hz: f64,
    },
}

pub struct Rig {
    pub plant: AmascPlant,
    pub ctrl: SetpointController,
    pub sp: SetpointParams,
    pub t_s: f64,
    /// `∫ τ1 dθ1` (net), J.
    pub motor_work_j: f64,
    /// `∫ |τ1 dθ1|` (gross), J.
    pub motor_gross_work_j: f64,
}

impl Rig {
    pub fn new(sp: SetpointParams, x3_m: f64, leg: Leg) -> Self {
        let mut plant = AmascPlant::new(AmascParams::default()).unwrap();
        let r2 = plant.params().leg_radius_m;
        let w2 = match leg {
            Leg::Free => 0.0,
            Leg::Sine { amp_m, freq_hz } => amp_m * std::f64::consts::TAU * freq_hz / r2,
        };
        plant.set_state(AmascState { pretension_m: x3_m, leg_velocity_rad_per_s: w2, ..AmascState::default() }).unwrap();
        Self { plant, ctrl: SetpointController::new(), sp, t_s: 0.0, motor_work_j: 0.0, motor_gross_work_j: 0.0 }
    }

    pub fn measurement(&self) -> AmascMeasurement {
        AmascMeasurement::from_plant(self.plant.state(), self.plant.params())
    }

    fn leg_torque(&self, leg: Leg) -> f64 {
        let Leg::Sine { amp_m, freq_hz } = leg else {
            return 0.0;
        };
        let p = self.plant.params();
        let s = self.plant.state();
        let w = std::f64::consts::TAU * freq_hz;
        let th = |t: f64| amp_m / p.leg_radius_m * (w * t).sin();
        let dth = |t: f64| amp_m * w / p.leg_radius_m * (w * t).cos();
        let ddth = |t: f64| -amp_m * w * w / p.leg_radius_m * (w * t).sin();
        let tm = self.t_s + 0.5 * DT_PLANT_S;
        let wl = std::f64::consts::TAU * 200.0;
        let (kp, kd) = (p.leg_inertia_kg_m2 * wl * wl, 2.0 * p.leg_inertia_kg_m2 * wl);
        p.leg_inertia_kg_m2 * ddth(tm)
            + p.leg_damping_n_m_s_per_rad * dth(tm)
            + p.leg_radius_m * self.plant.spring_force_n()
            + kp * (th(self.t_s) - s.leg_angle_rad)
            + kd * (dth(self.t_s) - s.leg_velocity_rad_per_s)
    }

    /// One 1 kHz tick; `sample(t, state, F_eff)` after every plant step.
    pub fn tick(&mut self, cmd: &ImpedanceCommand, leg: Leg, mut sample: impl FnMut(f64, &AmascState, f64)) -> SetpointOutput {
        let m = self.measurement();
        let out = self.ctrl.step(&m, cmd, &self.sp, DT_CTRL_S).unwrap();
        for _ in 0..SUBSTEPS {
            let input = AmascInput {
                motor_torque_n_m: out.motor_torque_n_m,
                pretension_command_m: out.pretension.target_m,
                external_torque_n_m: self.leg_torque(leg),
                ..AmascInput::default()
            };
            let th1 = self.plant.state().motor_angle_rad;
            self.plant.step(&input, DT_PLANT_S).unwrap();
            let dw = out.motor_torque_n_m * (self.plant.state().motor_angle_rad - th1);
            self.motor_work_j += dw;
            self.motor_gross_work_j += dw.abs();
            self.t_s += DT_PLANT_S;
            sample(self.t_s, self.plant.state(), self.plant.spring_force_n());
        }
        out
    }
}

/// First harmonics of `x2` and `F_eff` at `freq_hz` over the samples given.
#[derive(Debug, Default, Clone, Copy)]
pub struct Harmonic {
    pub x_re: f64,
    pub x_im: f64,
    pub f_re: f64,
    pub f_im: f64,
}

impl Harmonic {
    pub fn add(&mut self, t: f64, freq_hz: f64, x: f64, f: f64) {
        let (s, c) = (std::f64::consts::TAU * freq_hz * t).sin_cos();
        self.x_re += x * c;
        self.x_im -= x * s;
        self.f_re += f * c;
        self.f_im -= f * s;
    }

    /// `F̂ / (Z* X̂)` with `Z* = K* + jω(b* − b2)` given as (re, im): magnitude and phase (deg).
    pub fn ratio_to(&self, z_re: f64, z_im: f64) -> (f64, f64) {
        let d = self.x_re * self.x_re + self.x_im * self.x_im;
        let (zr, zi) = ((self.f_re * self.x_re + self.f_im * self.x_im) / d, (self.f_im * self.x_re - self.f_re * self.x_im) / d);
        let dz = z_re * z_re + z_im * z_im;
        let re = (zr * z_re + zi * z_im) / dz;
        let im = (zi * z_re - zr * z_im) / dz;
        (re.hypot(im), im.atan2(re).to_degrees())
    }
}

/// Impedance ratio actual/desired at one frequency, leg imposed with amplitude `amp_m`, fixed
/// `x3`, `b* = b2` (so the desired force is `K* x2`). Returns (|ratio|, phase deg, net motor work
/// per cycle J, gross motor work per cycle J).
pub fn impedance_point(sp: &SetpointParams, x3_m: f64, k_star: f64, freq_hz: f64, amp_m: f64) -> (f64, f64, f64, f64) {
    impedance_point_damped(sp, x3_m, k_star, sp.leg_damping_n_s_per_m(), freq_hz, amp_m)
}

/// As [`impedance_point`] with a commanded damping `b*`: desired `Z* = K* + jω(b* − b2)`.
pub fn impedance_point_damped(sp: &SetpointParams, x3_m: f64, k_star: f64, b_star: f64, freq_hz: f64, amp_m: f64) -> (f64, f64, f64, f64) {
    let leg = Leg::Sine { amp_m, freq_hz };
    let mut rig = Rig::new(sp.clone(), x3_m, leg);
    let cmd = ImpedanceCommand {
        stiffness_n_per_m: k_star,
        damping_n_s_per_m: b_star,
        setpoint_m: 0.0,
        setpoint_velocity_m_per_s: 0.0,
        pretension_target_m: x3_m,
    };
    let period = 1.0 / freq_hz;
    let settle_cycles = (0.3 / period).ceil().max(1.0);
    let meas_cycles = (0.5 / period).ceil().max(2.0);
    let t0 = settle_cycles * period;
    let t1 = t0 + meas_cycles * period;
    let n_ticks = (t1 / DT_CTRL_S).round() as usize;
    let mut h = Harmonic::default();
    let r2 = rig.plant.params().leg_radius_m;
    let (mut w0, mut g0) = (0.0, 0.0);
    let mut started = false;
    for _ in 0..n_ticks {
        if !started && rig.t_s >= t0 - 1e-9 {
            started = true;
            w0 = rig.motor_work_j;
            g0 = rig.motor_gross_work_j;
        }
        let on = started;
        rig.tick(&cmd, leg, |t, s, f| {
            if on {
                h.add(t, freq_hz, s.leg_angle_rad * r2, f);
            }
        });
    }
    let w = std::f64::consts::TAU * freq_hz;
    let (mag, ph) = h.ratio_to(k_star, w * (b_star - sp.leg_damping_n_s_per_m()));
    (mag, ph, (rig.motor_work_j - w0) / meas_cycles, (rig.motor_gross_work_j - g0) / meas_cycles)
}

pub fn log_freqs(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64)).collect()
}
