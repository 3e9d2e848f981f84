//! The §V metrics of seed 002, from sampled runs: average forward speed, peak body height
//! (mean of per-cycle maxima, as "average peak body height", Fig. 9), and the cost of transport
//! COT = P / (m g v) with P the average positive mechanical power of the servos (§V-D, the
//! simulation's power term). Also the least-squares line used for "speed vs frequency".

use serde::{Deserialize, Serialize};

/// One sample of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunSample {
    /// Time, s.
    pub time_s: f64,
    /// Body x, m.
    pub body_x_m: f64,
    /// Body height, m.
    pub body_z_m: f64,
    /// Cumulative positive servo work, J.
    pub positive_servo_work_j: f64,
}

/// Metrics of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Duration measured, s.
    pub duration_s: f64,
    /// (x_end − x_start)/duration, m/s.
    pub average_speed_m_per_s: f64,
    /// Mean over gait cycles of the highest body height in the cycle, m.
    pub mean_peak_height_m: f64,
    /// Highest body height, m.
    pub max_height_m: f64,
    /// Positive servo work / duration, W.
    pub average_positive_power_w: f64,
    /// P/(m g |v|); infinite when v = 0.
    pub cost_of_transport: f64,
}

/// COT = P/(m g |v|) (seed 002 §V-C); +∞ for v = 0.
pub fn cost_of_transport(power_w: f64, mass_kg: f64, gravity_m_per_s2: f64, speed_m_per_s: f64) -> f64 {
    let denom = mass_kg * gravity_m_per_s2 * speed_m_per_s.abs();
    if denom > 0.0 {
        power_w / denom
    } else {
        f64::INFINITY
    }
}

/// Metrics of `samples` (time-ordered) for gait frequency `frequency_hz`; `None` if fewer than
/// two samples or zero duration.
pub fn run_metrics(samples: &[RunSample], frequency_hz: f64, mass_kg: f64, gravity_m_per_s2: f64) -> Option<RunMetrics> {
    let (first, last) = (samples.first()?, samples.last()?);
    let duration_s = last.time_s - first.time_s;
    if duration_s.is_nan() || duration_s <= 0.0 {
        return None;
    }
    let v = (last.body_x_m - first.body_x_m) / duration_s;
    let p = (last.positive_servo_work_j - first.positive_servo_work_j) / duration_s;
    let max_height_m = samples.iter().map(|s| s.body_z_m).fold(f64::NEG_INFINITY, f64::max);
    let period = if frequency_hz > 0.0 { 1.0 / frequency_hz } else { duration_s };
    let mut peaks = Vec::new();
    let mut current: Option<(i64, f64)> = None;
    for s in samples {
        let cycle = ((s.time_s - first.time_s) / period).floor() as i64;
        match current {
            Some((c, m)) if c == cycle => current = Some((c, m.max(s.body_z_m))),
            Some((_, m)) => {
                peaks.push(m);
                current = Some((cycle, s.body_z_m));
            }
            None => current = Some((cycle, s.body_z_m)),
        }
    }
    // The last cycle counts only if complete.
    if let Some((c, m)) = current {
        if (c + 1) as f64 * period <= duration_s + 1e-9 {
            peaks.push(m);
        }
    }
    let mean_peak_height_m = if peaks.is_empty() { max_height_m } else { peaks.iter().sum::<f64>() / peaks.len() as f64 };
    Some(RunMetrics {
        duration_s,
        average_speed_m_per_s: v,
        mean_peak_height_m,
        max_height_m,
        average_positive_power_w: p,
        cost_of_transport: cost_of_transport(p, mass_kg, gravity_m_per_s2, v),
    })
}

/// Least-squares line y = slope x + intercept with its R²; `None` for < 2 distinct x.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearFit {
    /// dy/dx.
    pub slope: f64,
    /// y at x = 0.
    pub intercept: f64,
    /// Coefficient of determination.
    pub r_squared: f64,
}

/// Fits a line to (x, y) pairs.
pub fn linear_fit(points: &[(f64, f64)]) -> Option<LinearFit> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx.is_nan() || sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ss_res: f64 = points.iter().map(|p| (p.1 - (slope * p.0 + intercept)).powi(2)).sum();
    let r_squared = if syy > 0.0 { 1.0 - ss_res / syy } else { 1.0 };
    Some(LinearFit { slope, intercept, r_squared })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_a_synthetic_run() {
        // 2 s at 0.5 m/s, 1 W, height 0.1 + 0.01 sin(2π·2 t): 4 cycles, peaks 0.11.
        let samples: Vec<RunSample> = (0..=200)
            .map(|k| {
                let t = k as f64 * 0.01;
                RunSample {
                    time_s: t,
                    body_x_m: 0.5 * t,
                    body_z_m: 0.1 + 0.01 * (std::f64::consts::TAU * 2.0 * t + 0.3).sin(),
                    positive_servo_work_j: t,
                }
            })
            .collect();
        let Some(m) = run_metrics(&samples, 2.0, 0.396, 9.81) else { panic!("metrics refused") };
        assert!((m.average_speed_m_per_s - 0.5).abs() < 1e-12);
        assert!((m.average_positive_power_w - 1.0).abs() < 1e-12);
        assert!((m.cost_of_transport - 1.0 / (0.396 * 9.81 * 0.5)).abs() < 1e-12);
        assert!((m.mean_peak_height_m - 0.11).abs() < 1e-4, "{}", m.mean_peak_height_m);
        assert_eq!(cost_of_transport(1.0, 0.4, 9.81, 0.0), f64::INFINITY);
    }

    #[test]
    fn line_fit_recovers_a_line() {
        let Some(f) = linear_fit(&[(1.0, 0.1), (2.0, 0.2), (3.0, 0.3), (4.0, 0.4)]) else { panic!("fit refused") };
        assert!((f.slope - 0.1).abs() < 1e-12 && f.intercept.abs() < 1e-12);
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        assert_eq!(linear_fit(&[(1.0, 0.0), (1.0, 1.0)]), None);
    }
}
