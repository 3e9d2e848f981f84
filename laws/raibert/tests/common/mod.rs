//! Shared closed-loop harness for the raibert integration tests: the pure Raibert law (+ the pure
//! AMASC set-point law) on the pure hopper plant. Control 1 kHz, plant 10 kHz RK4 with event location.
#![allow(clippy::unwrap_used, clippy::expect_used, dead_code)]

use amasc_control::calibration::linear_plate_fit;
use amasc_control::{AmascMeasurement, ImpedanceCommand, KEffModel, SetpointController, SetpointParams};
use raibert::{HopCommand, HopMeasurement, HopOutput, KneeSpringMeasurement, Phase, RaibertController, RaibertParams};
use sim_plant::amasc::{AmascParams, CableSpring, PulleyFit, RUNNING_FIBERGLASS_RATE_N_PER_M};
use sim_plant::hopper::{HopperInput, HopperParams, HopperPlant, KneeModel, Terrain};

pub const CONTROL_DT: f64 = 1e-3;
pub const SUBSTEPS: usize = 10;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Knee {
    Amasc,
    Ideal,
}

/// `(t, phase, e, x1, x3, F_n, z_body, z_foot)`.
pub type TraceRow = (f64, Phase, f64, f64, f64, f64, f64, f64);

/// One completed hop.
#[derive(Debug, Clone, Copy)]
pub struct Hop {
    pub touchdown_s: f64,
    pub touchdown_x_m: f64,
    /// Hip (body) x at touchdown, m.
    pub touchdown_hip_x_m: f64,
    pub stance_s: f64,
    /// Apex body height of the flight before this touchdown, m.
    pub apex_m: f64,
    /// Body speed at that apex, m/s (includes the recoil of the leg swing).
    pub apex_speed_m_per_s: f64,
    /// Centre-of-mass forward speed of that flight, m/s (ballistic: constant in flight).
    pub flight_com_speed_m_per_s: f64,
    /// Leg stiffness command during the stance, N/m.
    pub leg_stiffness_n_per_m: f64,
    /// Stance extras (diagnostics).
    pub stance: StanceStats,
}

/// What one stance did (diagnostics).
#[derive(Debug, Clone, Copy, Default)]
pub struct StanceStats {
    /// Smallest leg extension `e`, m.
    pub min_extension_m: f64,
    /// Largest |knee deflection Δx|, m.
    pub max_deflection_m: f64,
    /// Pretension at touchdown / lift-off, m.
    pub x3_touchdown_m: f64,
    pub x3_liftoff_m: f64,
    /// Peak foot normal force, N.
    pub peak_force_n: f64,
    /// Largest penetration, m.
    pub max_penetration_m: f64,
    /// `ΔE` asked at the bottom, J, and the loss estimate then.
    pub energy_request_j: f64,
    pub loss_estimate_j: f64,
    /// Knee set-point commanded (thrust) and reached at lift-off, m.
    pub setpoint_cmd_m: f64,
    pub setpoint_liftoff_m: f64,
    /// Plant contact time inside the controller's stance, s; plant touchdowns in it.
    pub contact_s: f64,
    pub plant_touchdowns: u64,
    /// Mechanical energy (plant) at touchdown and lift-off, J.
    pub energy_touchdown_j: f64,
    pub energy_liftoff_j: f64,
    /// Vertical COM excursion (touchdown height − lowest), m.
    pub com_drop_m: f64,
    pub com_touchdown_m: f64,
    pub com_min_m: f64,
    /// Lift-off vertical / horizontal COM speed, m/s.
    pub liftoff_vz_m_per_s: f64,
    pub liftoff_vx_m_per_s: f64,
    /// Least squares of the knee force on its deflection through the origin, `F = K Δx`: sums.
    pub sff: f64,
    pub sfx: f64,
    pub sxx: f64,
    /// Small-signal `K_eff(x3, 0)` at the bottom, N/m.
    pub k_small_n_per_m: f64,
    /// Knee force at the largest deflection, N.
    pub force_at_max_n: f64,
    /// Controller's placement bias at touchdown, m.
    pub placement_bias_m: f64,
    /// Apex of the flight AFTER this stance, body height, m (filled on the next touchdown).
    pub next_apex_m: f64,
}

