//! Experiments of issue 5: the Bowden-cable SEA of seed 003 (plant_simulator + sea_impedance_node,
//! `launch-configs/sea_bench.yaml`) and the variable-stiffness virtual leg of seed 004
//! (virtual_leg_plant + virtual_leg_node, `launch-configs/virtual_leg.yaml`), each run through the
//! multi-process stack in lockstep and analysed from the recorded bag.
//!
//! A figure that cannot come from a stack run says where it comes from in its name ("library: …"):
//! the gain margins (ultimate cycle of the sampled loop, `sea_control::ultimate_cycle`). The output
//! impedance runs through the stack with plant_simulator's `imposed_output` moving x3 (§4.3.3).

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

use anyhow::{bail, ensure};
use sea_control::impedance::{impedance_sine_test, Actuation, ImpedanceMode, ImpedanceOptions};
use sea_control::{default_gains_medium_spring, ultimate_cycle};
use sim_plant::ident::{
    fidelity_percent, fit_second_order_frf, frf_h1, multisine, simulate_second_order, sine_fit, vaf_percent, MultisineSpec, Window,
};
use sim_plant::sea::{DISK_RADIUS_M, PEAK_TORQUE_N_M};
use sim_plant::{SeaEffects, SeaParams, SpringSet, SpringStiffness};
use tendon_msgs::msg::{SeaCommand, SeaState, StiffnessCommand, VirtualLegCommand, VirtualLegState};

use super::{Chart, Ctx, Experiment, Results, Series, Style, Target};

pub const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "sea_identification",
        issue: 5,
        about: "seed 003 §4.1/§5.1, Tables 2-3, Fig. 10: multisine FRF, 2nd-order fit, VAF, per spring and with stick",
        run: identification,
    },
    Experiment {
        name: "sea_force_bandwidth",
        issue: 5,
        about: "seed 003 §5.2.2, Figs. 14-15: closed-loop force bandwidth, small/large force, 90° vs 180° cable",
        run: force_bandwidth,
    },
    Experiment {
        name: "sea_output_impedance",
        issue: 5,
        about: "seed 003 §5.2.3, Figs. 16-17: zero-force vs uncontrolled output impedance, stick peaks at 4 Hz",
        run: output_impedance,
    },
    Experiment {
        name: "sea_fidelity",
        issue: 5,
        about: "seed 003 §5.2.4, eq. 6, Fig. 20: force fidelity vs frequency, open and closed loop, stick on",
        run: fidelity,
    },
    Experiment {
        name: "sea_spring_tradeoff",
        issue: 5,
        about: "seed 003 §7: three springs, gain margins (stiff = lowest stable gain), saturation (soft = first)",
        run: spring_tradeoff,
    },
    Experiment {
        name: "virtual_leg_tracking",
        issue: 5,
        about: "seed 004 §4.1, Figs. 11-12: K_virtual 20 -> 5 -> 20 kN/m, TBA vs SFA, 70 kg body standing",
        run: virtual_leg_tracking,
    },
    Experiment {
        name: "virtual_leg_landing",
        issue: 5,
        about: "seed 004 §4.2, Figs. 13-14: drop onto the legs, phase profile 10 -> 20 kN/m vs position control",
        run: virtual_leg_landing,
    },
];

const CONTROL_DT_S: f64 = 1e-3;
const FS_HZ: f64 = 1000.0;
/// 90°/0.8 m standard Bowden course (`CableCourse::STANDARD`), rad.
const BEND_STANDARD: f64 = std::f64::consts::FRAC_PI_2;
const BEND_EXCESSIVE: f64 = PI;

fn spring_name(s: SpringSet) -> &'static str {
    match s {
        SpringSet::High => "high",
        SpringSet::Medium => "medium",
        SpringSet::Low => "low",
    }
}

fn plant_params(s: SpringSet, bend_rad: f64) -> SeaParams {
    SeaParams {
        spring_stiffness_n_per_m: SpringStiffness::Set(s),
        effects: if bend_rad > 0.0 {
            SeaEffects::bowden(sim_plant::CableCourse { bend_angle_rad: bend_rad, bend_radius_m: 0.8 })
        } else {
            SeaEffects::default()
        },
        ..SeaParams::default()
    }
}

/// One SEA bench run, aligned per controller tick k: state at t_k and the command u_k answering it.
struct SeaTicks {
    t_s: Vec<f64>,
    force_n: Vec<f64>,
    u_v: Vec<f64>,
    f_ref_n: Vec<f64>,
    /// x3 at t_k (the imposed output motion; 0 with the clamped output), m.
    x3_m: Vec<f64>,
    timeouts: f64,
}

impl SeaTicks {
    fn range(&self, t0: f64, t1: f64) -> std::ops::Range<usize> {
        let a = self.t_s.partition_point(|&t| t < t0 - 1e-9);
        let b = self.t_s.partition_point(|&t| t < t1 - 1e-9);
        a..b
    }
}

fn stamp_ns(h: &tendon_msgs::std_msgs::msg::Header) -> i64 {
    i64::from(h.stamp.sec) * 1_000_000_000 + i64::from(h.stamp.nanosec)
}

