//! Experiments of the AMASC (issue 4; seed 001 §4, seed 000 Fig. 10), each run through the multi-process
//! stack in lockstep (`amasc_plant` → `stiffness_scheduler_node` → `amasc_setpoint_node` → plant) and
//! analysed from the recorded bag.
//!
//! * `amasc_static_fit` — §4.1 / Fig. 12: the load-cell fits (pure; uses `sim_plant::amasc`).
//! * `amasc_step` — Fig. 13(a): set-point step with K* = K_eff; the motor command tracks x2* (x1* = x2*).
//! * `amasc_bode` — Fig. 13(b): motor position imposed (multisine), leg over motor FRF at three
//!   pretensions; natural frequency vs sqrt(K_eff/M2).
//! * `amasc_impedance_ratio` — Fig. 14 / seed 000 Fig. 10: leg imposed, stepped sine 50 → 0.5 Hz, actual
//!   over desired impedance for K* = K_eff, 2 K_eff, 0.5 K_eff.
//! * `amasc_stiffness_tracking` — K* stepped across (and beyond) the range; achieved stiffness, emulation.
//! * `amasc_motor_work` — motor work per cycle at 3 Hz, tuned vs mistuned.
//!
//! Constants of the plant the analysis needs (Table 3): `J2 = 0.085 kg m²`, `r2 = 0.1 m` → `M2 = 8.5 kg`,
//! `B2 = 0.38 N m s/rad` → `b2 = 38 N s/m`. The stepped-sine schedule is recomputed here exactly as
//! `sim_plant::amasc::ImposedMotion::segments` does (this crate does not depend on sim-plant).

use std::f64::consts::TAU;

use anyhow::{bail, Context as _};
use tendon_msgs::msg::{AmascImpedance, AmascState, AmascStatus};

use crate::args;
use crate::targets::{flag, Record};
use crate::{Chart, Ctx, Experiment, Results, Series, StackRun};

pub const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "amasc_static_fit",
        issue: 4,
        about: "§4.1 / Fig. 12: simulated load cell, 3-term, 14-term and eq. (11) fits; a1 recovery (pure, no stack)",
        run: static_fit,
        figures: &["error_three_term", "error_14_term", "seeds_ordered", "a1_recovered"],
    },
    Experiment {
        name: "amasc_step",
        issue: 4,
        about: "Fig. 13(a): set-point step with K* = K_eff; motor command tracks x2* (x1* = x2*)",
        run: step,
        figures: &["motor_target_equals_setpoint", "tuned_every_tick", "motor_final_error", "motor_rise_time", "leg_final_error"],
    },
    Experiment {
        name: "amasc_bode",
        issue: 4,
        about: "Fig. 13(b): leg/motor position FRF (motor imposed) at three pretensions; resonance vs sqrt(K_eff/M2)",
        run: bode,
        figures: &["natural_frequency"],
    },
    Experiment {
        name: "amasc_impedance_ratio",
        issue: 4,
        about: "Fig. 14 / seed 000 Fig. 10: actual/desired impedance, leg imposed 0.5-50 Hz, K* = K_eff, 2 K_eff, 0.5 K_eff",
        run: impedance_ratio,
        figures: &["tuned_magnitude_error", "tuned_phase_error", "frequency_points", "mistuned_low_frequency", "mistuned_high_frequency"],
    },
    Experiment {
        name: "amasc_stiffness_tracking",
        issue: 4,
        about: "K* stepped across and beyond the range: achieved K_eff vs K*, emulated low-frequency impedance",
        run: stiffness_tracking,
        figures: &["inversion_error", "rclpy_inversion_error", "emulated_impedance", "emulating"],
    },
    Experiment {
        name: "amasc_motor_work",
        issue: 4,
        about: "seed 000 III-B: motor work per cycle at 3 Hz, tuned vs mistuned",
        run: motor_work,
        figures: &["work_tuned_over_stiff", "work_tuned_over_soft", "work_tuned_over_spring_energy"],
    },
];

/// Table 3: `M2 = J2 / r2²`, kg.
const LEG_MASS_KG: f64 = 0.085 / (0.1 * 0.1);
/// Table 3: `b2 = B2 / r2²`, N s/m.
const LEG_DAMPING_N_S_PER_M: f64 = 0.38 / (0.1 * 0.1);
const CONFIG: &str = "amasc_bench.yaml";

fn t_s(s: &AmascState) -> f64 {
    tendon_msgs::time_to_ns(&s.header.stamp) as f64 * 1e-9
}

/// Complex first harmonic (re, im) of `y` at `f_hz` over samples with `t0 <= t < t1`: the
/// least-squares sine of `sim_plant::ident::sine_fit` (with offset) as the phasor `A e^{iφ}` of
/// `y ≈ A cos(ωt + φ)`. NaN when the window cannot be fitted.
fn harmonic(t: &[f64], y: &[f64], f_hz: f64, t0: f64, t1: f64) -> (f64, f64) {
    let (tw, yw): (Vec<f64>, Vec<f64>) =
        t.iter().zip(y).filter(|(&ti, _)| ti >= t0 - 1e-9 && ti < t1 - 1e-9).map(|(&a, &b)| (a, b)).unzip();
    match sim_plant::ident::sine_fit(&tw, &yw, f_hz) {
        // y = s sin ωt + c cos ωt + o = A cos(ωt + φ) with A cos φ = c, A sin φ = −s.
        Ok(fit) => (fit.cos_coeff, -fit.sin_coeff),
        Err(_) => (f64::NAN, f64::NAN),
    }
}

