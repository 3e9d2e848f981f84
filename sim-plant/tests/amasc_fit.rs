//! §4.1 static characterisation on simulated load-cell data (Fig. 12).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use sim_plant::amasc::{CableSpring, FitReport, LoadCellExperiment, PulleyFit, PulleyGeometry, SpringLaw, ThreeTermFit};

fn bench() -> CableSpring {
    CableSpring::new(SpringLaw::default())
}

#[test]
fn fig12d_ordering_with_hysteresis_and_noise() {
    for seed in 1..=10 {
        let exp = LoadCellExperiment { hysteresis: true, noise_std_n: 0.5, seed, ..LoadCellExperiment::default() };
        let data = exp.run(&bench()).unwrap();
        let r = FitReport::compute(&data, PulleyGeometry::TABLE_2).unwrap();
        println!(
            "seed {seed}: {} samples, mean |error|: 3-term {:.3} N, 14-term {:.3} N, pulley eq.(11) {:.3} N; a0 {:.3} N, a1 {:.1} N/m",
            data.len(),
            r.mae_three_term_n,
            r.mae_poly14_n,
            r.mae_pulley_n,
            r.pulley.coefficients[0],
            r.pulley.coefficients[1]
        );
        assert!(r.mae_pulley_n < r.mae_poly14_n, "pulley {} vs 14-term {}", r.mae_pulley_n, r.mae_poly14_n);
        assert!(r.mae_poly14_n < r.mae_three_term_n, "14-term {} vs 3-term {}", r.mae_poly14_n, r.mae_three_term_n);
    }
}

#[test]
fn linear_plate_rate_recovered_within_2_percent_without_hysteresis() {
    for seed in [7, 8, 9] {
        let exp = LoadCellExperiment { hysteresis: false, noise_std_n: 0.5, seed, ..LoadCellExperiment::default() };
        let data = exp.run(&bench()).unwrap();
        let fit = PulleyFit::fit(&data, PulleyGeometry::TABLE_2, 1).unwrap();
        let a1 = fit.coefficients[1];
        println!("seed {seed}: a0 = {:.4} N, a1 = {a1:.2} N/m (true 3000), error {:.3}%", fit.coefficients[0], 100.0 * (a1 / 3000.0 - 1.0));
        assert!((a1 - 3000.0).abs() < 0.02 * 3000.0, "a1 {a1}");
        // the residual is the noise: mean |n| = σ sqrt(2/π) = 0.399 N
        let mae = fit.mean_abs_error_n(&data);
        assert!((mae - 0.399).abs() < 0.05, "mae {mae}");
    }
}

#[test]
fn noiseless_fits_order_and_size() {
    // Without noise and hysteresis the eq. (11) fit is exact; the polynomials are not.
    let data = LoadCellExperiment { noise_std_n: 0.0, ..LoadCellExperiment::default() }.run(&bench()).unwrap();
    let r = FitReport::compute(&data, PulleyGeometry::TABLE_2).unwrap();
    println!(
        "noiseless mean |error|: 3-term {:.3} N, 14-term {:.3} N, pulley {:.2e} N",
        r.mae_three_term_n, r.mae_poly14_n, r.mae_pulley_n
    );
    assert!(r.mae_pulley_n < 1e-9);
    assert!(r.mae_poly14_n > 1e-3 && r.mae_poly14_n < r.mae_three_term_n);
}

#[test]
fn stiffness_inversions_agree_with_the_plant() {
    let spring = bench();
    let data = LoadCellExperiment { noise_std_n: 0.5, seed: 4, ..LoadCellExperiment::default() }.run(&spring).unwrap();
    let three = ThreeTermFit::fit(&data).unwrap();
    let pulley = PulleyFit::fit(&data, PulleyGeometry::TABLE_2, 1).unwrap();
    for x3 in [0.04, 0.08, 0.11] {
        let k_true = spring.k_eff_n_per_m(x3, 0.0);
        let x_pulley = pulley.pretension_for_stiffness(k_true, [0.0, 0.12]).unwrap();
        let x_three = three.pretension_for_stiffness(k_true, [0.0, 0.12]);
        println!("K* = {k_true:.1} N/m (x3 = {x3}): eq.(11) inverse {x_pulley:.5} m, 3-term inverse {x_three:?}");
        assert!((x_pulley - x3).abs() < 1e-3, "{x_pulley}");
        if let Ok(x) = x_three {
            // the 3-term fit is a secant over ±6 cm of deflection: within 2 cm of the tangent answer
            assert!((x - x3).abs() < 0.02, "{x}");
        }
    }
}
