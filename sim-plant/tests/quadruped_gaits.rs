//! The seed 002 CPG (Table I) driving the quadruped plant in-process, with the paper's run
//! durations: the §V/§VI trends as numbers. The same runs through the stack are
//! `tendon experiment quadruped_sweep`. `-- --nocapture` prints the table.

use cpg::{Cpg, CpgParams, Gait, GaitCommand, LegVariant as CpgLegs, PAPER_DT_S};
use sim_plant::quadruped::*;

fn run(variant: LegVariant, gait: Gait, f: f64) -> (RunMetrics, f64) {
    let legs = match variant {
        LegVariant::S1 => CpgLegs::S1,
        LegVariant::S2 => CpgLegs::S2,
        LegVariant::S3 => CpgLegs::S3,
    };
    let cp = match gait {
        Gait::Pronk => CpgParams::table_i_pronk(f),
        _ => match CpgParams::table_i_trot(f, legs) {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        },
    };
    let cmd = GaitCommand { gait };
    let Ok(mut c) = Cpg::new(&cp, &cmd) else { panic!("Table I refused") };
    // As the plant node starts: settle 0.5 s on the stance pose.
    let knee = if gait == Gait::Pronk { -0.5 } else { 0.0 };
    let init = [0.1, 0.1, -0.1, -0.1, knee, knee, knee, knee];
    let Ok(mut plant) = QuadrupedPlant::settled(QuadrupedParams::with_variant(variant), &init, 0.5) else { panic!("plant refused") };
    let mut input = QuadrupedInput { joint_commands_rad: init, external_force_n: [0.0; 2] };
    let sample = |p: &QuadrupedPlant| {
        let s = p.state();
        RunSample { time_s: s.time_s, body_x_m: s.body_x_m, body_z_m: s.body_z_m, positive_servo_work_j: s.positive_servo_work_j }
    };
    let standing = plant.state().body_z_m;
    let mut samples = vec![sample(&plant)];
    let ticks = (20.0 / f / PAPER_DT_S).round() as usize;
    for _ in 0..ticks {
        input.joint_commands_rad = c.output().joint_commands_rad();
        c.step(&cp, &cmd, PAPER_DT_S);
        if let Err(e) = plant.advance(&input, PAPER_DT_S) {
            panic!("{e}");
        }
        samples.push(sample(&plant));
    }
    match run_metrics(&samples, f, 0.396, 9.81) {
        Some(m) => (m, standing),
        None => panic!("no metrics"),
    }
}

#[test]
fn trot_speeds_rise_with_frequency_and_depend_on_the_legs() {
    let mut at4 = Vec::new();
    for v in LegVariant::ALL {
        let pts: Vec<(f64, f64)> = [1.0, 2.0, 3.0, 4.0].iter().map(|&f| (f, run(v, Gait::Trot, f).0.average_speed_m_per_s)).collect();
        let Some(fit) = linear_fit(&pts) else { panic!("no fit") };
        println!("{v:?} trot speed {pts:.3?} m/s: slope {:.3} m/s/Hz, R² {:.3}", fit.slope, fit.r_squared);
        assert!(fit.slope > 0.05 && fit.r_squared > 0.75, "{v:?}: {fit:?}");
        at4.push(pts[3].1);
    }
    let max = at4.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let min = at4.iter().cloned().fold(f64::INFINITY, f64::min);
    println!("4 Hz: fastest {max:.3} m/s (paper's robot 0.52), spread {:.1} % (paper 37.1 %)", 100.0 * (max - min) / min);
    assert!((0.39..=0.65).contains(&max));
    assert!(max >= 1.1 * min);
}

#[test]
fn s1_pronks_higher_at_3hz_and_servos_cannot_keep_up_at_4hz() {
    let gain = |f| {
        let (m, standing) = run(LegVariant::S1, Gait::Pronk, f);
        m.mean_peak_height_m - standing
    };
    let (g3, g4) = (gain(3.0), gain(4.0));
    println!("S1 pronk: mean peak height gain over standing {g3:.4} m at 3 Hz, {g4:.4} m at 4 Hz");
    // Paper Fig. 9: a small but noticeable gain for S1 at 3 Hz; a height loss where the knee servo lags.
    assert!(g3 > 0.002 && g4 < 0.0, "{g3} {g4}");
}