/// `a / b` for complex (re, im) pairs.
fn cdiv(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let d = b.0 * b.0 + b.1 * b.1;
    ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
}

fn mag_deg(z: (f64, f64)) -> (f64, f64) {
    (z.0.hypot(z.1), z.1.atan2(z.0).to_degrees())
}

/// One stepped-sine segment: (frequency Hz, segment start s, measure start s, end s).
#[derive(Debug, Clone, Copy, serde::Serialize)]
struct Segment {
    frequency_hz: f64,
    start_s: f64,
    measure_start_s: f64,
    end_s: f64,
}

/// `sim_plant::amasc::ImposedMotion::segments` for the stepped sine.
fn segments(start_hz: f64, stop_hz: f64, points: u32, settle_s: f64, measure_cycles: u32, min_measure_s: f64) -> Vec<Segment> {
    let n = points.max(2) as usize;
    let mut t = 0.0;
    let mut out = Vec::new();
    for i in 0..n {
        let f = start_hz * (stop_hz / start_hz).powf(i as f64 / (n - 1) as f64);
        let period = 1.0 / f;
        let settle = (settle_s / period).round() * period;
        let cycles = (measure_cycles as f64).max((min_measure_s / period).ceil());
        let seg = Segment { frequency_hz: f, start_s: t, measure_start_s: t + settle, end_s: t + settle + cycles * period };
        t = seg.end_s;
        out.push(seg);
    }
    out
}

fn states(run: &StackRun) -> anyhow::Result<Vec<AmascState>> {
    let s: Vec<AmascState> = run.messages("/amasc/state")?;
    if s.len() < 10 {
        bail!("only {} AMASC states recorded in {}", s.len(), run.bag.display());
    }
    Ok(s)
}

fn s(v: f64) -> String {
    format!("{v}")
}

/// Params for a leg-imposed run at x3 = 0.08 m with K* = `factor` K_eff and the pretension held (Fig. 14:
/// the set-point law in `fixed` mode, K* relative to its K_eff(x3)).
fn leg_imposed_params(factor: f64, extra: &[(&str, &str, String)]) -> Vec<(&'static str, String, String)> {
    let mut p: Vec<(&'static str, String, String)> = vec![
        ("setpoint_controller", "impedance_source".into(), "fixed".into()),
        ("setpoint_controller", "fixed.stiffness_n_per_m".into(), s(factor)),
        ("setpoint_controller", "fixed.stiffness_relative".into(), "true".into()),
        ("setpoint_controller", "fixed.damping_n_s_per_m".into(), s(LEG_DAMPING_N_S_PER_M)),
        ("setpoint_controller", "fixed.pretension_target_m".into(), s(X3_M)),
    ];
    for (_, k, v) in extra {
        p.push(("plant", k.to_string(), v.clone()));
    }
    p
}