pub struct Sim {
    pub plant: HopperPlant,
    pub ctl: RaibertController,
    pub law: SetpointController,
    pub law_params: SetpointParams,
    pub fit: PulleyFit,
    pub spring: Option<CableSpring>,
    pub params: RaibertParams,
    pub knee: Knee,
    pub cmd: HopCommand,
    pub hops: Vec<Hop>,
    pub max_abs_pitch_after_s: (f64, f64),
    pub flight_max: f64,
    pub flight_max_speed: f64,
    pub flight_com_speed: f64,
    pub touchdown: Option<(f64, f64, f64, f64)>,
    pub pretension_cmd: f64,
    pub last_phase: Phase,
    pub cur: StanceStats,
    /// Hand the controller the knee's force, tangent stiffness and energy (AMASC spring model).
    pub knee_model: bool,
    /// Per-control-step trace `(t, phase, e, x1, x3, F_n, z_body, z_foot)` when `trace_on`.
    pub trace_on: bool,
    pub trace: Vec<TraceRow>,
}

impl Sim {
    pub fn new(knee: Knee, terrain: Terrain, params: RaibertParams) -> Self {
        let plant_params = HopperParams {
            knee: match knee {
                Knee::Amasc => KneeModel::Amasc(AmascParams::running()),
                Knee::Ideal => KneeModel::Ideal,
            },
            terrain,
            ..HopperParams::default()
        };
        let plant = HopperPlant::new(plant_params).unwrap();
        let fit = linear_plate_fit(RUNNING_FIBERGLASS_RATE_N_PER_M);
        let law_params = SetpointParams { k_eff_model: KEffModel::PulleySmallSignal, spring_fit: fit.clone(), ..SetpointParams::default() };
        law_params.validate().unwrap();
        params.validate().unwrap();
        let spring = match plant.params().knee {
            KneeModel::Amasc(a) => Some(a.cable_spring()),
            KneeModel::Ideal => None,
        };
        let pretension_cmd = plant.state().pretension_m;
        Self {
            plant,
            ctl: RaibertController::new(),
            law: SetpointController::new(),
            law_params,
            fit,
            spring,
            params,
            knee,
            cmd: HopCommand::default(),
            hops: Vec::new(),
            max_abs_pitch_after_s: (0.0, 0.0),
            flight_max: f64::NEG_INFINITY,
            flight_max_speed: 0.0,
            flight_com_speed: 0.0,
            touchdown: None,
            pretension_cmd,
            last_phase: Phase::Flight,
            cur: StanceStats::default(),
            knee_model: true,
            trace_on: false,
            trace: Vec::new(),
        }
    }

    pub fn measure(&self) -> HopMeasurement {
        let s = self.plant.state();
        let o = self.plant.observe();
        let (setpoint, stiffness) = match (&self.spring, &self.plant.params().knee) {
            (Some(sp), KneeModel::Amasc(a)) => (s.motor_angle_rad * a.motor_radius_m, sp.k_eff_n_per_m(s.pretension_m, 0.0)),
            _ => (s.ideal_setpoint_m, s.ideal_stiffness_n_per_m),
        };
        HopMeasurement {
            body_height_m: s.body_position_m[1],
            body_velocity_m_per_s: s.body_velocity_m_per_s,
            body_pitch_rad: s.body_pitch_rad,
            body_pitch_rate_rad_per_s: s.body_pitch_rate_rad_per_s,
            com_height_m: o.com_position_m[1],
            com_velocity_m_per_s: o.com_velocity_m_per_s,
            leg_angle_rad: o.leg_angle_rad,
            leg_angle_rate_rad_per_s: o.leg_angle_rate_rad_per_s,
            leg_length_m: o.leg_length_m,
            leg_extension_m: o.leg_extension_m,
            leg_extension_rate_m_per_s: o.leg_extension_rate_m_per_s,
            knee_setpoint_m: setpoint,
            knee_stiffness_n_per_m: stiffness,
            in_contact: o.in_contact,
            foot_normal_force_n: o.ground_normal_force_n,
            foot_penetration_m: o.penetration_m,
            foot_penetration_rate_m_per_s: if o.in_contact { -s.foot_velocity_m_per_s[1] } else { 0.0 },
        }
    }

    /// The knee's force, tangent stiffness and energy (the AMASC's own spring model).
    pub fn knee(&self) -> KneeSpringMeasurement {
        let s = self.plant.state();
        match (&self.spring, &self.plant.params().knee, self.knee_model) {
            (Some(sp), KneeModel::Amasc(_), true) => {
                let dx = self.plant.observe().knee_deflection_m;
                KneeSpringMeasurement {
                    force_n: -sp.f_eff_n(s.pretension_m, dx),
                    tangent_stiffness_n_per_m: sp.k_eff_n_per_m(s.pretension_m, dx),
                    energy_j: sp.pair_energy_j(s.pretension_m, dx) - sp.pair_energy_j(s.pretension_m, 0.0),
                    valid: true,
                }
            }
            _ => KneeSpringMeasurement::default(),
        }
    }