/// Arguments of `sea_bench.yaml`.
#[derive(Clone)]
struct Bench {
    spring: SpringSet,
    bend_rad: f64,
    mode: &'static str,
    excitation: &'static str,
    target: &'static str,
    rms: f64,
    f_max_hz: f64,
    amplitude: f64,
    frequencies_hz: Vec<f64>,
    dwell_s: f64,
    sim_s: f64,
    /// Force-domain gain scale (gains × c_s / c_s,medium keep the same V per N of force error), or explicit gains.
    gains: Option<(f64, f64, f64)>,
    /// Output moved by plant_simulator's `imposed_output` (kind `sine`/`multisine`, peak m, sine Hz);
    /// `None` = clamped output.
    imposed: Option<(&'static str, f64, f64)>,
}

impl Bench {
    fn new(spring: SpringSet, mode: &'static str, sim_s: f64) -> Self {
        Bench {
            spring,
            bend_rad: 0.0,
            mode,
            excitation: "none",
            target: "force_reference",
            rms: 1.0,
            f_max_hz: 20.0,
            amplitude: 0.0,
            frequencies_hz: vec![1.0],
            dwell_s: 1.0,
            sim_s,
            gains: None,
            imposed: None,
        }
    }
}

fn sea_run(ctx: &mut Ctx, label: &str, b: &Bench) -> anyhow::Result<SeaTicks> {
    let cs = plant_params(b.spring, 0.0).c_s();
    let g = default_gains_medium_spring();
    let scale = cs / g.spring_stiffness_n_per_m;
    let (kp, ki, kd) = b.gains.unwrap_or((g.kp_v_per_m * scale, g.ki_v_per_m_s * scale, g.kd_v_s_per_m * scale));
    let args: Vec<(&str, String)> = vec![
        ("sim_duration_s", format!("{}", b.sim_s)),
        ("spring", spring_name(b.spring).into()),
        ("bend_angle_rad", format!("{}", b.bend_rad)),
        ("mode", b.mode.into()),
        ("excitation", b.excitation.into()),
        ("excitation_target", b.target.into()),
        ("excitation_rms", format!("{:?}", b.rms)),
        ("f_max_hz", format!("{:?}", b.f_max_hz)),
        ("amplitude", format!("{:?}", b.amplitude)),
        ("kp_v_per_m", format!("{kp:?}")),
        ("ki_v_per_m_s", format!("{ki:?}")),
        ("kd_v_s_per_m", format!("{kd:?}")),
        ("spring_stiffness_n_per_m", format!("{cs:?}")),
    ];
    let mut args = args;
    if let Some((kind, amp_m, f_hz)) = b.imposed {
        args.extend([
            ("load", "imposed".to_string()),
            ("imposed_output", kind.to_string()),
            ("imposed_amplitude_m", format!("{amp_m:?}")),
            ("imposed_frequency_hz", format!("{f_hz:?}")),
        ]);
    }
    let freqs = format!("[{}]", b.frequencies_hz.iter().map(|f| format!("{f:?}")).collect::<Vec<_>>().join(", "));
    let params =
        vec![("sea_controller", "excitation.frequencies_hz", freqs), ("sea_controller", "excitation.dwell_s", format!("{:?}", b.dwell_s))];
    let run = ctx.launch(label, "sea_bench.yaml", &args, &params)?;
    let states: Vec<SeaState> = run.messages("/sea/state")?;
    let cmds: Vec<SeaCommand> = run.messages("/sea/command")?;
    let by_t: HashMap<i64, &SeaState> = states.iter().map(|s| (stamp_ns(&s.header), s)).collect();
    let mut out = SeaTicks { t_s: vec![], force_n: vec![], u_v: vec![], f_ref_n: vec![], x3_m: vec![], timeouts: 0.0 };
    let mut cmds: Vec<&SeaCommand> = cmds.iter().collect();
    cmds.sort_by_key(|c| stamp_ns(&c.header));
    for c in cmds {
        let t = stamp_ns(&c.header);
        let Some(s) = by_t.get(&t) else { continue };
        out.t_s.push(t as f64 * 1e-9);
        out.force_n.push(s.force_n);
        out.u_v.push(c.motor_command_v);
        out.f_ref_n.push(c.force_reference_n);
        out.x3_m.push(s.output_position_m);
    }
    let expect = (b.sim_s / CONTROL_DT_S).round() as usize;
    ensure!(out.t_s.len() + 1 >= expect, "run {label}: {} aligned ticks, expected {expect}", out.t_s.len());
    out.timeouts = run.summary("plant").and_then(|v| v["command_timeouts"].as_f64()).unwrap_or(f64::NAN);
    Ok(out)
}

/// First frequency where |H| falls below 1/√2 (linear interpolation in log f), or the last line's
/// frequency if it never does (then the bandwidth is at least that).
fn minus_3db_hz(points: &[(f64, f64)]) -> (f64, bool) {
    let lim = std::f64::consts::FRAC_1_SQRT_2;
    for w in points.windows(2) {
        let ((f0, g0), (f1, g1)) = (w[0], w[1]);
        if g0 >= lim && g1 < lim {
            let s = (g0 - lim) / (g0 - g1);
            return ((f0.ln() + s * (f1.ln() - f0.ln())).exp(), true);
        }
    }
    match points.first() {
        Some(&(f, g)) if g < lim => (f, true),
        _ => (points.last().map_or(f64::NAN, |p| p.0), false),
    }
}

fn multisine_spec(rms: f64, f_max_hz: f64) -> MultisineSpec {
    MultisineSpec { rms, f_max_hz, ..MultisineSpec::band_0p1_to_20_hz(rms) }
}

/// Multisine FRF over one period after `settle_s`: (f, H, γ²) lines and the inputs used.
fn frf_of(run: &SeaTicks, input: &[f64], rms: f64, f_max_hz: f64, settle_s: f64) -> anyhow::Result<Vec<sim_plant::ident::FrfPoint>> {
    let ms = multisine(&multisine_spec(rms, f_max_hz)).map_err(|e| anyhow::anyhow!("{e}"))?;
    let n = ms.samples.len();
    let r = run.range(settle_s, settle_s + n as f64 / FS_HZ);
    ensure!(r.len() == n, "need one full period ({n} ticks) after {settle_s} s, have {}", r.len());
    frf_h1(&input[r.clone()], &run.force_n[r], FS_HZ, n, 0, Window::Rectangular, Some(&ms.excited_bins)).map_err(|e| anyhow::anyhow!("{e}"))
}

fn bode_series(label: &str, frf: &[sim_plant::ident::FrfPoint], scale: f64, style: Style) -> Series {
    let pts = frf.iter().map(|p| (p.frequency_hz, 20.0 * (p.h.norm() / scale).log10())).collect();
    Series { label: label.into(), points: pts, style }
}

fn timeouts_figure(r: &mut Results, total: f64) {
    r.check("lockstep command timeouts over all stack runs", total, "", Target::AtMost(0.0));
}

// ---------------------------------------------------------------------------------------------
// 1. Identification
// ---------------------------------------------------------------------------------------------

fn identification(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("sea_identification");
    let settle = 1.0;
    let mut timeouts = 0.0;
    let mut bode = Chart::new(
        "Uncontrolled actuator u -> F_a (fixed output): measured FRF and 2nd-order fit (Fig. 10)",
        "frequency [Hz]",
        "|F_a/u| / K_H [dB]",
    )
    .log_x();
    let mut we_fit = Vec::new();
    let mut table = Vec::new();
    for s in SpringSet::ALL {
        let rms = 1.5;
        let b =
            Bench { excitation: "multisine", target: "motor_command", rms, f_max_hz: 20.0, ..Bench::new(s, "open_loop", settle + 10.0) };
        let run = sea_run(ctx, &format!("ident_{}", spring_name(s)), &b)?;
        timeouts += run.timeouts;
        let frf = frf_of(&run, &run.u_v, rms, 20.0, settle)?;
        let fit = fit_second_order_frf(&frf, 0.0, 0.5 / FS_HZ).map_err(|e| anyhow::anyhow!("{e}"))?;
        let yh = simulate_second_order(&fit.model, &run.u_v, CONTROL_DT_S);
        let skip = (settle * FS_HZ) as usize;
        let vaf = vaf_percent(&run.force_n[skip..], &yh[skip..]).map_err(|e| anyhow::anyhow!("{e}"))?;
        let coh = frf.iter().map(|p| p.coherence).fold(1.0, f64::min);
        let p = plant_params(s, 0.0);
        let we_model = p.eigenfrequency_rad_per_s();
        let we = fit.model.eigenfrequency_rad_per_s;
        let name = spring_name(s);
        r.check(
            &format!("ω_e fitted, {name}-compliance spring vs sqrt(c_tot/M) = {we_model:.1} rad/s"),
            we,
            "rad/s",
            Target::WithinRel { center: we_model, rel: 0.10 },
        );
        r.check(&format!("VAF of the 2nd-order fit (eq. 5), {name}-compliance spring"), vaf, "%", Target::AtLeast(70.0));
        r.check(&format!("min coherence over 0.1-20 Hz, {name}-compliance spring"), coh, "", Target::AtLeast(0.9));
        r.figure(&format!("ζ fitted, {name}-compliance spring (Table 2: 0.67/0.47/0.40)"), fit.model.damping_ratio, "", "reported", true);
        r.figure(&format!("K_H fitted, {name}-compliance spring"), fit.model.gain, "N/V", "reported", true);
        we_fit.push(we);
        table.push(serde_json::json!({"spring": name, "K_H_n_per_v": fit.model.gain, "omega_e_rad_per_s": we, "zeta": fit.model.damping_ratio, "vaf_percent": vaf, "model_omega_e_rad_per_s": we_model, "table2_model_omega_e": s.table2_model_eigenfrequency_rad_per_s()}));
        bode = bode.with(bode_series(&format!("{name} measured"), &frf, fit.model.gain, Style::Points));
        let model_pts: Vec<(f64, f64)> = frf
            .iter()
            .map(|pt| (pt.frequency_hz, 20.0 * (fit.model.response(TAU * pt.frequency_hz, 0.0).norm() / fit.model.gain).log10()))
            .collect();
        bode = bode.with(Series::line(&format!("{name} fit ω_e {we:.1} rad/s, ζ {:.2}", fit.model.damping_ratio), model_pts));
    }
    let rising = we_fit.windows(2).all(|w| w[1] > w[0]);
    r.figure(
        "ω_e rises with spring stiffness (high < medium < low compliance, Table 2 trend)",
        if rising { 1.0 } else { 0.0 },
        "",
        "true",
        rising,
    );

    // Stick friction on (90° course): ζ at small vs large command amplitude (Table 3), 0.1–30 Hz band.
    let mut zetas = Vec::new();
    let mut amp_chart = Chart::new(
        "With Bowden stick friction (90°/0.8 m): FRF at two command amplitudes (Table 3, Fig. 13)",
        "frequency [Hz]",
        "|F_a/u| [dB re 60 N/V]",
    )
    .log_x();
    for rms in [1.0, 2.0] {
        let b = Bench {
            bend_rad: BEND_STANDARD,
            excitation: "multisine",
            target: "motor_command",
            rms,
            f_max_hz: 30.0,
            ..Bench::new(SpringSet::Medium, "open_loop", settle + 10.0)
        };
        let run = sea_run(ctx, &format!("ident_stick_rms{rms}"), &b)?;
        timeouts += run.timeouts;
        let frf = frf_of(&run, &run.u_v, rms, 30.0, settle)?;
        let fit = fit_second_order_frf(&frf, 0.0, 0.5 / FS_HZ).map_err(|e| anyhow::anyhow!("{e}"))?;
        let yh = simulate_second_order(&fit.model, &run.u_v, CONTROL_DT_S);
        let skip = (settle * FS_HZ) as usize;
        let vaf = vaf_percent(&run.force_n[skip..], &yh[skip..]).map_err(|e| anyhow::anyhow!("{e}"))?;
        r.figure(
            &format!("ζ fitted with stick friction, medium spring, RMS u {rms} V, 0.1-30 Hz (Table 3: 0.49 at 1.0, 0.36 at 2.0)"),
            fit.model.damping_ratio,
            "",
            "reported",
            true,
        );
        r.figure(
            &format!("ω_e fitted with stick friction, medium spring, RMS u {rms} V"),
            fit.model.eigenfrequency_rad_per_s,
            "rad/s",
            "reported",
            true,
        );
        r.figure(&format!("VAF with stick friction, RMS u {rms} V"), vaf, "%", "reported", true);
        zetas.push(fit.model.damping_ratio);
        amp_chart = amp_chart.with(bode_series(&format!("RMS u {rms} V"), &frf, 60.0, Style::Points));
    }
    r.check(
        "ζ(RMS u 1.0 V) / ζ(RMS u 2.0 V) with stick friction (> 1: damping rises at small amplitude)",
        zetas[0] / zetas[1],
        "",
        Target::AtLeast(1.05),
    );
    timeouts_figure(&mut r, timeouts);
    r.data("fits", table);
    r.note("Open loop through the stack: sea_impedance_node mode open_loop sends the crest-optimised multisine u (10 s period, 1 kHz) to plant_simulator; F_a is sampled at the state stamps; H1 FRF over one period after 1 s settling; LM fit of eq. (1) with the known half-sample ZOH delay.");
    ctx.plot(&mut r, "identification_bode.png", &[bode, amp_chart])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------
// 2. Force tracking bandwidth
// ---------------------------------------------------------------------------------------------

/// Gain |F_a|/|F_ref| per stepped-sine frequency (least-squares sine over the last `frac` of each dwell).
fn stepped_gains(
    run: &SeaTicks,
    freqs: &[f64],
    dwell_s: f64,
    frac: f64,
    signal: &[f64],
    reference: &[f64],
) -> anyhow::Result<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    for (i, &f) in freqs.iter().enumerate() {
        let t1 = (i + 1) as f64 * dwell_s;
        let rg = run.range(t1 - frac * dwell_s, t1);
        let t: Vec<f64> = run.t_s[rg.clone()].to_vec();
        let y = sine_fit(&t, &signal[rg.clone()], f).map_err(|e| anyhow::anyhow!("{e}"))?;
        let x = sine_fit(&t, &reference[rg], f).map_err(|e| anyhow::anyhow!("{e}"))?;
        out.push((f, y.amplitude / x.amplitude));
    }
    Ok(out)
}

fn force_bandwidth(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("sea_force_bandwidth");
    let settle = 1.0;
    let mut timeouts = 0.0;
    let f_e_hz = plant_params(SpringSet::Medium, 0.0).eigenfrequency_rad_per_s() / TAU;
    let mut chart = Chart::new("Closed loop F_ref -> F_a, medium spring (Figs. 14-15)", "frequency [Hz]", "|F_a/F_ref| [dB]").log_x();
    let mut bws = Vec::new();
    let small_rms = 20.0; // ≈ 0.94 N m RMS on the disk: the paper's "small torques"
    for (label, bend) in [("90°/0.8 m", BEND_STANDARD), ("180°/0.4 m", BEND_EXCESSIVE)] {
        let b = Bench {
            bend_rad: bend,
            excitation: "multisine",
            target: "force_reference",
            rms: small_rms,
            f_max_hz: 30.0,
            ..Bench::new(SpringSet::Medium, "force", settle + 10.0)
        };
        let run = sea_run(ctx, &format!("bw_small_{}", if bend > 2.0 { "180" } else { "90" }), &b)?;
        timeouts += run.timeouts;
        let frf = frf_of(&run, &run.f_ref_n, small_rms, 30.0, settle)?;
        let pts: Vec<(f64, f64)> = frf.iter().map(|p| (p.frequency_hz, p.h.norm())).collect();
        let (bw, crossed) = minus_3db_hz(&pts);
        let peak_ref = run.f_ref_n.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let peak_f = run.force_n.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if bend < 2.0 {
            r.check(
                &format!(
                    "−3 dB bandwidth, small force (RMS {small_rms} N ≈ {:.2} N m), 90° course{}",
                    small_rms * DISK_RADIUS_M,
                    if crossed { "" } else { " (no crossing up to 30 Hz)" }
                ),
                bw,
                "Hz",
                Target::AtLeast(20.0),
            );
        } else {
            r.figure(
                &format!("−3 dB bandwidth, small force, 180° course{}", if crossed { "" } else { " (no crossing up to 30 Hz)" }),
                bw,
                "Hz",
                "reported (must be below the 90° one)",
                true,
            );
            r.check("180° course: peak |F_a| / peak |F_ref| (stable: bounded)", peak_f / peak_ref, "", Target::AtMost(2.0));
        }
        bws.push(bw);
        chart = chart.with(bode_series(&format!("RMS {small_rms} N, {label}"), &frf, 1.0, Style::Points));
    }
    r.check("bandwidth 180° / bandwidth 90° (< 1: excessive bending lowers the bandwidth)", bws[1] / bws[0], "", Target::AtMost(0.95));

    // Large force: 500 N stepped sines (the command limit is 600 N of motor force).
    let freqs = vec![1.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0];
    let dwell = 0.5;
    let b = Bench {
        bend_rad: BEND_STANDARD,
        excitation: "stepped_sine",
        target: "force_reference",
        amplitude: 500.0,
        frequencies_hz: freqs.clone(),
        dwell_s: dwell,
        ..Bench::new(SpringSet::Medium, "force", dwell * freqs.len() as f64)
    };
    let run = sea_run(ctx, "bw_large", &b)?;
    timeouts += run.timeouts;
    let gains = stepped_gains(&run, &freqs, dwell, 0.6, &run.force_n, &run.f_ref_n)?;
    let (bw_large, _) = minus_3db_hz(&gains);
    let sat = run.u_v.iter().filter(|u| u.abs() >= 0.999 * sea_control::DEFAULT_COMMAND_LIMIT_V).count() as f64 / run.u_v.len() as f64;
    // Saturated model, output fixed: |F_m| = |F_a| |1 − ω²/ω_e²| (damping aside) reaches the 600 N
    // command limit at ω = ω_e sqrt(1 + F_m,max/|F_a|): √2 ω_e at full force, the paper's "≈ sqrt(c/M)".
    let f_m_max = sea_control::DEFAULT_COMMAND_LIMIT_V * SeaParams::default().motor_gain_n_per_v;
    let f_sat = f_e_hz * (1.0 + f_m_max / 500.0).sqrt();
    r.check(
        &format!("large-force (500 N ≈ 23.5 N m) −3 dB bandwidth vs saturation limit f_e·sqrt(1 + F_m,max/F) = {f_sat:.2} Hz"),
        bw_large,
        "Hz",
        Target::WithinRel { center: f_sat, rel: 0.15 },
    );
    r.check(
        &format!("large-force bandwidth / (sqrt(c_tot/M)/2π = {f_e_hz:.2} Hz) (paper: 11 Hz / 8.75 Hz = 1.26)"),
        bw_large / f_e_hz,
        "",
        Target::Between(1.0, 2.0),
    );
    r.check("large force: fraction of ticks with the command saturated (saturation is what limits it)", sat, "", Target::AtLeast(0.05));
    r.check("large-force bandwidth below the small-force one", bw_large / bws[0], "", Target::AtMost(0.9));
    chart = chart.with(Series::line("500 N stepped sines, 90°", gains.iter().map(|&(f, g)| (f, 20.0 * g.log10())).collect()));
    chart = chart.with(Series::reference("−3 dB", vec![(0.1, -3.0103), (30.0, -3.0103)]));
    timeouts_figure(&mut r, timeouts);
    r.data("large_force_gains", gains);
    r.note("Small force: crest-optimised multisine F_ref 0.1-30 Hz (RMS 20 N), H1 FRF F_ref -> F_a over one 10 s period. Large force: 500 N sines 1-20 Hz, 0.5 s each, gain from a least-squares sine over the last 0.3 s. Friction: capstan + Stribeck Bowden model of sim_plant, PID gains: default_gains_medium_spring (ZN ultimate cycle).");
    ctx.plot(&mut r, "force_bandwidth.png", &[chart])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------
// 3. Output impedance (imposed output motion through the stack)
// ---------------------------------------------------------------------------------------------

/// Hand-like band of seed 003 §4.3.3, Hz, and the multisine period that puts a line on 0.7 Hz.
const HAND_BAND_HZ: (f64, f64) = (0.7, 4.0);
const HAND_PERIOD_S: f64 = 10.0;

fn output_impedance(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("sea_output_impedance");
    let mut timeouts = 0.0;
    let amp = 5e-3; // peak x3, ≈ 6° at the joint
    let settle = 1.0;
    let f_max = PEAK_TORQUE_N_M / DISK_RADIUS_M;
    // The excited lines of the plant's multisine (same band and period; the bins do not depend on the rate).
    let spec = MultisineSpec {
        f_min_hz: HAND_BAND_HZ.0,
        f_max_hz: HAND_BAND_HZ.1,
        period_s: HAND_PERIOD_S,
        sample_rate_hz: FS_HZ,
        rms: 1.0,
        crest_iterations: 0,
    };
    let bins = multisine(&spec).map_err(|e| anyhow::anyhow!("{e}"))?.excited_bins;
    let n = (HAND_PERIOD_S * FS_HZ).round() as usize;
    let mut chart = Chart::new(
        "Output impedance |F_a/x3|, medium spring, 0.7-4 Hz multisine x3 (5 mm peak) imposed (Fig. 16)",
        "frequency [Hz]",
        "|Z| [dB re 1 N/m]",
    )
    .log_x();
    let mut zs = Vec::new();
    for (label, mode) in [("uncontrolled (open_loop, u = 0)", "open_loop"), ("zero-force mode", "zero_force")] {
        let b = Bench {
            excitation: "none",
            imposed: Some(("multisine", amp, 4.0)),
            ..Bench::new(SpringSet::Medium, mode, settle + HAND_PERIOD_S)
        };
        let run = sea_run(ctx, &format!("impedance_{mode}"), &b)?;
        timeouts += run.timeouts;
        let rg = run.range(settle, settle + HAND_PERIOD_S);
        ensure!(rg.len() == n, "need one multisine period ({n} ticks) after {settle} s, have {}", rg.len());
        let x3_peak = run.x3_m[rg.clone()].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        ensure!((x3_peak - amp).abs() < 0.05 * amp, "imposed x3 peak {x3_peak} m, expected {amp} m: is the output moving?");
        let frf = frf_h1(&run.x3_m[rg.clone()], &run.force_n[rg], FS_HZ, n, 0, Window::Rectangular, Some(&bins))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        chart = chart.with(bode_series(label, &frf, 1.0, Style::Points));
        zs.push(frf);
    }
    let reduction: Vec<(f64, f64)> =
        zs[0].iter().zip(&zs[1]).map(|(u, c)| (u.frequency_hz, 20.0 * (u.h.norm() / c.h.norm()).log10())).collect();
    let worst = reduction.iter().fold((f64::NAN, f64::INFINITY), |w, p| if p.1 < w.1 { *p } else { w });
    let best = reduction.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    r.check(
        &format!(
            "stack: min impedance reduction zero-force vs uncontrolled over 0.7-4 Hz ({} multisine lines; at {:.1} Hz)",
            reduction.len(),
            worst.0
        ),
        worst.1,
        "dB",
        Target::AtLeast(10.0),
    );
    r.figure("stack: max impedance reduction over 0.7-4 Hz (paper: 10-13 dB)", best, "dB", "reported", true);
    for (i, name) in [(0, "uncontrolled"), (1, "zero-force")] {
        let at = |f: f64| {
            zs[i].iter().min_by(|a, b| (a.frequency_hz - f).abs().total_cmp(&(b.frequency_hz - f).abs())).map_or(f64::NAN, |p| p.h.norm())
        };
        r.figure(&format!("stack: |Z| {name} at 1 Hz"), at(1.0), "N/m", "reported", true);
        r.figure(&format!("stack: |Z| {name} at 4 Hz"), at(4.0), "N/m", "reported", true);
    }
    // Cross-check against the pure harness (same law and plant, no DDS): the 4 Hz line.
    let g = default_gains_medium_spring();
    let opts = ImpedanceOptions::default();
    let ctl = Actuation::Controlled { mode: &ImpedanceMode::ZeroForce, options: &opts, loop_params: &g };
    let lib_u = impedance_sine_test(&SeaParams::default(), Actuation::Uncontrolled, amp, 4.0, 3, 4, CONTROL_DT_S, 5)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let lib_c = impedance_sine_test(&SeaParams::default(), ctl, amp, 4.0, 3, 4, CONTROL_DT_S, 5).map_err(|e| anyhow::anyhow!("{e}"))?;
    let lib_db = 20.0 * (lib_u.magnitude_n_per_m / lib_c.magnitude_n_per_m).log10();
    let stack_4 = reduction.iter().min_by(|a, b| (a.0 - 4.0).abs().total_cmp(&(b.0 - 4.0).abs())).map_or(f64::NAN, |p| p.1);
    r.check(
        &format!("stack 4 Hz reduction − library harness (sea_control::impedance, 4 Hz sine: {lib_db:.2} dB)"),
        stack_4 - lib_db,
        "dB",
        Target::Between(-1.0, 1.0),
    );
    let coh = zs.iter().flatten().map(|p| p.coherence).fold(1.0, f64::min);
    // With the Bowden stick friction on (90° course), as the paper's hardware: reported (nonlinear, so
    // the "impedance" is the describing function at this 5 mm multisine).
    let mut zf = Vec::new();
    for mode in ["open_loop", "zero_force"] {
        let b = Bench {
            bend_rad: BEND_STANDARD,
            excitation: "none",
            imposed: Some(("multisine", amp, 4.0)),
            ..Bench::new(SpringSet::Medium, mode, settle + HAND_PERIOD_S)
        };
        let run = sea_run(ctx, &format!("impedance_stick_{mode}"), &b)?;
        timeouts += run.timeouts;
        let rg = run.range(settle, settle + HAND_PERIOD_S);
        ensure!(rg.len() == n, "need one multisine period ({n} ticks) after {settle} s, have {}", rg.len());
        zf.push(
            frf_h1(&run.x3_m[rg.clone()], &run.force_n[rg], FS_HZ, n, 0, Window::Rectangular, Some(&bins))
                .map_err(|e| anyhow::anyhow!("{e}"))?,
        );
    }
    let red_f: Vec<f64> = zf[0].iter().zip(&zf[1]).map(|(u, c)| 20.0 * (u.h.norm() / c.h.norm()).log10()).collect();
    r.figure(
        "stack, stick friction on (90°): min impedance reduction over 0.7-4 Hz",
        red_f.iter().copied().fold(f64::INFINITY, f64::min),
        "dB",
        "reported",
        true,
    );
    r.figure(
        "stack, stick friction on (90°): max impedance reduction over 0.7-4 Hz",
        red_f.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        "dB",
        "reported",
        true,
    );
    chart = chart.with(bode_series("uncontrolled, stick on (90°)", &zf[0], 1.0, Style::Points)).with(bode_series(
        "zero-force, stick on (90°)",
        &zf[1],
        1.0,
        Style::Points,
    ));
    r.check("stack: min coherence x3 -> F_a over the band, both runs", coh, "", Target::AtLeast(0.9));

    // Stick friction on (90° course): torque under a 4 Hz, 5 mm imposed sine (Fig. 17).
    let periods_settle = 3.0;
    let periods = 4.0;
    let sim = (periods_settle + periods) / 4.0;
    let mut peaks = Vec::new();
    let mut td =
        Chart::new("Torque under 4 Hz imposed motion (5 mm), stick friction on, 90° course (Fig. 17)", "t [s]", "torque [N m] / x3 [mm]");
    for (label, mode) in [("zero-force", "zero_force"), ("uncontrolled", "open_loop")] {
        let b = Bench {
            bend_rad: BEND_STANDARD,
            excitation: "none",
            imposed: Some(("sine", amp, 4.0)),
            ..Bench::new(SpringSet::Medium, mode, sim)
        };
        let run = sea_run(ctx, &format!("stick_4hz_{mode}"), &b)?;
        timeouts += run.timeouts;
        let rg = run.range(periods_settle / 4.0, sim);
        let seg = &run.force_n[rg.clone()];
        let mean = seg.iter().sum::<f64>() / seg.len().max(1) as f64;
        let peak = seg.iter().map(|f| (f - mean).abs()).fold(0.0, f64::max);
        peaks.push(peak);
        td = td.with(Series::line(
            &format!("torque F_a r, {label}"),
            run.t_s[rg.clone()].iter().copied().zip(run.force_n[rg.clone()].iter().map(|f| f * DISK_RADIUS_M)).collect(),
        ));
        if mode == "zero_force" {
            td = td.with(Series::reference(
                "x3 [mm]",
                run.t_s[rg.clone()].iter().copied().zip(run.x3_m[rg].iter().map(|x| x * 1e3)).collect(),
            ));
        }
    }
    r.check(
        "stack: peak |torque| under 4 Hz imposed motion, zero-force, stick on (90°), % of 30 N m",
        100.0 * peaks[0] / f_max,
        "%",
        Target::AtMost(2.5),
    );
    r.figure("stack: that peak torque (paper: ≈ 0.7 N m)", peaks[0] * DISK_RADIUS_M, "N m", "reported", true);
    r.figure("stack: peak torque uncontrolled under the same motion", peaks[1] * DISK_RADIUS_M, "N m", "reported", true);
    timeouts_figure(&mut r, timeouts);
    r.data("reduction_db", reduction.iter().map(|p| serde_json::json!({"f_hz": p.0, "reduction_db": p.1})).collect::<Vec<_>>());
    r.note("Through the stack: plant_simulator with sea.load.kind imposed and imposed_output (a crest-optimised multisine x3, 0.7-4 Hz lines at 0.1 Hz, 5 mm peak, tabulated at the 5 kHz plant rate; or a 4 Hz sine), sea_impedance_node in zero_force (F_ref = 0, D term on x1' - x3') or open_loop with no excitation (u = 0, the back-driven actuator). Impedance = H1 FRF x3 -> F_a from the bag's states over one 10 s period after 1 s. Friction off for the checked FRF (linear); repeated with the 90° stick friction on (reported, a describing function at 5 mm); the torque peaks run with the capstan/Stribeck Bowden friction of the 90° course, peak |F_a - mean| over the last 4 periods of 7.");
    ctx.plot(&mut r, "output_impedance.png", &[chart, td])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------
// 4. Fidelity
// ---------------------------------------------------------------------------------------------

fn fidelity(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("sea_fidelity");
    let mut timeouts = 0.0;
    let freqs = vec![1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0];
    let dwell = 1.0;
    let amp_n = 2.0 / DISK_RADIUS_M; // 2 N m peak (§4.3.4)
    let mut curves = Vec::new();
    for (label, mode, target, amplitude) in
        [("closed loop", "force", "force_reference", amp_n), ("uncontrolled", "open_loop", "motor_command", 1.3)]
    {
        let b = Bench {
            bend_rad: BEND_STANDARD,
            excitation: "stepped_sine",
            target,
            amplitude,
            frequencies_hz: freqs.clone(),
            dwell_s: dwell,
            ..Bench::new(SpringSet::Low, mode, dwell * freqs.len() as f64)
        };
        let run = sea_run(ctx, &format!("fidelity_{mode}"), &b)?;
        timeouts += run.timeouts;
        let mut pts = Vec::new();
        for (i, &f) in freqs.iter().enumerate() {
            let t1 = (i + 1) as f64 * dwell;
            let rg = run.range(t1 - 0.5, t1);
            let fid = fidelity_percent(&run.t_s[rg.clone()], &run.force_n[rg.clone()], f).map_err(|e| anyhow::anyhow!("{e}"))?;
            let amp = sine_fit(&run.t_s[rg.clone()], &run.force_n[rg], f).map_err(|e| anyhow::anyhow!("{e}"))?.amplitude;
            pts.push((f, fid, amp * DISK_RADIUS_M));
        }
        curves.push((label, pts));
    }
    let closed = &curves[0].1;
    let open = &curves[1].1;
    let at2 = closed.iter().find(|p| p.0 == 2.0).map_or(f64::NAN, |p| p.1);
    r.check("fidelity (eq. 6) closed loop at 2 Hz, 2 N m, low-compliance spring, stick on (90°)", at2, "%", Target::AtLeast(95.0));
    for p in closed {
        r.figure(&format!("fidelity closed loop at {} Hz", p.0), p.1, "%", "reported", true);
    }
    for p in open {
        r.figure(&format!("fidelity uncontrolled at {} Hz (output {:.2} N m peak)", p.0, p.2), p.1, "%", "reported", true);
    }
    let better = closed.iter().zip(open).filter(|(c, _)| c.0 < 15.0).all(|(c, o)| c.1 >= o.1);
    r.figure(
        "controller improves fidelity below 15 Hz (closed >= uncontrolled at 1, 2, 5, 10 Hz)",
        if better { 1.0 } else { 0.0 },
        "",
        "true",
        better,
    );
    timeouts_figure(&mut r, timeouts);
    let chart = Chart::new("Force fidelity vs frequency, low-compliance spring, stick on (Fig. 20)", "frequency [Hz]", "fidelity [%]")
        .log_x()
        .with(Series::line("closed loop, 2 N m reference", closed.iter().map(|p| (p.0, p.1)).collect()))
        .with(Series::line("uncontrolled, u = 1.3 V sine", open.iter().map(|p| (p.0, p.1)).collect()))
        .with(Series::reference("95 %", vec![(1.0, 95.0), (30.0, 95.0)]));
    r.data(
        "closed_loop",
        closed.iter().map(|p| serde_json::json!({"f_hz": p.0, "fidelity_percent": p.1, "torque_amplitude_n_m": p.2})).collect::<Vec<_>>(),
    );
    r.data(
        "uncontrolled",
        open.iter().map(|p| serde_json::json!({"f_hz": p.0, "fidelity_percent": p.1, "torque_amplitude_n_m": p.2})).collect::<Vec<_>>(),
    );
    r.note("Stepped sines through the stack, 1 s per frequency, eq. (6) over the last 0.5 s. Uncontrolled: a fixed 1.3 V command sine (≈ 2 N m at low frequency with friction) instead of the paper's per-frequency amplitude search. No measurement noise is simulated, so the 100 Hz filter of §4.3.4 is not applied.");
    ctx.plot(&mut r, "fidelity.png", &[chart])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------
// 5. Spring trade-off
// ---------------------------------------------------------------------------------------------

fn spring_tradeoff(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("sea_spring_tradeoff");
    let mut timeouts = 0.0;
    let g = default_gains_medium_spring();
    let kp_force = g.kp_v_per_m / g.spring_stiffness_n_per_m; // V per N of force error
    let mut ku_force = Vec::new();
    for s in SpringSet::ALL {
        let p = plant_params(s, 0.0);
        let uc = ultimate_cycle(&p, CONTROL_DT_S, 5).map_err(|e| anyhow::anyhow!("{e}"))?;
        let ku = uc.ku_v_per_m / p.c_s();
        let gm_db = 20.0 * (ku / kp_force).log10();
        r.figure(
            &format!("library (ultimate cycle, 1 kHz ZOH P loop): max stable force gain K_u, {}-compliance spring", spring_name(s)),
            ku,
            "V/N",
            "reported",
            true,
        );
        r.check(
            &format!("library: gain margin of K_p = {kp_force:.3} V/N on the {}-compliance spring", spring_name(s)),
            gm_db,
            "dB",
            Target::AtLeast(0.0),
        );
        ku_force.push(ku);
    }
    let lowest = ku_force[2] < ku_force[1] && ku_force[1] < ku_force[0];
    r.figure(
        "stiffest spring allows the lowest stable gain (K_u low < medium < high compliance)",
        if lowest { 1.0 } else { 0.0 },
        "",
        "true",
        lowest,
    );

    // Through the stack: a P gain between K_u(low) and K_u(medium) is stable on medium, not on low.
    let kp_test = 0.5 * (ku_force[1] + ku_force[2]);
    let mut osc = Vec::new();
    let mut chart_p = Chart::new(&format!("P-only loop, K_p = {kp_test:.3} V/N, 100 N step at 0.5 s"), "t [s]", "F_a [N]");
    for s in [SpringSet::Medium, SpringSet::Low] {
        let cs = plant_params(s, 0.0).c_s();
        let b = Bench { gains: Some((kp_test * cs, 0.0, 0.0)), ..Bench::new(s, "force", 2.0) };
        let run = sea_run(ctx, &format!("p_loop_{}", spring_name(s)), &b)?;
        timeouts += run.timeouts;
        let rg = run.range(1.5, 2.0);
        let seg = &run.force_n[rg];
        let mean = seg.iter().sum::<f64>() / seg.len() as f64;
        let dev = (seg.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / seg.len() as f64).sqrt();
        osc.push(dev);
        chart_p = chart_p.with(Series::line(
            &format!("{}-compliance spring", spring_name(s)),
            run.t_s.iter().copied().zip(run.force_n.iter().copied()).collect(),
        ));
    }
    r.check(&format!("stack: P gain {kp_test:.3} V/N, medium spring settles (RMS oscillation 1.5-2 s)"), osc[0], "N", Target::AtMost(1.0));
    r.check(
        &format!("stack: P gain {kp_test:.3} V/N, low-compliance (stiffest) spring oscillates (RMS oscillation 1.5-2 s)"),
        osc[1],
        "N",
        Target::AtLeast(10.0),
    );

    // Saturation: 400 N stepped sines, same force-domain PID on each spring.
    let freqs = vec![2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0];
    let dwell = 0.5;
    let mut onset = Vec::new();
    let mut chart_s =
        Chart::new("Fraction of saturated ticks, 400 N sines (same V/N gains on each spring)", "frequency [Hz]", "saturated fraction");
    for s in SpringSet::ALL {
        let b = Bench {
            excitation: "stepped_sine",
            target: "force_reference",
            amplitude: 400.0,
            frequencies_hz: freqs.clone(),
            dwell_s: dwell,
            ..Bench::new(s, "force", dwell * freqs.len() as f64)
        };
        let run = sea_run(ctx, &format!("saturation_{}", spring_name(s)), &b)?;
        timeouts += run.timeouts;
        let mut pts = Vec::new();
        for (i, &f) in freqs.iter().enumerate() {
            let rg = run.range(i as f64 * dwell + 0.1, (i + 1) as f64 * dwell);
            let n = rg.len().max(1) as f64;
            let sat = run.u_v[rg].iter().filter(|u| u.abs() >= 0.999 * sea_control::DEFAULT_COMMAND_LIMIT_V).count() as f64 / n;
            pts.push((f, sat));
        }
        let first = pts.iter().find(|p| p.1 > 0.01).map(|p| p.0);
        let shown = first.unwrap_or(2.0 * freqs[freqs.len() - 1]);
        let note = if first.is_some() { "" } else { " (none up to 20 Hz; shown as 40)" };
        r.figure(
            &format!("stack: lowest frequency with > 1 % saturated ticks at 400 N, {}-compliance spring{note}", spring_name(s)),
            shown,
            "Hz",
            "reported",
            true,
        );
        onset.push(shown);
        chart_s = chart_s.with(Series::line(&format!("{}-compliance", spring_name(s)), pts));
    }
    let soft_first = onset[0] < onset[1] && onset[0] <= onset[2];
    r.figure(
        "softest spring saturates first (lowest saturation frequency: high-compliance)",
        if soft_first { 1.0 } else { 0.0 },
        "",
        "true",
        soft_first,
    );
    timeouts_figure(&mut r, timeouts);
    r.note("Gain margins: ultimate P gain of the 1 kHz sample-and-hold loop on each spring (sea_control::ultimate_cycle, motor limit lifted), in V per N of force error so the springs compare at equal force-loop gain; the margin is of the default K_p (ZN, medium spring) carried over in V/N. The stack P-loop runs check the ordering at one gain between the low and medium K_u.");
    ctx.plot(&mut r, "spring_tradeoff.png", &[chart_p, chart_s])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------
// 6-7. Virtual leg
// ---------------------------------------------------------------------------------------------

struct LegTicks {
    t_s: Vec<f64>,
    k_des: Vec<f64>,
    k_meas: Vec<f64>,
    grf_n: Vec<f64>,
    /// The scheduler's K for t_k (`/leg/scheduled_stiffness`, virtual_leg_landing.yaml), NaN without one.
    k_sched: Vec<f64>,
    timeouts: f64,
}

fn leg_run(ctx: &mut Ctx, config: &str, label: &str, args: &[(&str, String)], params: &[(&str, &str, String)]) -> anyhow::Result<LegTicks> {
    let run = ctx.launch(label, config, args, params)?;
    let states: Vec<VirtualLegState> = run.messages("/leg/state")?;
    let cmds: Vec<VirtualLegCommand> = run.messages("/leg/command")?;
    let sched: Vec<StiffnessCommand> = if config == LANDING_CONFIG { run.messages("/leg/scheduled_stiffness")? } else { Vec::new() };
    let by_t: HashMap<i64, &VirtualLegCommand> = cmds.iter().map(|c| (stamp_ns(&c.header), c)).collect();
    let k_by_t: HashMap<i64, f64> = sched.iter().map(|c| (stamp_ns(&c.header), c.stiffness_n_per_m)).collect();
    let mut states: Vec<&VirtualLegState> = states.iter().collect();
    states.sort_by_key(|s| stamp_ns(&s.header));
    let mut out = LegTicks { t_s: vec![], k_des: vec![], k_meas: vec![], grf_n: vec![], k_sched: vec![], timeouts: 0.0 };
    for s in states {
        let t = stamp_ns(&s.header);
        let Some(c) = by_t.get(&t) else { continue };
        out.t_s.push(t as f64 * 1e-9);
        out.k_des.push(c.stiffness_n_per_m);
        out.k_meas.push(s.k_virtual_n_per_m);
        out.grf_n.push(s.ground_force_n);
        out.k_sched.push(k_by_t.get(&t).copied().unwrap_or(f64::NAN));
    }
    if out.t_s.is_empty() {
        bail!("run {label}: no state/command pairs");
    }
    out.timeouts = run.summary("plant").and_then(|v| v["command_timeouts"].as_f64()).unwrap_or(f64::NAN);
    Ok(out)
}

fn virtual_leg_tracking(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("virtual_leg_tracking");
    let mut timeouts = 0.0;
    // 20 kN/m held 1 s, down to 5 over 3 s, held 1 s, back to 20 over 3 s, held 1 s (§4.1).
    let times = "[0.0, 1.0, 4.0, 5.0, 8.0]";
    let ks = "[20000.0, 20000.0, 5000.0, 5000.0, 20000.0]";
    let sim = 9.0;
    let mut err_chart =
        Chart::new("Stiffness deviation vs desired K_virtual (Fig. 12)", "desired K_virtual [kN/m]", "(K_meas − K_des)/K_des [%]");
    let mut time_chart = Chart::new("K_virtual 20 -> 5 -> 20 kN/m, 70 kg standing (Fig. 11)", "t [s]", "K_virtual [kN/m]");
    let mut band_err = Vec::new();
    for law in ["tba", "sfa"] {
        let params = vec![
            ("leg_controller", "stiffness.schedule_times_s", times.to_string()),
            ("leg_controller", "stiffness.schedule_stiffness_n_per_m", ks.to_string()),
        ];
        let args = [
            ("sim_duration_s", format!("{sim}")),
            ("scenario", "standing".to_string()),
            ("law", law.to_string()),
            ("stiffness_source", "schedule".to_string()),
        ];
        let run = leg_run(ctx, "virtual_leg.yaml", &format!("tracking_{law}"), &args, &params)?;
        timeouts += run.timeouts;
        // Skip the first 0.5 s (settling from the initial x_d).
        let pts: Vec<(f64, f64)> = run
            .t_s
            .iter()
            .zip(run.k_des.iter().zip(&run.k_meas))
            .filter(|(t, _)| **t >= 0.5)
            .map(|(_, (d, m))| (*d, (m - d) / d))
            .collect();
        let max_low = pts.iter().filter(|p| p.0 <= 10e3).map(|p| p.1.abs()).fold(0.0, f64::max);
        let high: Vec<f64> = pts.iter().filter(|p| (15e3..=20e3).contains(&p.0)).map(|p| p.1.abs()).collect();
        let mean_high = high.iter().sum::<f64>() / high.len().max(1) as f64;
        let max_high = high.iter().copied().fold(0.0, f64::max);
        let up = law.to_uppercase();
        r.check(&format!("{up}: max |K_meas − K_des|/K_des for K_des ≤ 10 kN/m"), 100.0 * max_low, "%", Target::AtMost(10.0));
        r.figure(&format!("{up}: mean |error| for K_des in 15-20 kN/m"), 100.0 * mean_high, "%", "reported", true);
        r.figure(&format!("{up}: max |error| for K_des in 15-20 kN/m"), 100.0 * max_high, "%", "reported", true);
        band_err.push(mean_high);
        err_chart = err_chart.with(Series::points(&up, pts.iter().step_by(20).map(|p| (p.0 / 1e3, 100.0 * p.1)).collect()));
        if law == "tba" {
            time_chart =
                time_chart.with(Series::reference("desired", run.t_s.iter().copied().zip(run.k_des.iter().map(|k| k / 1e3)).collect()));
        }
        time_chart = time_chart.with(Series::line(
            &format!("{up} measured (eq. 2)"),
            run.t_s.iter().copied().zip(run.k_meas.iter().map(|k| k / 1e3)).filter(|p| p.0 >= 0.2).collect(),
        ));
    }
    r.check(
        "mean |error| 15-20 kN/m: TBA / SFA (< 1: TBA more accurate, as the paper found)",
        band_err[0] / band_err[1],
        "",
        Target::AtMost(1.0),
    );
    timeouts_figure(&mut r, timeouts);
    r.note("K_meas is eq. (2): the foot force over l_0 − l with l from Appendix 2, as the plant's load cell and kinematics report it. Two legs carry the 70 kg body (§4.1 the robot stands); both laws fitted offline at node start.");
    ctx.plot(&mut r, "virtual_leg_tracking.png", &[time_chart, err_chart])?;
    Ok(r)
}

/// The landing graph: plant → stiffness_scheduler_node (profile `phase`) → virtual_leg_node → plant.
const LANDING_CONFIG: &str = "virtual_leg_landing.yaml";

fn virtual_leg_landing(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("virtual_leg_landing");
    let mut timeouts = 0.0;
    let sim = 1.5;
    let mut chart = Chart::new("Ground reaction force at landing (Fig. 14)", "t [s]", "GRF [N]");
    let mut kchart = Chart::new("K_virtual from the stiffness scheduler, phase profile (Fig. 13)", "t [s]", "K_virtual [kN/m]");
    let mut peaks = Vec::new();
    let mut rates = Vec::new();
    let mut grf_chain = Vec::new();
    for (label, law, start) in
        [("variable stiffness (TBA, scheduler phase profile)", "tba", "0.03"), ("position-controlled leg", "position", "0.04")]
    {
        let args = [
            ("sim_duration_s", format!("{sim}")),
            ("law", law.to_string()),
            ("actuator_start_m", start.to_string()),
            ("position_setpoint_m", "0.04".to_string()),
        ];
        let run = leg_run(ctx, LANDING_CONFIG, &format!("landing_{law}"), &args, &[])?;
        timeouts += run.timeouts;
        let peak = run.grf_n.iter().copied().fold(0.0, f64::max);
        let rate = run.grf_n.windows(2).map(|w| (w[1] - w[0]) / CONTROL_DT_S).fold(0.0, f64::max);
        r.figure(&format!("peak GRF, {label}"), peak, "N", "reported", true);
        r.figure(&format!("max dGRF/dt, {label}"), rate, "N/s", "reported", true);
        peaks.push(peak);
        rates.push(rate);
        chart = chart.with(Series::line(label, run.t_s.iter().copied().zip(run.grf_n.iter().copied()).collect()));
        if law == "tba" {
            // The chain: every tick's K in the leg command is the scheduler's K for that t_k.
            let missing = run.k_sched.iter().filter(|k| k.is_nan()).count();
            r.check("ticks without a scheduler answer (/leg/scheduled_stiffness stamped t_k)", missing as f64, "", Target::AtMost(0.0));
            let dk = run.k_des.iter().zip(&run.k_sched).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            r.check(
                "max |K in /leg/command − scheduler's K| over all ticks (leg controller uses the scheduler's value)",
                dk,
                "N/m",
                Target::AtMost(1e-9),
            );
            kchart = kchart
                .with(Series::line("K from the scheduler", run.t_s.iter().copied().zip(run.k_sched.iter().map(|k| k / 1e3)).collect()));
            // The ramp must start at contact: first tick with GRF > threshold vs first tick with K > 10 kN/m.
            let td = run.t_s.iter().zip(&run.grf_n).find(|(_, f)| **f >= 30.0).map_or(f64::NAN, |(t, _)| *t);
            let ramp = run.t_s.iter().zip(&run.k_des).find(|(_, k)| **k > 10e3 + 1.0).map_or(f64::NAN, |(t, _)| *t);
            r.check(
                "ramp start − touchdown (first GRF ≥ 30 N), s (contact-triggered: within 2 ticks)",
                ramp - td,
                "s",
                Target::Between(0.0, 0.0021),
            );
            let k_td = run.t_s.iter().zip(&run.k_des).find(|(t, _)| (**t - td).abs() < 1e-9).map_or(f64::NAN, |(_, k)| *k);
            r.check("K at touchdown", k_td, "N/m", Target::WithinRel { center: 10e3, rel: 1e-6 });
            let end_k = run.k_des.last().copied().unwrap_or(f64::NAN);
            r.check("stance stiffness reached after the ramp", end_k, "N/m", Target::WithinRel { center: 20e3, rel: 1e-6 });
            grf_chain = run.grf_n.clone();
        }
    }
    r.check("peak GRF: variable stiffness / position control (< 1)", peaks[0] / peaks[1], "", Target::AtMost(0.95));
    r.check("max dGRF/dt: variable stiffness / position control (< 1)", rates[0] / rates[1], "", Target::AtMost(0.95));

    // Cross-check: the same landing with the profile inside virtual_leg_node (virtual_leg.yaml, no
    // scheduler) gives the same ground force tick for tick: the chain adds no delay.
    let args = [
        ("sim_duration_s", format!("{sim}")),
        ("scenario", "drop".to_string()),
        ("law", "tba".to_string()),
        ("stiffness_source", "phase_profile".to_string()),
        ("actuator_start_m", "0.03".to_string()),
    ];
    let inner = leg_run(ctx, "virtual_leg.yaml", "landing_tba_in_node_profile", &args, &[])?;
    timeouts += inner.timeouts;
    ensure!(inner.grf_n.len() == grf_chain.len(), "in-node run has {} ticks, chained run {}", inner.grf_n.len(), grf_chain.len());
    let dgrf = inner.grf_n.iter().zip(&grf_chain).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    r.check("max |GRF(scheduler chain) − GRF(profile inside virtual_leg_node)| over all ticks", dgrf, "N", Target::AtMost(1e-6));
    timeouts_figure(&mut r, timeouts);
    r.note("The 70 kg body falls from rest with the feet 3 cm above the ground onto both legs (virtual_leg_landing.yaml). Variable stiffness: stiffness_scheduler_node, profile phase (stiffness_schedule::phase: 10 kN/m in flight and at touchdown, linear ramp to 20 kN/m over 0.2 s started by the ground-force contact event), publishes K for each t_k on /leg/scheduled_stiffness; virtual_leg_node (TBA, stiffness.source upstream) waits for it, then answers the plant. Baseline: the same graph with law position, the actuator held at x_d = 0.04 m, where the passive leg is stiff (≈ 90 kN/m per leg in stance). Cross-check: the profile run inside virtual_leg_node (virtual_leg.yaml) gives the same GRF.");
    ctx.plot(&mut r, "virtual_leg_landing.png", &[chart, kchart])?;
    Ok(r)
}