fn launch(
    ctx: &mut Ctx,
    label: &str,
    config: &str,
    args: &[(&str, String)],
    params: &[(&'static str, String, String)],
) -> anyhow::Result<StackRun> {
    let p: Vec<(&str, &str, String)> = params.iter().map(|(n, k, v)| (*n, k.as_str(), v.clone())).collect();
    ctx.launch(label, config, args, &p)
}

// ---------------------------------------------------------------------------------------------------
// Experiment 3: impedance ratio.

const SWEEP: (f64, f64, u32, f64, u32, f64) = (50.0, 0.5, 12, 0.15, 1, 0.2);
const LEG_AMPLITUDE_M: f64 = 0.005;
const X3_M: f64 = 0.08;

struct RatioRun {
    factor: f64,
    k_star: f64,
    k_phys: f64,
    rows: Vec<(f64, f64, f64)>,
}

fn ratio_run(ctx: &mut Ctx, label: &str, factor: f64, segs: &[Segment]) -> anyhow::Result<RatioRun> {
    let (f0, f1, n, settle, cycles, min_s) = SWEEP;
    let dur = segs.last().map_or(1.0, |s| s.end_s) + 0.01;
    let plant = [
        ("plant", "imposed.kind", "stepped_sine".to_string()),
        ("plant", "imposed.amplitude_m", s(LEG_AMPLITUDE_M)),
        ("plant", "imposed.sweep_start_hz", s(f0)),
        ("plant", "imposed.sweep_stop_hz", s(f1)),
        ("plant", "imposed.sweep_points", n.to_string()),
        ("plant", "imposed.settle_s", s(settle)),
        ("plant", "imposed.measure_cycles", cycles.to_string()),
        ("plant", "imposed.min_measure_s", s(min_s)),
    ];
    let params = leg_imposed_params(factor, &plant);
    let run = launch(
        ctx,
        label,
        CONFIG,
        &[("sim_duration_s", format!("{dur:.3}")), ("plant_mode", "leg_imposed".into()), ("initial_pretension_m", s(X3_M))],
        &params,
    )?;
    let st = states(&run)?;
    let status: Vec<AmascStatus> = run.messages("/amasc/status")?;
    let k_star = status.last().map(|i| i.applied_stiffness_n_per_m).context("no status recorded")?;
    let t: Vec<f64> = st.iter().map(t_s).collect();
    let x2: Vec<f64> = st.iter().map(|s| s.leg_position_m).collect();
    let f: Vec<f64> = st.iter().map(|s| s.spring_force_n).collect();
    let k_phys = st.last().map_or(f64::NAN, |s| s.small_signal_stiffness_n_per_m);
    let mut rows = Vec::new();
    for sg in segs {
        let hx = harmonic(&t, &x2, sg.frequency_hz, sg.measure_start_s, sg.end_s);
        let hf = harmonic(&t, &f, sg.frequency_hz, sg.measure_start_s, sg.end_s);
        // Desired Z* = K* + jω(b* − b2) = K* (b* = b2).
        let z = cdiv(hf, hx);
        let (m, ph) = mag_deg((z.0 / k_star, z.1 / k_star));
        rows.push((sg.frequency_hz, m, ph));
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(RatioRun { factor, k_star, k_phys, rows })
}

fn impedance_ratio(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("amasc_impedance_ratio");
    let (f0, f1, n, settle, cycles, min_s) = SWEEP;
    let segs = segments(f0, f1, n, settle, cycles, min_s);
    let mut runs = Vec::new();
    for (label, factor) in [("tuned", 1.0), ("stiff_2x", 2.0), ("soft_0p5x", 0.5)] {
        runs.push(ratio_run(ctx, label, factor, &segs)?);
    }
    let mut mag = Chart::new("AMASC actual / desired impedance (leg imposed, x3 = 0.08 m)", "frequency (Hz)", "|Z / Z*|").log_x();
    let mut pha = Chart::new("phase", "frequency (Hz)", "phase (deg)").log_x();
    for run in &runs {
        let lbl = format!("K* = {} K_eff ({:.0} N/m)", run.factor, run.k_star);
        mag.series.push(Series::line(&lbl, run.rows.iter().map(|x| (x.0, x.1)).collect()));
        pha.series.push(Series::line(&lbl, run.rows.iter().map(|x| (x.0, x.2)).collect()));
        if run.factor != 1.0 {
            let hf = run.k_phys / run.k_star;
            mag.series.push(Series::reference(&format!("K_eff/K* = {hf:.3}"), vec![(f0.min(f1), hf), (f0.max(f1), hf)]));
        }
        r.data(
            &format!("rows_factor_{}", run.factor),
            run.rows.iter().map(|x| serde_json::json!({"frequency_hz": x.0, "magnitude": x.1, "phase_deg": x.2})).collect::<Vec<_>>(),
        );
        r.data(&format!("k_star_factor_{}", run.factor), run.k_star);
        r.data("k_eff_physical_small_signal_n_per_m", run.k_phys);
        if run.factor == 1.0 {
            let worst_mag = run.rows.iter().map(|x| (x.1 - 1.0).abs()).fold(0.0, f64::max);
            let worst_ph = run.rows.iter().map(|x| x.2.abs()).fold(0.0, f64::max);
            r.record("tuned_magnitude_error", worst_mag)?;
            r.record("tuned_phase_error", worst_ph)?;
            r.record("frequency_points", run.rows.len() as f64)?;
        } else {
            let lo = run.rows.first().map_or(f64::NAN, |x| x.1);
            let hi = run.rows.last().map_or(f64::NAN, |x| x.1);
            let hf = run.k_phys / run.k_star;
            r.record_with("mistuned_low_frequency", lo, args![factor = run.factor])?;
            r.record_with("mistuned_high_frequency", hi, args![factor = run.factor, k_eff_over_k_star = hf])?;
        }
    }
    r.note(format!(
        "Leg position imposed (plant_mode leg_imposed) as a stepped sine {f1}-{f0} Hz, {n} log-spaced points swept downwards, amplitude {LEG_AMPLITUDE_M} m, \
         x3 = {X3_M} m; Z = F_eff/x2 from first harmonics over whole cycles; Z* = K* (b* = b2). K_eff in the law: small-deflection 3-term calibration. \
         The high-frequency limit uses the plant's small-signal spring stiffness K_eff = dF_eff/d(dx) at (x3, 0)."
    ));
    ctx.plot(&mut r, "impedance_ratio.png", &[mag, pha])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------------
// Experiment 2: Bode of leg over motor position (motor imposed).

const BODE_SETTLE_S: f64 = 3.0;
const BODE_PERIOD_S: f64 = 4.0;

fn bode(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("amasc_bode");
    let mut mag = Chart::new("AMASC bench: leg / motor position (motor imposed, multisine)", "frequency (Hz)", "|x2 / x1|").log_x().log_y();
    let mut pha = Chart::new("phase", "frequency (Hz)", "phase (deg)").log_x();
    for x3 in [0.06, 0.09, 0.12] {
        let label = format!("x3_{:.0}mm", x3 * 1000.0);
        let run = ctx.launch(
            &label,
            "amasc_motor_bench.yaml",
            &[("sim_duration_s", format!("{:.3}", BODE_SETTLE_S + BODE_PERIOD_S + 0.01)), ("initial_pretension_m", s(x3))],
            &[("plant", "imposed.period_s", s(BODE_PERIOD_S))],
        )?;
        let st = states(&run)?;
        let t: Vec<f64> = st.iter().map(t_s).collect();
        let x1: Vec<f64> = st.iter().map(|s| s.motor_position_m).collect();
        let x2: Vec<f64> = st.iter().map(|s| s.leg_position_m).collect();
        let k_small = st.last().map_or(f64::NAN, |s| s.small_signal_stiffness_n_per_m);
        let status: Vec<AmascStatus> = run.messages("/amasc/status")?;
        let k_fit = status.last().map_or(f64::NAN, |s| s.k_eff_n_per_m);
        // Lines of the multisine: k / T in [0.5, 6] Hz.
        let (t0, t1) = (BODE_SETTLE_S, BODE_SETTLE_S + BODE_PERIOD_S);
        let mut rows = Vec::new();
        let k0 = (0.5 * BODE_PERIOD_S).ceil() as u32;
        let k1 = (6.0 * BODE_PERIOD_S).floor() as u32;
        for k in k0..=k1 {
            let f = k as f64 / BODE_PERIOD_S;
            let h = cdiv(harmonic(&t, &x2, f, t0, t1), harmonic(&t, &x1, f, t0, t1));
            rows.push((f, h));
        }
        // H = K / (K − M ω² + j b ω)  ⇒  Re(1/H) = 1 − (M/K) ω²: least squares for M/K.
        let (mut num, mut den) = (0.0, 0.0);
        for (f, h) in &rows {
            let w2 = (TAU * f).powi(2);
            let inv = cdiv((1.0, 0.0), *h);
            num += (1.0 - inv.0) * w2;
            den += w2 * w2;
        }
        let f_n = 1.0 / (num / den).sqrt() / TAU;
        let f_pred = (k_small / LEG_MASS_KG).sqrt() / TAU;
        let f_pred_fit = (k_fit / LEG_MASS_KG).sqrt() / TAU;
        let (f_peak, _) = rows.iter().map(|(f, h)| (*f, mag_deg(*h).0)).fold((f64::NAN, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        r.record_with("natural_frequency", f_n, args![x3 = x3, f_pred = f_pred])?;
        r.data(&label, serde_json::json!({
            "k_eff_small_signal_n_per_m": k_small,
            "k_eff_three_term_law_n_per_m": k_fit,
            "natural_frequency_fit_hz": f_n,
            "sqrt_keff_over_m2_hz": f_pred,
            "sqrt_keff_3term_over_m2_hz": f_pred_fit,
            "peak_line_hz": f_peak,
            "rows": rows.iter().map(|(f, h)| { let (m, p) = mag_deg(*h); serde_json::json!({"frequency_hz": f, "magnitude": m, "phase_deg": p}) }).collect::<Vec<_>>(),
        }));
        r.note(format!(
            "x3 = {x3} m: K_eff (small signal) {k_small:.1} N/m -> sqrt(K_eff/M2) = {f_pred:.3} Hz; fitted natural frequency {f_n:.3} Hz; \
             3-term law K_eff {k_fit:.1} N/m -> {f_pred_fit:.3} Hz; largest |H| on the 0.25 Hz grid at {f_peak:.2} Hz (damped peak lies below f_n)."
        ));
        let lbl = format!("x3 = {x3} m");
        mag.series.push(Series::line(&lbl, rows.iter().map(|(f, h)| (*f, mag_deg(*h).0)).collect()));
        pha.series.push(Series::line(&lbl, rows.iter().map(|(f, h)| (*f, mag_deg(*h).1)).collect()));
        mag.series.push(Series::reference(&format!("sqrt(K_eff/M2) = {f_pred:.2} Hz"), vec![(f_pred, 0.3), (f_pred, 5.0)]));
    }
    r.note(format!(
        "Motor position imposed (plant_mode bench) as a Schroeder multisine, 2 mm rms, lines 0.5-6 Hz every {} Hz; {BODE_SETTLE_S} s settling, \
         one {BODE_PERIOD_S} s period analysed; M2 = J2/r2^2 = {LEG_MASS_KG} kg (Table 3).",
        1.0 / BODE_PERIOD_S
    ));
    ctx.plot(&mut r, "bode.png", &[mag, pha])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------------
// Experiment 1: set-point step.

const STEP_M: f64 = 0.01;
const STEP_AT_S: f64 = 0.5;

fn step(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("amasc_step");
    let dur = 2.5;
    let params: Vec<(&'static str, String, String)> = vec![
        ("stiffness_scheduler", "direct.time_s".into(), format!("[0.0, {STEP_AT_S}]")),
        ("stiffness_scheduler", "direct.stiffness_n_per_m".into(), "[0.0, 0.0]".into()),
        ("stiffness_scheduler", "direct.setpoint_m".into(), format!("[0.0, {STEP_M}]")),
    ];
    let run = launch(ctx, "step", CONFIG, &[("sim_duration_s", s(dur)), ("initial_pretension_m", s(X3_M))], &params)?;
    let st = states(&run)?;
    let status: Vec<AmascStatus> = run.messages("/amasc/status")?;
    let mut imp: Vec<AmascImpedance> = run.messages("/amasc/impedance")?;
    // By stamp, not by the recorder's arrival order.
    imp.sort_by_key(|i| tendon_msgs::time_to_ns(&i.header.stamp));
    let n = status.len().min(imp.len());
    if n < 100 {
        bail!("only {n} status/impedance messages");
    }
    let mut worst = 0.0f64;
    let mut tuned = true;
    for (s1, i) in status.iter().zip(&imp).take(n) {
        worst = worst.max((s1.motor_position_target_m - i.setpoint_m).abs());
        tuned &= s1.emulation_status == "tuned";
    }
    let t: Vec<f64> = st.iter().map(t_s).collect();
    let last = st.last().context("no state")?;
    let rise = st.iter().find(|s| t_s(s) > STEP_AT_S && s.motor_position_m >= 0.9 * STEP_M).map(|s| t_s(s) - STEP_AT_S);
    let overshoot = st.iter().map(|s| s.leg_position_m).fold(f64::MIN, f64::max) / STEP_M - 1.0;
    r.record("motor_target_equals_setpoint", worst)?;
    r.record("tuned_every_tick", flag(tuned))?;
    r.record("motor_final_error", (last.motor_position_m - STEP_M).abs())?;
    r.record("motor_rise_time", rise.unwrap_or(f64::NAN))?;
    r.record_with("leg_final_error", (last.leg_position_m - STEP_M).abs(), args![tenth_of_step = 0.1 * STEP_M])?;
    r.data("leg_overshoot_fraction", overshoot);
    r.data("k_eff_law_n_per_m", status.last().map(|s| s.k_eff_n_per_m));
    r.note(format!(
        "Full plant, leg free, x3 = {X3_M} m; x2* steps 0 -> {STEP_M} m at {STEP_AT_S} s with K* = K_eff, b* = b2: eq. (7) gives x1* = x2*, so the motor \
         moves to the set-point and the leg follows through the springs (lightly damped, b2 only). Leg overshoot {:.1}%.",
        overshoot * 100.0
    ));
    let chart = Chart::new("AMASC set-point step (Fig. 13(a))", "time (s)", "position (m)")
        .with(Series::xy("motor x1", &t, &st.iter().map(|s| s.motor_position_m).collect::<Vec<_>>(), super::Style::Line))
        .with(Series::xy("leg x2", &t, &st.iter().map(|s| s.leg_position_m).collect::<Vec<_>>(), super::Style::Line))
        .with(Series::xy(
            "x1* (eq. 7)",
            &status.iter().map(|s| tendon_msgs::time_to_ns(&s.header.stamp) as f64 * 1e-9).collect::<Vec<_>>(),
            &status.iter().map(|s| s.motor_position_target_m).collect::<Vec<_>>(),
            super::Style::Reference,
        ));
    let torque = Chart::new("motor torque", "time (s)", "tau1 (N m)").with(Series::xy(
        "tau1",
        &t,
        &st.iter().map(|s| s.motor_torque_n_m).collect::<Vec<_>>(),
        super::Style::Line,
    ));
    ctx.plot(&mut r, "step.png", &[chart, torque])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------------
// Experiment 5: motor work per cycle at 3 Hz.

fn motor_work(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("amasc_motor_work");
    let f = 3.0;
    let (settle, cycles) = (0.3, 3.0);
    let (t0, t1) = (settle, settle + cycles / f);
    let mut gross = Vec::new();
    let mut k_eff = f64::NAN;
    for (label, factor) in [("tuned", 1.0), ("stiff_2x", 2.0), ("soft_0p5x", 0.5)] {
        let plant = [
            ("plant", "imposed.kind", "sine".to_string()),
            ("plant", "imposed.amplitude_m", s(LEG_AMPLITUDE_M)),
            ("plant", "imposed.frequency_hz", s(f)),
        ];
        let params = leg_imposed_params(factor, &plant);
        let run = launch(
            ctx,
            label,
            CONFIG,
            &[("sim_duration_s", format!("{:.3}", t1 + 0.01)), ("plant_mode", "leg_imposed".into()), ("initial_pretension_m", s(X3_M))],
            &params,
        )?;
        let st = states(&run)?;
        let status: Vec<AmascStatus> = run.messages("/amasc/status")?;
        k_eff = status.last().map_or(f64::NAN, |s| s.k_eff_n_per_m);
        // τ1 is held over each 1 ms tick: W = Σ τ1(t_k) (θ1(t_{k+1}) − θ1(t_k)).
        let (mut net, mut g) = (0.0, 0.0);
        for w in st.windows(2) {
            let t = t_s(&w[0]);
            if t >= t0 - 1e-9 && t < t1 - 1e-9 {
                let dw = w[1].motor_torque_n_m * (w[1].motor_angle_rad - w[0].motor_angle_rad);
                net += dw;
                g += dw.abs();
            }
        }
        let (net, g) = (net / cycles, g / cycles);
        r.data(&format!("{label}_net_work_per_cycle_j"), net);
        r.data(&format!("{label}_gross_work_per_cycle_j"), g);
        r.note(format!("K* = {factor} K_eff: motor work per cycle net {net:+.4e} J, gross {g:.4e} J"));
        gross.push(g);
    }
    let spring = 0.5 * k_eff * LEG_AMPLITUDE_M * LEG_AMPLITUDE_M;
    r.data("peak_spring_energy_j", spring);
    r.record("work_tuned_over_stiff", gross[0] / gross[1])?;
    r.record("work_tuned_over_soft", gross[0] / gross[2])?;
    r.record("work_tuned_over_spring_energy", gross[0] / spring)?;
    r.note(format!(
        "Leg imposed, {f} Hz, {LEG_AMPLITUDE_M} m, x3 = {X3_M} m, {cycles} cycles after {settle} s. The tuned motor only fights the 1 ms hold of the \
         spring cancellation; mistuned, it moves x1 = (1 - K*/K_eff) x2 against its own friction B1."
    ));
    let chart = Chart::new("motor gross work per cycle at 3 Hz", "K*/K_eff", "J / cycle")
        .log_y()
        .with(Series::points("gross", vec![(1.0, gross[0]), (2.0, gross[1]), (0.5, gross[2])]));
    ctx.plot(&mut r, "motor_work.png", &[chart])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------------
// Experiment 4: stiffness tracking.

fn stiffness_tracking(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("amasc_stiffness_tracking");
    // K* steps across the range (bench springs, x3 in [0.04, 0.12] m: ~350-2080 N/m) and beyond it,
    // from the `direct` profile (deterministic; the rclpy script sends the same steps live).
    let steps = [600.0, 1000.0, 1500.0, 2000.0, 800.0];
    let hold_s = 1.0;
    let times: Vec<String> = (0..steps.len()).map(|i| s(i as f64 * hold_s)).collect();
    let params: Vec<(&'static str, String, String)> = vec![
        ("stiffness_scheduler", "direct.time_s".into(), format!("[{}]", times.join(", "))),
        ("stiffness_scheduler", "direct.stiffness_n_per_m".into(), format!("[{}]", steps.map(s).join(", "))),
        ("stiffness_scheduler", "direct.damping_n_s_per_m".into(), format!("[{}]", vec![s(LEG_DAMPING_N_S_PER_M); steps.len()].join(", "))),
        ("stiffness_scheduler", "direct.setpoint_m".into(), format!("[{}]", vec!["0.0"; steps.len()].join(", "))),
        ("stiffness_scheduler", "direct.ramp_time_s".into(), format!("[{}]", vec!["0.0"; steps.len()].join(", "))),
    ];
    let dur = steps.len() as f64 * hold_s;
    let mut results = Vec::new();
    for (label, inversion) in [("closed_form", "closed_form"), ("numerical", "numerical")] {
        let mut p = params.clone();
        p.push(("stiffness_scheduler", "scheduler.inversion".into(), inversion.into()));
        if inversion == "numerical" {
            p.push(("setpoint_controller", "law.k_eff_model".into(), "pulley_small_signal".into()));
        }
        let run = launch(ctx, label, CONFIG, &[("sim_duration_s", s(dur)), ("initial_pretension_m", s(X3_M))], &p)?;
        let st = states(&run)?;
        let mut worst = 0.0f64;
        let mut rows = Vec::new();
        for (i, k) in steps.iter().enumerate() {
            // Just before the next step: the pretension has settled (≤ 0.8 s at 0.1 m/s over the whole range... )
            let t_end = (i as f64 + 1.0) * hold_s - 0.002;
            let sample = st.iter().rev().find(|s| t_s(s) <= t_end).context("no state")?;
            let e = sample.small_signal_stiffness_n_per_m / k - 1.0;
            worst = worst.max(e.abs());
            rows.push(serde_json::json!({"k_star_n_per_m": k, "achieved_n_per_m": sample.small_signal_stiffness_n_per_m, "x3_m": sample.pretension_m, "error": e}));
        }
        r.record_with("inversion_error", worst, args![inversion = label])?;
        r.data(&format!("{label}_rows"), rows);
        results.push((label, st));
    }
    // The same steps sent live from rclpy (examples/rclpy/amasc_stiffness_steps.py), when a Python with
    // rclpy and tendon_msgs is available (TENDON_RCLPY_PYTHON, else <repo>/.venv/bin/python3).
    match ctx.rclpy_script("amasc_stiffness_steps.py", "import rosgraph_msgs.msg, tendon_msgs.msg") {
        Some((py, script)) => {
            let steps_arg = steps.map(s).join(",");
            let mut child = std::process::Command::new(&py)
                .arg(&script)
                .args(["--steps", &steps_arg, "--hold-s", &s(hold_s), "--timeout-s", "120"])
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::null())
                .spawn()
                .with_context(|| format!("starting {} {}", py.display(), script.display()))?;
            let p: Vec<(&'static str, String, String)> = vec![
                ("plant", "lockstep.startup_min_ready".into(), "3".into()),
                ("stiffness_scheduler", "direct.time_s".into(), "[0.0]".into()),
                ("stiffness_scheduler", "direct.stiffness_n_per_m".into(), "[0.0]".into()),
                ("stiffness_scheduler", "direct.damping_n_s_per_m".into(), format!("[{LEG_DAMPING_N_S_PER_M}]")),
                ("stiffness_scheduler", "direct.setpoint_m".into(), "[0.0]".into()),
                ("stiffness_scheduler", "direct.ramp_time_s".into(), "[0.0]".into()),
            ];
            let run = launch(ctx, "rclpy", CONFIG, &[("sim_duration_s", s(dur + 0.5)), ("initial_pretension_m", s(X3_M))], &p);
            if run.is_err() {
                let _ = child.kill();
            }
            let out = child.wait_with_output().context("rclpy script")?;
            let run = run?;
            r.data("rclpy_script_output", String::from_utf8_lossy(&out.stdout).trim().to_string());
            let st = states(&run)?;
            let mut imp: Vec<AmascImpedance> = run.messages("/amasc/impedance")?;
            // By stamp, not by the recorder's arrival order.
            imp.sort_by_key(|i| tendon_msgs::time_to_ns(&i.header.stamp));
            // Step times as the scheduler saw them: where the requested K* changes.
            let mut changes: Vec<(f64, f64)> = Vec::new();
            for i in &imp {
                let t = tendon_msgs::time_to_ns(&i.header.stamp) as f64 * 1e-9;
                if changes.last().is_none_or(|c| c.1 != i.requested_stiffness_n_per_m) {
                    changes.push((t, i.requested_stiffness_n_per_m));
                }
            }
            let mut worst = 0.0f64;
            let mut rows = Vec::new();
            for k in steps {
                let Some(pos) = changes.iter().position(|c| c.1 == k) else {
                    bail!("rclpy step K* = {k} N/m never reached the scheduler (changes {changes:?})");
                };
                let t_next = changes.get(pos + 1).map_or(dur + 0.5, |c| c.0) - 0.002;
                let sample = st.iter().rev().find(|x| t_s(x) <= t_next).context("no state")?;
                let e = sample.small_signal_stiffness_n_per_m / k - 1.0;
                worst = worst.max(e.abs());
                rows.push(serde_json::json!({"k_star_n_per_m": k, "received_at_s": changes[pos].0, "achieved_n_per_m": sample.small_signal_stiffness_n_per_m, "error": e}));
            }
            r.record("rclpy_inversion_error", worst)?;
            r.data("rclpy_rows", rows);
        }
        None => {
            r.note("rclpy variant not run: no Python with rclpy and tendon_msgs (set TENDON_RCLPY_PYTHON or run scripts/setup-venv.sh).")
        }
    }

    let mut chart = Chart::new("AMASC stiffness tracking: achieved small-signal K_eff", "time (s)", "stiffness (N/m)");
    for (label, st) in &results {
        chart.series.push(Series::line(label, st.iter().map(|s| (t_s(s), s.small_signal_stiffness_n_per_m)).collect()));
    }
    let mut stair = Vec::new();
    for (i, k) in steps.iter().enumerate() {
        stair.push((i as f64 * hold_s, *k));
        stair.push(((i as f64 + 1.0) * hold_s, *k));
    }
    chart.series.push(Series::reference("K*", stair));
    ctx.plot(&mut r, "stiffness_tracking.png", &[chart])?;

    // Beyond the range: emulated, low-frequency (0.5 Hz) impedance vs K*.
    let f = 0.5;
    for (label, k) in [("emulate_low", 200.0), ("emulate_high", 3000.0)] {
        let plant = [
            ("plant", "imposed.kind", "sine".to_string()),
            ("plant", "imposed.amplitude_m", s(LEG_AMPLITUDE_M)),
            ("plant", "imposed.frequency_hz", s(f)),
        ];
        // Through the scheduler: it clamps the pretension to the range end and hands K* on to be emulated.
        let mut p = plant.iter().map(|(n, k, v)| (*n, k.to_string(), v.clone())).collect::<Vec<_>>();
        p.extend([
            ("stiffness_scheduler", "direct.time_s".to_string(), "[0.0]".to_string()),
            ("stiffness_scheduler", "direct.stiffness_n_per_m".to_string(), format!("[{k}]")),
            ("stiffness_scheduler", "direct.damping_n_s_per_m".to_string(), format!("[{LEG_DAMPING_N_S_PER_M}]")),
            ("stiffness_scheduler", "direct.setpoint_m".to_string(), "[0.0]".to_string()),
            ("stiffness_scheduler", "direct.ramp_time_s".to_string(), "[0.0]".to_string()),
        ]);
        let run = launch(
            ctx,
            label,
            CONFIG,
            &[("sim_duration_s", s(3.0 + 0.01)), ("plant_mode", "leg_imposed".into()), ("initial_pretension_m", s(X3_M))],
            &p,
        )?;
        let st = states(&run)?;
        let status: Vec<AmascStatus> = run.messages("/amasc/status")?;
        let emulating = status.last().is_some_and(|s| s.emulating);
        let t: Vec<f64> = st.iter().map(t_s).collect();
        let x2: Vec<f64> = st.iter().map(|s| s.leg_position_m).collect();
        let fe: Vec<f64> = st.iter().map(|s| s.spring_force_n).collect();
        let z = cdiv(harmonic(&t, &fe, f, 1.0, 3.0), harmonic(&t, &x2, f, 1.0, 3.0));
        let (m, ph) = mag_deg((z.0 / k, z.1 / k));
        r.record_with("emulated_impedance", m, args![k = k, f = f])?;
        r.record_with("emulating", flag(emulating), args![k = k])?;
        r.data(&format!("{label}_phase_deg"), ph);
        r.data(&format!("{label}_pretension_m"), st.last().map(|s| s.pretension_m));
    }
    r.note(
        "K* steps from the direct profile (600, 1000, 1500, 2000, 800 N/m, 1 s each) with the closed-form 3-term inversion (small-deflection \
         calibration) and with the numerical eq. (11) inversion; achieved = the plant's small-signal stiffness at the settled pretension. \
         Out-of-range requests (200 and 3000 N/m; range ~570-2070 N/m with the small-deflection fit) are clamped to the pretension limits and emulated by eq. (7); leg imposed at 0.5 Hz.",
    );
    Ok(r)
}

// ---------------------------------------------------------------------------------------------------
// §4.1 static characterisation (pure: the simulated load cell, no stack).

fn static_fit(ctx: &mut Ctx) -> anyhow::Result<Results> {
    use sim_plant::amasc::{AmascParams, FitReport, LoadCellExperiment, PulleyFit, PulleyGeometry};
    let mut r = Results::new("amasc_static_fit");
    let spring = AmascParams::default().cable_spring();
    // Fig. 12(d): hysteresis + noise, 10 seeds; mean |error| of each fit.
    let (mut m3, mut m14, mut mp) = (0.0, 0.0, 0.0);
    let mut ordered = 0u32;
    let seeds = 10u64;
    let mut last = None;
    for seed in 1..=seeds {
        let exp = LoadCellExperiment { hysteresis: true, noise_std_n: 0.5, seed, ..LoadCellExperiment::default() };
        let data = exp.run(&spring)?;
        let f = FitReport::compute(&data, PulleyGeometry::TABLE_2)?;
        m3 += f.mae_three_term_n / seeds as f64;
        m14 += f.mae_poly14_n / seeds as f64;
        mp += f.mae_pulley_n / seeds as f64;
        if f.mae_pulley_n < f.mae_poly14_n && f.mae_poly14_n < f.mae_three_term_n {
            ordered += 1;
        }
        last = Some((data, f));
    }
    r.record_with("error_three_term", m3, args![error_14_term = m14])?;
    r.record_with("error_14_term", m14, args![error_pulley = mp])?;
    r.data("mean_abs_error_pulley_n", mp);
    r.record_with("seeds_ordered", f64::from(ordered), args![seeds = seeds as f64])?;
    // a1 from data without hysteresis.
    let data = LoadCellExperiment { hysteresis: false, noise_std_n: 0.5, seed: 7, ..LoadCellExperiment::default() }.run(&spring)?;
    let fit = PulleyFit::fit(&data, PulleyGeometry::TABLE_2, 1)?;
    let a1 = fit.coefficients.get(1).copied().unwrap_or(f64::NAN);
    r.record("a1_recovered", a1)?;
    r.data("three_term_fit", last.as_ref().map(|(_, f)| f.three_term));
    r.note(format!(
        "Simulated load cell: x3 0-0.12 m (13 settings), deflection cycle ±0.06 m in 5 mm steps, noise 0.5 N, pretension friction 75 N/m x3 \
         (hysteresis). Mean over {seeds} seeds: 3-term {m3:.3} N, 14-term {m14:.3} N, eq. (11) {mp:.3} N."
    ));
    if let Some((data, f)) = last {
        // Fig. 9/10-like: force vs deflection at three pretensions, data and fits.
        let mut chart = Chart::new("load cell: F_eff vs deflection (hysteresis on), fits", "deflection (m)", "F_eff (N)");
        for x3 in [0.04, 0.08, 0.12] {
            let pts: Vec<(f64, f64)> =
                data.iter().filter(|s| (s.pretension_m - x3).abs() < 1e-9).map(|s| (s.deflection_m, s.force_n)).collect();
            if pts.is_empty() {
                continue;
            }
            chart.series.push(Series::points(&format!("data x3 = {x3}"), pts));
            let grid: Vec<f64> = (-60..=60).map(|i| i as f64 * 1e-3).collect();
            chart.series.push(Series::line(&format!("eq. (11) x3 = {x3}"), grid.iter().map(|&d| (d, f.pulley.force_n(x3, d))).collect()));
            chart
                .series
                .push(Series::reference(&format!("3-term x3 = {x3}"), grid.iter().map(|&d| (d, f.three_term.force_n(x3, d))).collect()));
        }
        let bars = Chart::new("Fig. 12(d): mean |error| per fit (10 seeds)", "fit (1 = 3-term, 2 = 14-term, 3 = eq. 11)", "N")
            .with(Series::points("mean |error|", vec![(1.0, m3), (2.0, m14), (3.0, mp)]));
        ctx.plot(&mut r, "static_fit.png", &[chart, bars])?;
    }
    Ok(r)
}