    /// Runs `duration_s`; returns false if the plant refused a step (fell).
    pub fn run(&mut self, duration_s: f64) -> bool {
        let n = (duration_s / CONTROL_DT).round() as usize;
        for _ in 0..n {
            let m = self.measure();
            let out = self.ctl.step_with_knee(&m, &self.knee(), &self.cmd, &self.params, CONTROL_DT).unwrap();
            let mut input = HopperInput {
                hip_torque_n_m: out.hip_torque_n_m,
                ideal_stiffness_n_per_m: out.knee_stiffness_n_per_m,
                ideal_setpoint_m: out.knee_setpoint_m,
                pretension_command_m: self.pretension_cmd,
                ..HopperInput::default()
            };
            if self.knee == Knee::Amasc {
                // Stiffness → pretension (the AMASC scheduler's job), only when the command moves
                // (the Raibert law changes K* in flight only).
                let x3 = self.fit.pretension_for_stiffness(out.knee_stiffness_n_per_m, [0.04, 0.12]).unwrap_or(self.pretension_cmd);
                let s = self.plant.state();
                let a = match self.plant.params().knee {
                    KneeModel::Amasc(a) => a,
                    KneeModel::Ideal => unreachable!(),
                };
                let meas = AmascMeasurement {
                    motor_position_m: s.motor_angle_rad * a.motor_radius_m,
                    motor_velocity_m_per_s: s.motor_velocity_rad_per_s * a.motor_radius_m,
                    leg_position_m: m.leg_extension_m,
                    leg_velocity_m_per_s: m.leg_extension_rate_m_per_s,
                    leg_acceleration_m_per_s2: None,
                    pretension_m: s.pretension_m,
                    pretension_velocity_m_per_s: s.pretension_velocity_m_per_s,
                };
                let imp = ImpedanceCommand {
                    stiffness_n_per_m: out.knee_stiffness_n_per_m,
                    damping_n_s_per_m: out.knee_damping_n_s_per_m,
                    setpoint_m: out.knee_setpoint_m,
                    setpoint_velocity_m_per_s: 0.0,
                    pretension_target_m: x3,
                };
                let law = self.law.step(&meas, &imp, &self.law_params, CONTROL_DT).unwrap();
                input.motor_torque_n_m = law.motor_torque_n_m;
                self.pretension_cmd = law.pretension.target_m;
                input.pretension_command_m = self.pretension_cmd;
            }
            for _ in 0..SUBSTEPS {
                if self.plant.step(&input, CONTROL_DT / SUBSTEPS as f64).is_err() {
                    return false;
                }
            }
            self.bookkeep(self.last_phase != Phase::Flight, &out);
            self.last_phase = out.phase;
        }
        true
    }

    /// Stance = the controller's compression + thrust (a foot rebound does not split it).
    pub fn bookkeep(&mut self, was_in_contact: bool, out: &HopOutput) {
        let in_contact = out.phase != Phase::Flight;
        let k_leg = out.knee_stiffness_n_per_m;
        let s = *self.plant.state();
        let o = self.plant.observe();
        let x1 = self.measure().knee_setpoint_m;
        if self.trace_on {
            self.trace.push((
                s.time_s,
                out.phase,
                o.leg_extension_m,
                x1,
                s.pretension_m,
                o.ground_normal_force_n,
                s.body_position_m[1],
                s.foot_position_m[1],
            ));
        }
        if !in_contact && s.body_position_m[1] > self.flight_max {
            self.flight_max = s.body_position_m[1];
            self.flight_max_speed = s.body_velocity_m_per_s[0];
            self.flight_com_speed = o.com_velocity_m_per_s[0];
        }
        if !was_in_contact && in_contact {
            self.touchdown = Some((s.time_s, s.foot_position_m[0], k_leg, s.body_position_m[0]));
            if let Some(h) = self.hops.last_mut() {
                h.stance.next_apex_m = self.flight_max;
            }
            self.cur = StanceStats {
                min_extension_m: f64::INFINITY,
                x3_touchdown_m: s.pretension_m,
                energy_touchdown_j: self.plant.energy().total_j(),
                com_touchdown_m: o.com_position_m[1],
                com_min_m: f64::INFINITY,
                ..StanceStats::default()
            };
            self.cur.plant_touchdowns = s.touchdowns;
            self.cur.placement_bias_m = self.ctl.snapshot().placement_bias_m;
        }
        if in_contact {
            let b2 = self.plant.params().leg_damping_n_s_per_m;
            let k_small = self.measure().knee_stiffness_n_per_m;
            let c = &mut self.cur;
            c.min_extension_m = c.min_extension_m.min(o.leg_extension_m);
            if o.knee_deflection_m.abs() > c.max_deflection_m {
                c.max_deflection_m = o.knee_deflection_m.abs();
                c.force_at_max_n = -o.leg_axial_force_n - b2 * o.leg_extension_rate_m_per_s;
                c.k_small_n_per_m = k_small;
            }
            if o.in_contact {
                // Spring force only (axial = −F_eff − b2 ė).
                let f = -o.leg_axial_force_n - b2 * o.leg_extension_rate_m_per_s;
                let x = o.knee_deflection_m;
                c.sfx += f * x;
                c.sxx += x * x;
                c.sff += f * f;
            }
            c.peak_force_n = c.peak_force_n.max(o.ground_normal_force_n);
            c.max_penetration_m = c.max_penetration_m.max(o.penetration_m);
            c.com_min_m = c.com_min_m.min(o.com_position_m[1]);
            if o.in_contact {
                c.contact_s += CONTROL_DT;
            }
            if out.phase == Phase::Thrust && c.setpoint_cmd_m == 0.0 {
                c.setpoint_cmd_m = out.knee_setpoint_m;
                c.energy_request_j = out.energy_request_j;
                c.loss_estimate_j = self.ctl.snapshot().loss_estimate_j;
            }
        }
        if was_in_contact && !in_contact {
            if let Some((t, x, k, xh)) = self.touchdown.take() {
                let mut st = self.cur;
                st.x3_liftoff_m = s.pretension_m;
                st.setpoint_liftoff_m = x1;
                st.energy_liftoff_j = self.plant.energy().total_j();
                st.com_drop_m = st.com_touchdown_m - st.com_min_m;
                st.liftoff_vz_m_per_s = o.com_velocity_m_per_s[1];
                st.liftoff_vx_m_per_s = o.com_velocity_m_per_s[0];
                st.plant_touchdowns = s.touchdowns - st.plant_touchdowns + 1;
                self.hops.push(Hop {
                    touchdown_s: t,
                    touchdown_x_m: x,
                    touchdown_hip_x_m: xh,
                    stance_s: s.time_s - t,
                    apex_m: self.flight_max,
                    apex_speed_m_per_s: self.flight_max_speed,
                    flight_com_speed_m_per_s: self.flight_com_speed,
                    leg_stiffness_n_per_m: k,
                    stance: st,
                });
            }
            self.flight_max = f64::NEG_INFINITY;
        }
        if s.time_s >= self.max_abs_pitch_after_s.0 {
            self.max_abs_pitch_after_s.1 = self.max_abs_pitch_after_s.1.max(s.body_pitch_rad.abs());
        }
    }

    /// Prints one line per hop from index `from`.
    pub fn print_hops(&self, from: usize) {
        for (i, h) in self.hops.iter().enumerate().skip(from) {
            let c = &h.stance;
            println!(
                "  hop {i:3} td {:7.3}s x {:6.3} T_s {:.4} contact {:.4} tds {} apex {:.4} next {:.4} v {:.3} K {:5.0} x3 {:.4}->{:.4} e_min {:+.4} dxmax {:.4} Fpk {:6.0} pen {:.4} dE {:+6.1} loss {:+6.1} s* {:+.4} s_lo {:+.4} E {:7.1}->{:7.1} drop {:.4} vz_lo {:.3} | K_ss {:5.0} K_ls {:5.0} K_sec {:5.0}",
                h.touchdown_s, h.touchdown_x_m, h.stance_s, c.contact_s, c.plant_touchdowns, h.apex_m, c.next_apex_m,
                h.apex_speed_m_per_s, h.leg_stiffness_n_per_m, c.x3_touchdown_m, c.x3_liftoff_m,
                c.min_extension_m, c.max_deflection_m, c.peak_force_n, c.max_penetration_m,
                c.energy_request_j, c.loss_estimate_j, c.setpoint_cmd_m, c.setpoint_liftoff_m,
                c.energy_touchdown_j, c.energy_liftoff_j, c.com_drop_m, c.liftoff_vz_m_per_s,
                c.k_small_n_per_m, -c.sfx / c.sxx.max(1e-12), c.force_at_max_n / c.max_deflection_m.max(1e-9)
            );
        }
    }

    /// Mechanical cost of transport, net actuator work / (M g distance).
    pub fn cot(&self, work0_j: f64, x0_m: f64) -> f64 {
        let s = self.plant.state();
        let d = (s.body_position_m[0] - x0_m).abs();
        (s.ledger.work_total_j() - work0_j) / (self.plant.params().total_mass_kg() * 9.81 * d)
    }
}

/// Average forward speed of each stride (hip travel touchdown to touchdown / period), m/s:
/// entry i is the stride that begins with hop i.
pub fn stride_speeds(hops: &[Hop]) -> Vec<f64> {
    hops.windows(2).map(|w| (w[1].touchdown_hip_x_m - w[0].touchdown_hip_x_m) / (w[1].touchdown_s - w[0].touchdown_s)).collect()
}

pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}
